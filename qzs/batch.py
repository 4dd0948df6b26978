"""The batch runner (batch/, crate qzs_batch) from Python: a whole table of scenarios
through the FMU's C API in one call, with NumPy arrays in and out (ctypes).

The library is an FMI 2.0 importer written in Rust: it loads the FMU's binary (the .so
of the extracted FMU) and calls the FMU's functions with the same sequence as
qzs/sweep.py's ``FmuRunner`` through fmpy (fmi2Reset, one fmi2Set* per value,
fmi2SetupExperiment, initialization, the half-sine pulse if any, the fmi2DoStep(s) to
the stop time, fmi2GetReal / GetBoolean / GetInteger of the outputs), so that its
results are fmpy's to the last bit. One instance per call, reused across the rows; a
row that fails (a value the FMU refuses, initialization refused, a step that cannot go
on) gets an error status and the FMU's log messages, and the other rows still run.

``BatchRunner(fmu).run(df)`` takes and returns the tables of ``qzs.sweep.run_local``
(the same columns, dtypes and error texts); ``BatchRunner.run_arrays`` is the NumPy
level. The library is ``$QZS_BATCH_LIB``, else target/release/libqzs_batch.so, which
``library_path()`` builds (``cargo build --release --locked -p qzs_batch``) when it is
missing and cargo is at hand. It must be built for the platform that runs it, as the
FMU's binary must (a Dask worker gets its bytes: ``LibraryBlob``).
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import sweep as qs

DEFAULT_LIBRARY = qs.REPO_ROOT / "target" / "release" / "libqzs_batch.so"
ABI_VERSION = 2
KIND_CODES = {"Real": 0, "Integer": 1, "Boolean": 2}
# Bytes per row for the failure message (the FMU's log included; longer ones are cut,
# ending in "...").
MESSAGE_LEN = 1024
# Return codes of qzs_batch_run (batch/src/lib.rs).
CODES = {0: "ok", -1: "bad argument", -2: "cannot load the FMU's library", -3: "cannot instantiate the FMU",
         -4: "internal error of the batch runner"}


class QzsBatchSpec(ctypes.Structure):
    """batch/src/lib.rs's QzsBatchSpec, field for field: each array with its length."""
    _D, _U32, _U8 = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_uint32), ctypes.POINTER(ctypes.c_uint8)
    _fields_ = [
        ("abi_version", ctypes.c_uint32),
        ("library", ctypes.c_char_p),
        ("guid", ctypes.c_char_p),
        ("resource_uri", ctypes.c_char_p),
        ("instance_name", ctypes.c_char_p),
        ("n_rows", ctypes.c_size_t),
        ("n_cols", ctypes.c_size_t),
        ("values", _D), ("values_len", ctypes.c_size_t),
        ("value_refs", _U32), ("value_refs_len", ctypes.c_size_t),
        ("kinds", _U8), ("kinds_len", ctypes.c_size_t),
        ("stop_times", _D), ("stop_times_len", ctypes.c_size_t),
        ("tolerances", _D), ("tolerances_len", ctypes.c_size_t),
        ("pulse_peaks", _D), ("pulse_peaks_len", ctypes.c_size_t),
        ("pulse_durations", _D), ("pulse_durations_len", ctypes.c_size_t),
        ("pulse_vr", ctypes.c_uint32),
        ("pulse_steps", ctypes.c_uint32),
        ("steps", ctypes.c_uint32),
        ("signal", _D), ("signal_len", ctypes.c_size_t),
        ("n_samples", ctypes.c_size_t),
        ("signal_dt", ctypes.c_double),
        ("signal_vr", ctypes.c_uint32),
        ("n_out", ctypes.c_size_t),
        ("out_refs", _U32), ("out_refs_len", ctypes.c_size_t),
        ("out_kinds", _U8), ("out_kinds_len", ctypes.c_size_t),
        ("outputs", _D), ("outputs_len", ctypes.c_size_t),
        ("n_traces", ctypes.c_size_t),
        ("trace_refs", _U32), ("trace_refs_len", ctypes.c_size_t),
        ("trace_kinds", _U8), ("trace_kinds_len", ctypes.c_size_t),
        ("traces", _D), ("traces_len", ctypes.c_size_t),
        ("status", ctypes.POINTER(ctypes.c_int32)), ("status_len", ctypes.c_size_t),
        ("messages", ctypes.c_char_p), ("messages_len", ctypes.c_size_t),
        ("message_len", ctypes.c_size_t),
    ]


