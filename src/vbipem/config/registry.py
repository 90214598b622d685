"""The names a case is checked against that the excitation layer defines.

The track irregularity spectra and the coherency models are defined next to their formulas,
in :mod:`vbipem.excitation`, which imports nothing of the configuration. The case validators
look them up through the functions below, at validation time only, so that importing
:mod:`vbipem.config` does not load the excitation models (NumPy, SciPy). This module is the
only place the configuration refers to another layer.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def track_spectra() -> Mapping[str, Any]:
    """The track irregularity spectra by case name (``track.irregularity.spectrum``); each
    value has ``components``, the irregularity components it defines."""
    from vbipem.excitation.track import TRACK_SPECTRA

    return TRACK_SPECTRA


def coherency_models() -> Mapping[str, Any]:
    """The coherency models by case name (``seismic.coherency``)."""
    from vbipem.excitation.coherency import COHERENCY_MODELS

    return COHERENCY_MODELS


def coherency_parameters(name: str) -> list[str]:
    """The constructor parameters of coherency model ``name`` (``v_app`` included)."""
    from vbipem.excitation.coherency import coherency_parameters as _parameters

    return list(_parameters(name))


def build_coherency_model(name: str, v_app: float, params: Mapping[str, Any]) -> None:
    """Build coherency model ``name`` once to check its parameters; raises ValueError with
    the model's own message if they are refused."""
    from vbipem.excitation.coherency import make_coherency_model

    make_coherency_model(name, v_app=v_app, **params)
