"""Study tools of the QzsIsolator FMU: an impact isolator with quasi-zero stiffness and
displacement-dependent Coulomb friction (FMI 2.0 and 3.0).

One module per question:
- ``qzs.fmu``: open the FMU, run a scenario through fmpy, read the paper's quantities;
- ``qzs.batch``: the batch runner over the FMU's C API (a whole table in one call);
- ``qzs.sweep``: scenario tables run in process or on Dask;
- ``qzs.scale``: the paper's design scaled to another payload;
- ``qzs.studies``: the design question, its grid (design), its robustness (montecarlo)
  and its optimisation (optimize);
- ``qzs.vibration``: vibration isolation (transmissibility, random floor vibration with
  ISO 2631-1 values, the vibration objective of designs);
- ``qzs.plots``, ``qzs.reference`` (an independent scipy solution), ``qzs.cli`` (the
  ``qzs`` command).

The functions a script calls most are here at the top level.
"""

import importlib

# name -> the module that defines it; imported on first use, so that `import qzs` (and
# the `qzs` command's start) does not load fmpy, matplotlib, scipy or Dask until needed.
_WHERE = dict(BatchRunner="batch", fmu_path="fmu", half_sine_input="fmu", impact_velocity="fmu",
              model_description="fmu", paper_quantities="fmu", simulate="fmu", scaled_design="scale",
              scales="scale", read_table="sweep", run_local="sweep", run_sweep="sweep", write_table="sweep",
              transmissibility="vibration.cli", random_vibration="vibration.cli",
              simulate_signal="vibration.simulate")
# a top-level name that differs from its module's (qzs.random_vibration is
# qzs.vibration.cli.random, which would shadow the standard library's name here)
_RENAMED = dict(random_vibration="random")

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        module = importlib.import_module(f".{_WHERE[name]}", __name__)
        return getattr(module, _RENAMED.get(name, name))
    raise AttributeError(f"module 'qzs' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