class BatchError(RuntimeError):
    """The batch could not run at all (no row ran): bad arguments, a library that does
    not load, an FMU that cannot be instantiated."""


def library_path(build=True) -> Path:
    """The batch library: $QZS_BATCH_LIB, else target/release/libqzs_batch.so, built
    with cargo first if it is missing (and `build`)."""
    env = os.environ.get("QZS_BATCH_LIB")
    if env:
        return Path(env).expanduser().resolve()
    if not DEFAULT_LIBRARY.exists() and build:
        cargo = shutil.which("cargo")
        if cargo is None:
            raise BatchError(f"{DEFAULT_LIBRARY} is missing and there is no cargo to build it: build it with "
                             "`cargo build --release --locked -p qzs_batch`, set QZS_BATCH_LIB, or use the fmpy "
                             "backend (--backend fmpy)")
        subprocess.run([cargo, "build", "--release", "--locked", "-p", "qzs_batch"], cwd=qs.REPO_ROOT, check=True,
                       env=dict(os.environ, CARGO_TARGET_DIR=str(qs.REPO_ROOT / "target")))
    if not DEFAULT_LIBRARY.exists():
        raise BatchError(f"{DEFAULT_LIBRARY} is missing: `cargo build --release --locked -p qzs_batch`")
    return DEFAULT_LIBRARY


@dataclass(frozen=True)
class LibraryBlob:
    """The batch library's bytes, shipped to Dask workers once (scattered)."""
    digest: str
    data: bytes

    @classmethod
    def from_path(cls, path=None):
        data = Path(path or library_path()).read_bytes()
        return cls(hashlib.sha256(data).hexdigest(), data)

    def path(self) -> Path:
        """The bytes as a file of this process (written once per digest)."""
        with _LOCK:
            p = _LIB_FILES.get(self.digest)
            if p is None:
                d = tempfile.mkdtemp(prefix="qzs_batch_lib_")
                atexit.register(shutil.rmtree, d, True)
                p = Path(d) / f"libqzs_batch-{self.digest[:16]}.so"
                p.write_bytes(self.data)
                _LIB_FILES[self.digest] = p
            return p


_LOCK = threading.Lock()
_LIB_FILES = {}


def _ptr(a, ctype):
    return a.ctypes.data_as(ctypes.POINTER(ctype)) if a is not None else None


def _arg(a, ctype):
    """(pointer, length) of an array argument (None: NULL, 0)."""
    return (_ptr(a, ctype), 0 if a is None else a.size)


def _aligned(a, dtype):
    """`a` as a C-contiguous, aligned array of `dtype` (the library refuses misaligned
    arrays: one unpickled from a Dask message can start at any byte of its buffer)."""
    return np.require(a, dtype=dtype, requirements=["C", "A"])


def _check_length(name, a, n, what="rows (values)"):
    """ValueError unless the 1-D array `a` (named `name`) has `n` elements."""
    if a.ndim != 1 or a.shape[0] != n:
        raise ValueError(f"{name} has shape {a.shape} but {n} {what} need {n} elements")


def _is_missing(v):
    import pandas as pd

    return v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v))


@dataclass
class SignalRun:
    """What BatchRunner.run_signal returns: the sample times t_k = k dt (n,), the
    traces {name: (rows, n) float64; Booleans 0/1; NaN in a failed row}, the result
    outputs at the stop time (rows x len(output_names), NaN in a failed row), each
    row's status (0 ok) and the failed rows' messages {row: text}."""
    time: np.ndarray
    traces: dict
    outputs: np.ndarray
    output_names: list
    status: np.ndarray
    errors: dict

    @property
    def ok(self):
        """(rows,) bool: the rows that ran to the end."""
        return self.status == 0


