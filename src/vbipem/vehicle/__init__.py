"""Railway vehicle model (paper §2.3, Eq. 24, Table 2): rigid bodies on suspension springs.

- :mod:`vbipem.vehicle.rigid`: generic rigid bodies, spring–dashpot elements, assembly.
- :mod:`vbipem.vehicle.car`: one 27-DOF car (:func:`build_car`).
- :mod:`vbipem.vehicle.train`: the train of a case, block-diagonal (:func:`build_train`).
- :mod:`vbipem.vehicle.wheel_loads`: the two wheels' loads P = F_z/2 ± M_x/G.
- :mod:`vbipem.vehicle.creep`: linear Kalker creep, a wheelset's and a car's lateral
  stability (critical speed).
"""

from __future__ import annotations

from vbipem.vehicle.car import CarModel, build_car
from vbipem.vehicle.train import TrainModel, build_train
from vbipem.vehicle.wheel_loads import WheelLoads

__all__ = ["CarModel", "TrainModel", "WheelLoads", "build_car", "build_train"]
