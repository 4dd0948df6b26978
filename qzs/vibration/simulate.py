"""The FMU driven by a sampled base acceleration, with interpolated inputs.

A vibration run is the Co-Simulation FMU stepped over a uniformly sampled a_base: per
sample interval one fmi2DoStep, with the sample's value set (fmi2SetReal) and the slope
of the interval ahead as its first derivative (fmi2SetRealInputDerivatives, order 1), so
that the FMU integrates the piecewise-linear signal through the samples, not a staircase
(SPEC 2.4: canInterpolateInputs). The body starts at its static equilibrium at rest
(start_in_equilibrium = true, v_start = 0) unless the parameters say otherwise; a_base
is set to the first sample before initialization ends, so that the equilibrium is the
one under a_base(0).

``simulate_signal`` is the one entry point; ``backend`` chooses who does the stepping:
- ``"fmpy"``: a loop over fmpy's FMU2Slave in this process (the reference);
- ``"batch"``: the batch runner's native loop (qzs.batch.BatchRunner.run_signal: the
  same calls from Rust, the same results to the last bit);
- ``"auto"`` (default): batch when available, else fmpy.
``FmpySession`` continues a run from where it stopped (stepped sines, or running until a
steady state is reached).
"""

from __future__ import annotations

import atexit
import ctypes
import shutil
from pathlib import Path

import numpy as np

from .signals import InputError

# The relative tolerance given to fmi2SetupExperiment (the FMU's DefaultExperiment).
DEFAULT_TOLERANCE = 1e-8
# Start values of every vibration run, unless the parameters set them.
VIBRATION_START = dict(start_in_equilibrium=True, v_start=0.0)

# The FMU's log messages a session keeps (the last ones), for the error of a failed step.
MESSAGES_KEPT = 20

_EXTRACTED = {}


class SimulationError(RuntimeError):
    """The FMU refused a value or a step; the message says which and when."""


def _extract(fmu_path):
    import fmpy

    path = Path(fmu_path)
    if not path.exists():
        raise FileNotFoundError(f"FMU not found at {path}: build it with ./build-fmu or give --fmu PATH")
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _EXTRACTED:
        unzipdir = fmpy.extract(str(path))
        atexit.register(shutil.rmtree, unzipdir, True)
        _EXTRACTED[key] = (unzipdir, fmpy.read_model_description(str(path)))
    return _EXTRACTED[key]


def variables(fmu_path):
    """{name: fmpy ScalarVariable} of the FMU."""
    return {v.name: v for v in _extract(fmu_path)[1].modelVariables}


# The FMU's inputs a vibration run drives itself: one owner each (a value set beside the
# signal would be overwritten at the first sample, or ignored).
DRIVEN_INPUTS = ("a_base", "F_ext")


def start_values(parameters):
    """The vibration start values with `parameters` over them. Every vibration run's
    settings pass here: it refuses the inputs the run drives (DRIVEN_INPUTS) and a base
    mass (m_base > 0 makes the base free, moved by F_ext: no floor motion is then
    prescribed, and a_base is not read)."""
    values = dict(VIBRATION_START)
    values.update(parameters or {})
    driven = [n for n in DRIVEN_INPUTS if n in values]
    if driven:
        raise InputError(f"{driven[0]} is the input a vibration run drives from its floor signal; "
                         "it cannot be set as well")
    if float(values.get("m_base", 0.0)) > 0:
        raise InputError(f"m_base = {values['m_base']:g} kg: a vibration run prescribes the floor's motion "
                         "(a_base), which a base mass driven by F_ext does not follow; leave m_base at 0")
    return values