class BatchRunner:
    """An FMU and the batch library, ready to run tables (thread-safe: each call has
    its own instance)."""

    def __init__(self, fmu, outputs=None, library=None, instance_name="batch"):
        """fmu: the .fmu's path or bytes; outputs: names to read back (default:
        qzs.sweep.RESULT_OUTPUTS that the FMU has); library: the batch library's path
        (default: library_path())."""
        import fmpy

        self.unzipdir, self.md = qs.extract_fmu(fmu, "qzs_batch_")
        self.plan = qs.make_plan(self.md, outputs)
        if self.md.coSimulation is None:
            raise BatchError("the FMU has no Co-Simulation interface")
        ident = self.md.coSimulation.modelIdentifier
        self.binary = Path(self.unzipdir, "binaries", fmpy.platform, ident + fmpy.sharedLibraryExtension)
        if not self.binary.exists():
            raise BatchError(f"the FMU has no binary for this platform ({fmpy.platform}): {self.binary.name}")
        self.library = Path(library) if library else library_path()
        self._lib = ctypes.CDLL(str(self.library))
        self._lib.qzs_batch_run.argtypes = [ctypes.POINTER(QzsBatchSpec), ctypes.c_char_p, ctypes.c_size_t]
        self._lib.qzs_batch_run.restype = ctypes.c_int32
        self.guid = self.md.guid.encode()
        self.resource_uri = Path(self.unzipdir, "resources").as_uri().encode()
        self.instance_name = instance_name.encode()
        outs = ([(n, vr, "Real") for n, vr in self.plan.reals] + [(n, vr, "Boolean") for n, vr in self.plan.booleans]
                + [(n, vr, "Integer") for n, vr in self.plan.integers])
        self.output_names = [n for n, _, _ in outs]
        self.output_kinds = [k for _, _, k in outs]
        self._out_refs = np.array([vr for _, vr, _ in outs], dtype=np.uint32)
        self._out_kinds = np.array([KIND_CODES[k] for _, _, k in outs], dtype=np.uint8)

    def run_arrays(self, names, values, stop_times, tolerances, pulse_peaks=None, pulse_durations=None, steps=1,
                   pulse_steps=qs.PULSE_STEPS):
        """One call of the batch library. names: the k variables set (parameters or
        inputs); values: n x k float64, NaN = not set; stop_times, tolerances: n
        (tolerance NaN: none given); pulse_peaks, pulse_durations: n or None (NaN: no
        pulse). Returns (outputs n x len(self.output_names) float64, NaN in failed rows,
        Booleans 0/1; status n int32, 0 ok; messages: {row: text} of the failed rows)."""
        values = _aligned(values, np.float64)
        stop_times = _aligned(stop_times, np.float64)
        tolerances = _aligned(tolerances, np.float64)
        # Every array's length is checked here (a ValueError naming it) and again by
        # the library, which is given each array's length.
        if values.ndim != 2 or values.shape[1] != len(names):
            raise ValueError(f"values has shape {values.shape} but {len(names)} names need (rows, {len(names)})")
        n = values.shape[0]
        _check_length("stop_times", stop_times, n)
        _check_length("tolerances", tolerances, n)
        if (pulse_peaks is None) != (pulse_durations is None):
            raise ValueError("pulse_peaks and pulse_durations: give both or neither")
        if pulse_peaks is not None:
            pulse_peaks = _aligned(pulse_peaks, np.float64)
            pulse_durations = _aligned(pulse_durations, np.float64)
            _check_length("pulse_peaks", pulse_peaks, n)
            _check_length("pulse_durations", pulse_durations, n)
        spec = self._spec(names, values, n)
        spec.stop_times, spec.stop_times_len = _arg(stop_times, ctypes.c_double)
        spec.tolerances, spec.tolerances_len = _arg(tolerances, ctypes.c_double)
        spec.pulse_peaks, spec.pulse_peaks_len = _arg(pulse_peaks, ctypes.c_double)
        spec.pulse_durations, spec.pulse_durations_len = _arg(pulse_durations, ctypes.c_double)
        spec.pulse_vr = self.plan.settable.get("a_base", (0, "Real"))[0]
        spec.pulse_steps = pulse_steps
        spec.steps = steps
        outputs, status, messages = self._results(spec, n)
        return self._call(spec, outputs, status, messages)

    def _spec(self, names, values, n):
        """A QzsBatchSpec of the FMU, the columns `names` with `values` (n x k), and
        nothing else (no stop times, tolerances, pulses, signal or results yet)."""
        refs, kinds = [], []
        for name in names:
            vr, kind = self.plan.settable[name]
            if kind not in KIND_CODES:
                raise ValueError(f"{name}: cannot set a {kind} variable")
            refs.append(vr)
            kinds.append(KIND_CODES[kind])
        refs = np.array(refs, dtype=np.uint32)
        kinds = np.array(kinds, dtype=np.uint8)
        spec = QzsBatchSpec(abi_version=ABI_VERSION, library=str(self.binary).encode(), guid=self.guid,
                            resource_uri=self.resource_uri, instance_name=self.instance_name, n_rows=n,
                            n_cols=len(names))
        spec.values, spec.values_len = _arg(values, ctypes.c_double)
        spec.value_refs, spec.value_refs_len = _arg(refs, ctypes.c_uint32)
        spec.kinds, spec.kinds_len = _arg(kinds, ctypes.c_uint8)
        spec.n_out = len(self._out_refs)
        spec.out_refs, spec.out_refs_len = _arg(self._out_refs, ctypes.c_uint32)
        spec.out_kinds, spec.out_kinds_len = _arg(self._out_kinds, ctypes.c_uint8)
        spec._keep = (values, refs, kinds)  # alive as long as the spec
        return spec

    def _results(self, spec, n):
        """The out arrays of a batch of n rows, set in `spec`."""
        outputs = np.empty((n, spec.n_out), dtype=np.float64)
        status = np.empty(n, dtype=np.int32)
        # Written only for the rows that fail: left uninitialised (pages never touched
        # where no row fails).
        messages = np.empty(n * MESSAGE_LEN, dtype=np.uint8)
        spec.outputs, spec.outputs_len = _arg(outputs, ctypes.c_double)
        spec.status, spec.status_len = _arg(status, ctypes.c_int32)
        spec.messages = messages.ctypes.data_as(ctypes.c_char_p)
        spec.messages_len = messages.size
        spec.message_len = MESSAGE_LEN
        return outputs, status, messages

    def _call(self, spec, outputs, status, messages):
        """qzs_batch_run(spec): (outputs, status, {row: message} of the failed rows)."""
        error = ctypes.create_string_buffer(1024)
        code = self._lib.qzs_batch_run(ctypes.byref(spec), error, len(error))
        if code != 0:
            raise BatchError(f"qzs_batch_run: {CODES.get(code, code)}: {error.value.decode('utf-8', 'replace')}")
        failed = {int(i): messages[i * MESSAGE_LEN:(i + 1) * MESSAGE_LEN].tobytes().split(b"\0", 1)[0]
                  .decode("utf-8", "replace") for i in np.flatnonzero(status != 0)}
        return outputs, status, failed

    def run_signal(self, params, signal, dt, stop_time=None, outputs=("a_body", "x", "stuck"), tolerance=None,
                   input_name="a_base"):
        """Runs every row of `params` with the input `a_base` driven by a sampled signal,
        in one call of the batch library, and returns the time histories at the samples.

        params: a pandas DataFrame (or a dict of equal-length sequences) of start
            values, one row per run, columns the FMU's parameters (NaN: not set; not
            a_base, which the signal drives); an empty frame with n rows: n default runs.
        signal: a_base samples, m/s2, at t_k = k dt: a 1-D array (n,) shared by every
            row, or 2-D (rows, n), one per row; n >= 2, all finite.
        dt: the sample interval, s (> 0). Between two samples the input is the straight
            line through them (fmi2SetRealInputDerivatives of order 1, one fmi2DoStep
            per interval), never a zero-order hold; a harmonic input is a sampled sine.
        stop_time: s; None: the signal's end, (n - 1) dt; else a multiple of dt within
            it (the first stop_time / dt + 1 samples are used).
        outputs: the variables recorded at every sample (after its input is set,
            before its step), e.g. "a_body" (m/s2), "x" (m), "stuck" (Boolean as 0/1).
        tolerance: the FMU's relative tolerance, a number or one per row (None: the
            FMU's default experiment).

        Returns a SignalRun: time (n,); traces {name: (rows, n) float64}, NaN in a
        failed row; the FMU's result outputs at the stop time (rows x
        len(self.output_names)); status (rows,) int32 (0 ok); errors {row: message}.
        Every length is checked (ValueError naming the array) and again by the library.

        Example: three friction models under one 60 s floor signal at 1 kHz,

            run = BatchRunner(fmu).run_signal(pd.DataFrame(dict(friction_model=[0, 1, 2])),
                                              a_floor, 1e-3, tolerance=1e-6)
            a_body = run.traces["a_body"]          # (3, 60001), m/s2
            stuck_share = run.traces["stuck"].mean(axis=1)
        """
        import pandas as pd

        table = params if isinstance(params, pd.DataFrame) else pd.DataFrame(params)
        bad = [c for c in table.columns if c not in self.plan.settable or c == input_name]
        if bad:
            raise ValueError(f"params: {bad} are not parameters the FMU lets the signal run set "
                             f"({input_name} is the signal)")
        n_rows = len(table)
        names = list(table.columns)
        errors = {}
        values = np.empty((n_rows, len(names)), dtype=np.float64)
        for j, name in enumerate(names):
            values[:, j] = _column_values(table[name].reset_index(drop=True), self.plan.settable[name][1], errors)
        if errors:
            row, text = min(errors.items())
            raise ValueError(f"params row {row}: {text}")
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} must be finite and > 0")
        signal = _aligned(signal, np.float64)
        if signal.ndim not in (1, 2) or (signal.ndim == 2 and signal.shape[0] != n_rows):
            raise ValueError(f"signal has shape {signal.shape} but {n_rows} rows (params) need (n,) or "
                             f"({n_rows}, n)")
        n = signal.shape[-1]
        if stop_time is not None:
            k = float(stop_time) / dt
            if not (abs(k - round(k)) <= 1e-9 * max(1.0, k) and 1 <= round(k) <= n - 1):
                raise ValueError(f"stop_time = {stop_time} s is not a multiple of dt = {dt} s within the signal's "
                                 f"{(n - 1) * dt} s")
            n = int(round(k)) + 1
            signal = _aligned(signal[..., :n], np.float64)
        if n < 2:
            raise ValueError(f"signal has {n} samples: 2 or more needed")
        if not np.isfinite(signal).all():
            k = int(np.flatnonzero(~np.isfinite(signal.ravel()))[0])
            at = ", ".join(str(int(i)) for i in np.unravel_index(k, signal.shape))
            raise ValueError(f"signal[{at}] = {signal.ravel()[k]} is not finite")
        if input_name not in self.plan.settable:
            raise ValueError(f"the FMU has no input {input_name}")
        tol = self.plan.default_tolerance if tolerance is None else tolerance
        tolerances = _aligned(np.full(n_rows, np.nan if tol is None else float(tol)) if np.ndim(tol) == 0 else tol,
                              np.float64)
        _check_length("tolerances", tolerances, n_rows, "rows (params)")
        variables = {v.name: v for v in self.md.modelVariables}
        trace_refs, trace_kinds = [], []
        for name in outputs:
            v = variables.get(name)
            kind = None if v is None else {"Enumeration": "Integer"}.get(v.type, v.type)
            if kind not in KIND_CODES:
                raise ValueError(f"outputs: the FMU has no Real, Integer or Boolean variable {name!r}")
            trace_refs.append(v.valueReference)
            trace_kinds.append(KIND_CODES[kind])
        trace_refs = np.array(trace_refs, dtype=np.uint32)
        trace_kinds = np.array(trace_kinds, dtype=np.uint8)
        traces = np.empty((n_rows, len(trace_refs), n), dtype=np.float64)
        spec = self._spec(names, values, n_rows)
        spec.tolerances, spec.tolerances_len = _arg(tolerances, ctypes.c_double)
        spec.signal, spec.signal_len = _arg(signal, ctypes.c_double)
        spec.n_samples = n
        spec.signal_dt = dt
        spec.signal_vr = self.plan.settable[input_name][0]
        spec.steps = 1
        spec.n_traces = len(trace_refs)
        spec.trace_refs, spec.trace_refs_len = _arg(trace_refs, ctypes.c_uint32)
        spec.trace_kinds, spec.trace_kinds_len = _arg(trace_kinds, ctypes.c_uint8)
        spec.traces, spec.traces_len = _arg(traces, ctypes.c_double)
        out, status, messages = self._results(spec, n_rows)
        out, status, failed = self._call(spec, out, status, messages)
        return SignalRun(time=np.arange(n) * dt, traces={name: traces[:, j, :] for j, name in enumerate(outputs)},
                         outputs=out, output_names=list(self.output_names), status=status, errors=failed)

    def run(self, scenarios, tolerance=None, stop_time=None, steps=1):
        """The table of qzs.sweep.run_local for `scenarios` (a pandas DataFrame): its
        columns, the outputs, status and error; one row per scenario, in order."""
        table, prep = prepare(scenarios, self.plan, tolerance, stop_time)
        outputs, ok, messages = prep.empty_results(len(self.output_names))
        rows = prep.run_rows
        if len(rows):
            prep.store(rows, self.run_arrays(*prep.arrays(rows), steps=steps), outputs, ok, messages)
        return frame(table, self.plan, outputs, ok, messages)


