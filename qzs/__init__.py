"""Study tools of the QzsIsolator FMU: an impact isolator with quasi-zero stiffness and
displacement-dependent Coulomb friction (FMI 2.0 and 3.0).

One module per question:
- ``qzs.fmu``: open the FMU, run a scenario through fmpy, read the paper's quantities;
- ``qzs.batch``: the batch runner over the FMU's C API (a whole table in one call);
- ``qzs.sweep``: scenario tables run in process or on Dask;
- ``qzs.scale``: the paper's design scaled to another payload;
- ``qzs.studies``: the design question, its grid (design), its robustness (montecarlo)
  and its optimisation (optimize);
- ``qzs.plots``, ``qzs.reference`` (an independent scipy solution), ``qzs.cli`` (the
  ``qzs`` command).

The functions a script calls most are here at the top level.
"""

from .batch import BatchRunner
from .fmu import fmu_path, half_sine_input, impact_velocity, model_description, paper_quantities, simulate
from .scale import scaled_design, scales
from .sweep import read_table, run_local, run_sweep, write_table

__all__ = ["BatchRunner", "fmu_path", "half_sine_input", "impact_velocity", "model_description", "paper_quantities",
           "read_table", "run_local", "run_sweep", "scaled_design", "scales", "simulate", "write_table"]