class FmpySession:
    """One FMU instance (fmpy's FMU2Slave) initialised at rest in equilibrium under
    a_base = a0, advanced sample interval by sample interval with ``advance``."""

    def __init__(self, fmu_path, parameters, a0, outputs, tolerance=DEFAULT_TOLERANCE,
                 instance_name="vibration"):
        from fmpy.fmi2 import FMU2Slave

        unzipdir, md = _extract(fmu_path)
        self._vars = {v.name: v for v in md.modelVariables}
        for name in outputs:
            if name not in self._vars:
                raise ValueError(f"the FMU has no variable {name!r}")
        self.outputs = list(outputs)
        self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        self._callbacks = self._quiet_callbacks()
        self._fmu.instantiate(callbacks=self._callbacks)
        self.time = 0.0
        try:
            self._fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
            self._fmu.enterInitializationMode()
            for name, value in start_values(parameters).items():
                self._set(name, value)
            self._a_vr = self._vars["a_base"].valueReference
            self._fmu.setReal([self._a_vr], [float(a0)])
            self._fmu.exitInitializationMode()
        except Exception as e:
            self.close()
            raise SimulationError(f"initialization refused: {e}; the FMU's log: "
                                  f"{' | '.join(self.messages[-3:])}") from None
        self._real = [(i, self._vars[n].valueReference) for i, n in enumerate(self.outputs)
                      if self._vars[n].type == "Real"]
        self._bool = [(i, self._vars[n].valueReference) for i, n in enumerate(self.outputs)
                      if self._vars[n].type == "Boolean"]
        self._int = [(i, self._vars[n].valueReference) for i, n in enumerate(self.outputs)
                     if self._vars[n].type in ("Integer", "Enumeration")]

    def _quiet_callbacks(self):
        """fmpy's callbacks with a logger that keeps the FMU's messages (the last
        MESSAGES_KEPT in self.messages, all counted in self.message_count) instead of
        printing one line per step: a run out of the valid range logs at every step, and
        its row says so (in_valid_range) anyway."""
        from fmpy import fmi2

        self.messages, self.message_count = [], 0

        def logger(env, instance, status, category, message):
            self.message_count += 1
            self.messages.append(message.decode("utf-8", "replace") if message else "")
            del self.messages[:-MESSAGES_KEPT]

        callbacks = fmi2.fmi2CallbackFunctions()
        callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))  # formats the FMU's printf-style messages
        except Exception:
            pass
        return callbacks

    def _set(self, name, value):
        v = self._vars.get(name)
        if v is None:
            raise ValueError(f"the FMU has no variable {name!r}")
        vr = [v.valueReference]
        if v.type == "Real":
            self._fmu.setReal(vr, [float(value)])
        elif v.type == "Boolean":
            self._fmu.setBoolean(vr, [bool(value)])
        else:
            self._fmu.setInteger(vr, [int(value)])

    def read(self, names):
        """Current values of `names` (any variables) as a dict of floats."""
        out = {}
        for name in names:
            v = self._vars[name]
            vr = [v.valueReference]
            if v.type == "Real":
                out[name] = self._fmu.getReal(vr)[0]
            elif v.type == "Boolean":
                out[name] = float(self._fmu.getBoolean(vr)[0])
            else:
                out[name] = float(self._fmu.getInteger(vr)[0])
        return out

    def current(self):
        """The outputs now, as a float array in the order of self.outputs."""
        values = self.read(self.outputs)
        return np.array([values[n] for n in self.outputs])

    def advance(self, a, dt):
        """Step over the samples a[0..k] (a[0] is the value at the current time): k steps
        of dt, the input piecewise linear between the samples. Returns the outputs at the
        k new points, shape (k, len(outputs))."""
        from fmpy import fmi2

        a = np.asarray(a, dtype=float)
        k = len(a) - 1
        out = np.empty((k, len(self.outputs)))
        f = self._fmu
        comp = f.component
        one = (ctypes.c_uint * 1)(self._a_vr)
        value = (ctypes.c_double * 1)()
        order = (ctypes.c_int * 1)(1)
        slope = (ctypes.c_double * 1)()
        r_vrs = (ctypes.c_uint * max(1, len(self._real)))(*[vr for _, vr in self._real])
        r_vals = (ctypes.c_double * max(1, len(self._real)))()
        b_vrs = (ctypes.c_uint * max(1, len(self._bool)))(*[vr for _, vr in self._bool])
        b_vals = (ctypes.c_int * max(1, len(self._bool)))()
        i_vrs = (ctypes.c_uint * max(1, len(self._int)))(*[vr for _, vr in self._int])
        i_vals = (ctypes.c_int * max(1, len(self._int)))()
        r_idx = [i for i, _ in self._real]
        b_idx = [i for i, _ in self._bool]
        i_idx = [i for i, _ in self._int]
        n_r, n_b, n_i = len(self._real), len(self._bool), len(self._int)
        t = self.time
        for j in range(k):
            value[0] = a[j]
            slope[0] = (a[j + 1] - a[j]) / dt
            try:
                f.fmi2SetReal(comp, one, 1, value)
                f.fmi2SetRealInputDerivatives(comp, one, 1, order, slope)
                f.fmi2DoStep(comp, t, dt, fmi2.fmi2True)
            except Exception as e:  # fmpy raises FMICallException on an error status
                raise SimulationError(f"the FMU refused the step from t = {t:g} s: {e}; its log: "
                                      f"{' | '.join(self.messages[-3:])}") from None
            t = self.time + (j + 1) * dt
            if n_r:
                f.fmi2GetReal(comp, r_vrs, n_r, r_vals)
                out[j, r_idx] = r_vals[:n_r]
            if n_b:
                f.fmi2GetBoolean(comp, b_vrs, n_b, b_vals)
                out[j, b_idx] = b_vals[:n_b]
            if n_i:
                f.fmi2GetInteger(comp, i_vrs, n_i, i_vals)
                out[j, i_idx] = i_vals[:n_i]
        self.time += k * dt
        return out

    def close(self):
        if self._fmu is not None:
            try:
                self._fmu.terminate()
            except Exception:
                pass
            self._fmu.freeInstance()
            self._fmu = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def batch_available():
    """True when qzs.batch has BatchRunner.run_signal and its library is built (or cargo
    is there to build it)."""
    import shutil as sh

    try:
        from qzs import batch
    except ImportError:
        return False
    if not hasattr(getattr(batch, "BatchRunner", None), "run_signal"):
        return False
    try:
        batch.library_path(build=False)
        return True
    except Exception:
        return sh.which("cargo") is not None