@dataclass
class Prepared:
    """A scenario table as the batch library takes it: the settable columns' names and
    their values (n x k float64, NaN: not set), per row the stop time, the tolerance
    (NaN: none) and the pulse (None: no pulse column), the rows refused before any FMU
    call (as FmuRunner.run refuses them: {row: message}) and the rows to run."""
    names: list
    values: np.ndarray
    stop_times: np.ndarray
    tolerances: np.ndarray
    peaks: np.ndarray | None
    durations: np.ndarray | None
    errors: dict
    run_rows: np.ndarray

    def arrays(self, rows):
        """The positional arguments of BatchRunner.run_arrays for `rows`."""
        sub = (lambda a: None if a is None else a[rows])  # noqa: E731
        return (self.names, self.values[rows], self.stop_times[rows], self.tolerances[rows], sub(self.peaks),
                sub(self.durations))

    def empty_results(self, n_out):
        n = len(self.stop_times)
        return np.full((n, n_out), np.nan), np.zeros(n, dtype=bool), dict(self.errors)

    @staticmethod
    def store(rows, result, outputs, ok, messages):
        """Puts run_arrays' (outputs, status, failed) of `rows` into the table's arrays."""
        out, status, failed = result
        outputs[rows] = out
        ok[rows] = status == 0
        for i, text in failed.items():
            messages[int(rows[i])] = text


