"""Vibration isolation studies of the QzsIsolator FMU (SPEC 5.2, 5.3).

- ``transmissibility``: harmonic base excitation, steady state, T_rms and T_peak;
- ``random``: a random floor (PSD, measured record or flat band), ISO 2631-1 values;
- ``weighting``: ISO 2631-1 ``Wk`` as scipy second-order sections;
- ``metrics``: a_w, VDV, crest factor, SEAT, r.m.s.;
- ``signals``: PSD and record files, seeded synthesis;
- ``simulate``: the FMU driven by a sampled a_base with interpolated inputs;
- ``pareto``: non-dominated sorting; ``objectives``: the vibration objective of designs.


The commands as functions: ``qzs.vibration.cli.transmissibility(...)`` and
``qzs.vibration.cli.random(...)`` (they write the same files as the command line).
"""

from .simulate import simulate_signal  # noqa: F401