def _fmpy_signal(fmu_path, parameters, dt, a, outputs, tolerance):
    with FmpySession(fmu_path, parameters, a[0], outputs, tolerance) as session:
        first = session.current()
        rest = session.advance(a, dt)
    table = np.vstack([first, rest])
    return {name: table[:, i] for i, name in enumerate(outputs)}


_RUNNERS = {}
# Rows per call of the batch runner: its traces are rows x outputs x samples float64.
BATCH_ROWS = 16


def batch_runner(fmu_path):
    """A qzs.batch.BatchRunner of the FMU, one per process and FMU file."""
    from qzs import batch

    path = Path(fmu_path)
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _RUNNERS:
        _RUNNERS[key] = batch.BatchRunner(str(path))
    return _RUNNERS[key]


def simulate_signals(fmu_path, rows, dt, a_base_samples, outputs, tolerance=DEFAULT_TOLERANCE):
    """The batch runner over many parameter sets (`rows`, a list of dicts) with one
    shared signal: a list of {output: array (n + 1)} per row, as simulate_signal."""
    import pandas as pd

    runner = batch_runner(fmu_path)
    a = np.asarray(a_base_samples, dtype=float)
    results = []
    for start in range(0, len(rows), BATCH_ROWS):
        chunk = [start_values(r) for r in rows[start:start + BATCH_ROWS]]
        table = pd.DataFrame(chunk)
        for col in table.columns:  # Booleans as 0/1: a column may mix them with NaN
            if table[col].dtype == bool:
                table[col] = table[col].astype(float)
        run = runner.run_signal(table, a, dt, outputs=tuple(outputs), tolerance=tolerance)
        if run.errors:
            row, text = min(run.errors.items())
            raise SimulationError(f"the batch runner's row {start + row} failed: {text}")
        for i in range(len(chunk)):
            results.append({name: run.traces[name][i] for name in outputs})
    return results


def _batch_signal(fmu_path, parameters, dt, a, outputs, tolerance):
    return simulate_signals(fmu_path, [parameters], dt, a, outputs, tolerance)[0]


def resolve_backend(backend):
    if backend == "auto":
        return "batch" if batch_available() else "fmpy"
    if backend not in ("fmpy", "batch"):
        raise ValueError(f"backend must be 'auto', 'fmpy' or 'batch', not {backend!r}")
    return backend


def simulate_signal(fmu_path, parameters, dt, a_base_samples, outputs, backend="auto",
                    tolerance=DEFAULT_TOLERANCE):
    """Run the FMU over the samples a_base_samples (at t = i dt, i = 0..n, piecewise
    linear between them), the body at rest in equilibrium at the start. Returns
    {output: array of n + 1 values at the sample times} (Booleans as 0/1)."""
    a = np.asarray(a_base_samples, dtype=float)
    if a.ndim != 1 or len(a) < 2:
        raise ValueError("a_base_samples needs at least two samples")
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"a_base sample {i} is {a[i]}, not finite")
    run = {"fmpy": _fmpy_signal, "batch": _batch_signal}[resolve_backend(backend)]
    return run(fmu_path, parameters, float(dt), a, list(outputs), tolerance)