def prepare(scenarios, plan, tolerance=None, stop_time=None):
    """(the table with a fresh index, Prepared) of a scenario table, for `plan`."""
    import pandas as pd

    qs.check_columns(scenarios.columns, plan)
    n = len(scenarios)
    table = scenarios.reset_index(drop=True)
    names = [c for c in table.columns if c not in qs.RESERVED]
    errors = {}  # row -> text, for rows refused here (as FmuRunner.run refuses them)

    def column(name, default):
        if name not in table.columns:
            return np.full(n, np.nan if default is None else float(default))
        col = pd.to_numeric(table[name], errors="coerce").to_numpy(dtype=float, na_value=np.nan)
        return np.where(np.isnan(col), np.nan if default is None else float(default), col)

    stop_times = column("stop_time", stop_time if stop_time is not None else plan.default_stop_time)
    tolerances = column("tolerance", tolerance if tolerance is not None else plan.default_tolerance)
    peaks = durations = None
    if "pulse_peak" in table.columns or "pulse_duration" in table.columns:
        peaks, durations = column("pulse_peak", None), column("pulse_duration", None)
        a_base = column("a_base", None) if "a_base" in table.columns else np.full(n, np.nan)
        for i in np.flatnonzero(~np.isnan(peaks) & (np.isnan(durations) | ~(durations > 0.0))):
            errors[int(i)] = f"pulse_peak = {float(peaks[i])} needs a pulse_duration > 0 s"
        pulse = ~np.isnan(peaks) & ~np.isnan(durations) & (durations > 0.0)
        for i in np.flatnonzero(pulse & ~np.isnan(a_base)):
            errors.setdefault(int(i), "a_base and a pulse (pulse_peak, pulse_duration) in one scenario: the "
                                      "pulse is the a_base signal; leave a_base empty")
        if "a_base" not in plan.settable:
            for i in np.flatnonzero(pulse):
                errors.setdefault(int(i), "the FMU has no input a_base for a pulse")
    values = np.empty((n, len(names)), dtype=np.float64)
    for j, name in enumerate(names):
        values[:, j] = _column_values(table[name], plan.settable[name][1], errors)
    refused = np.zeros(n, dtype=bool)
    refused[list(errors)] = True
    return table, Prepared(names, values, stop_times, tolerances, peaks, durations, errors,
                           np.flatnonzero(~refused))


