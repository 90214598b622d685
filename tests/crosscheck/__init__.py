"""Cross-checks of vbipem against independent models (test code only).

- :mod:`tests.crosscheck.harness`: the ground motion and the vbipem side (no OpenSees);
- :mod:`tests.crosscheck.opensees_model`: the OpenSees models, built from the case data;
- :mod:`tests.crosscheck.reference`: the reduced cases and their stored OpenSees outputs in
  ``tests/data``;
- :mod:`tests.crosscheck.regenerate`: ``python -m tests.crosscheck.regenerate`` rewrites
  them (``--check`` compares instead);
- :mod:`tests.crosscheck.moving_load`: a wheelset over a harmonic irregularity against the
  moving-load receptance of a rail on a viscoelastic foundation (no OpenSees);
- :mod:`tests.crosscheck.full_fe`: the train on the full finite-element structure in
  physical coordinates, with its own Newmark loop (no modes, no Eq. 32): independent of the
  package's time stepping on purpose;
- :mod:`tests.crosscheck.pem_full_fe`: PEM standard deviations against the full
  finite-element model driven by the same pseudo-excitation columns (no OpenSees).
"""