def _column_values(col, kind, errors):
    """A scenario column as float64 (NaN: not set), as FmuRunner converts each value
    (float(), int(), bool()); a value that does not convert fails its row."""
    try:
        if col.dtype == object:
            raise TypeError  # per value, below
        return col.to_numpy(dtype=float, na_value=np.nan)
    except (TypeError, ValueError):
        pass
    out = np.empty(len(col), dtype=np.float64)
    for i, v in enumerate(col.tolist()):
        if _is_missing(v) or (isinstance(v, float) and math.isnan(v)):
            out[i] = np.nan
            continue
        try:
            out[i] = (float(v) if kind == "Real" else float(int(v)) if kind == "Integer"
                      else 1.0 if bool(v) else 0.0)
        except Exception as e:  # noqa: BLE001 - the row's failure
            errors.setdefault(i, f"{e}")
            out[i] = np.nan
    return out


def output_kinds(plan):
    """[(name, 'Real'|'Boolean'|'Integer')] of the plan's outputs, in the result's
    column order (the order of the batch library's out array)."""
    return ([(n, "Real") for n, _ in plan.reals] + [(n, "Boolean") for n, _ in plan.booleans]
            + [(n, "Integer") for n, _ in plan.integers])


def frame(table, plan, outputs, ok, messages):
    """The result table: `table`'s columns, the outputs (Booleans as "boolean",
    Integers as "Int64", NA in failed rows), status, error."""
    import pandas as pd

    cols = {c: table[c] for c in table.columns}
    for j, (name, kind) in enumerate(output_kinds(plan)):
        v = outputs[:, j]
        if kind == "Real":
            cols[name] = v
        elif kind == "Boolean":
            cols[name] = pd.array(np.where(ok, v != 0.0, False), dtype="boolean")
            cols[name][~ok] = pd.NA
        else:
            arr = pd.array(np.where(ok, v, 0.0).astype(np.int64), dtype="Int64")
            arr[~ok] = pd.NA
            cols[name] = arr
    cols["status"] = np.where(ok, "ok", "error").astype(object)
    err = np.full(len(ok), "", dtype=object)
    for i, text in messages.items():
        err[i] = text
    cols["error"] = err
    return pd.DataFrame(cols, index=pd.RangeIndex(len(ok)))


# ---------------------------------------------------------------------------
# Dask: one task per partition
# ---------------------------------------------------------------------------

_RUNNERS = {}


def worker_runner(blob, lib_blob, outputs=None) -> BatchRunner:
    """This process's runner for the FMU `blob` and the library `lib_blob` (extracted
    and loaded on first use; one per process: every call makes its own instance, so
    the worker's threads share it)."""
    key = (blob.digest, lib_blob.digest, tuple(outputs or ()))
    with _LOCK:
        runner = _RUNNERS.get(key)
    if runner is None:
        runner = BatchRunner(blob.data, outputs, library=lib_blob.path(), instance_name=f"batch-{os.getpid()}")
        with _LOCK:
            runner = _RUNNERS.setdefault(key, runner)
    return runner


def run_chunk(blob, lib_blob, arrays, outputs=None, steps=1):
    """Dask task: one batch call on the arrays of Prepared.arrays(rows); returns
    run_arrays' (outputs, status, failed). Arrays in and out, so that a worker spends
    its time in the batch library, not in pandas (on a machine whose cores are all busy,
    every bit of Python a worker runs contends for its GIL with its event loop)."""
    return worker_runner(blob, lib_blob, outputs).run_arrays(*arrays, steps=steps)
