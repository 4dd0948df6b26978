"""The batch runner (batch/, crate qzs_batch) from Python: a whole table of scenarios
through the FMU's C API in one call, with NumPy arrays in and out (ctypes).

The library is an FMI 2.0 importer written in Rust: it loads the FMU's binary (the .so
of the extracted FMU) and calls the FMU's functions with the same sequence as
examples/qzs_sweep.py's ``FmuRunner`` through fmpy (fmi2Reset, one fmi2Set* per value,
fmi2SetupExperiment, initialization, the half-sine pulse if any, the fmi2DoStep(s) to
the stop time, fmi2GetReal / GetBoolean / GetInteger of the outputs), so that its
results are fmpy's to the last bit. One instance per call, reused across the rows; a
row that fails (a value the FMU refuses, initialization refused, a step that cannot go
on) gets an error status and the FMU's log messages, and the other rows still run.

``BatchRunner(fmu).run(df)`` takes and returns the tables of ``qzs_sweep.run_local``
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
import io
import math
import os
import shutil
import subprocess
import tempfile
import threading
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import sweep as qs

DEFAULT_LIBRARY = qs.REPO_ROOT / "target" / "release" / "libqzs_batch.so"
ABI_VERSION = 1
KIND_CODES = {"Real": 0, "Integer": 1, "Boolean": 2}
# Bytes per row for the failure message (the FMU's log included; longer ones are cut,
# ending in "...").
MESSAGE_LEN = 1024
# Return codes of qzs_batch_run (batch/src/lib.rs).
CODES = {0: "ok", -1: "bad argument", -2: "cannot load the FMU's library", -3: "cannot instantiate the FMU",
         -4: "internal error of the batch runner"}


class QzsBatchSpec(ctypes.Structure):
    """batch/src/lib.rs's QzsBatchSpec, field for field."""
    _fields_ = [
        ("abi_version", ctypes.c_uint32),
        ("library", ctypes.c_char_p),
        ("guid", ctypes.c_char_p),
        ("resource_uri", ctypes.c_char_p),
        ("instance_name", ctypes.c_char_p),
        ("n_rows", ctypes.c_size_t),
        ("n_cols", ctypes.c_size_t),
        ("values", ctypes.POINTER(ctypes.c_double)),
        ("value_refs", ctypes.POINTER(ctypes.c_uint32)),
        ("kinds", ctypes.POINTER(ctypes.c_uint8)),
        ("stop_times", ctypes.POINTER(ctypes.c_double)),
        ("tolerances", ctypes.POINTER(ctypes.c_double)),
        ("pulse_peaks", ctypes.POINTER(ctypes.c_double)),
        ("pulse_durations", ctypes.POINTER(ctypes.c_double)),
        ("pulse_vr", ctypes.c_uint32),
        ("pulse_steps", ctypes.c_uint32),
        ("steps", ctypes.c_uint32),
        ("n_out", ctypes.c_size_t),
        ("out_refs", ctypes.POINTER(ctypes.c_uint32)),
        ("out_kinds", ctypes.POINTER(ctypes.c_uint8)),
        ("outputs", ctypes.POINTER(ctypes.c_double)),
        ("status", ctypes.POINTER(ctypes.c_int32)),
        ("messages", ctypes.c_char_p),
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


def _is_missing(v):
    import pandas as pd

    return v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v))


class BatchRunner:
    """An FMU and the batch library, ready to run tables (thread-safe: each call has
    its own instance)."""

    def __init__(self, fmu, outputs=None, library=None, instance_name="batch"):
        """fmu: the .fmu's path or bytes; outputs: names to read back (default:
        qzs_sweep.RESULT_OUTPUTS that the FMU has); library: the batch library's path
        (default: library_path())."""
        import fmpy

        self.unzipdir = tempfile.mkdtemp(prefix="qzs_batch_")
        atexit.register(shutil.rmtree, self.unzipdir, True)
        if isinstance(fmu, (bytes, bytearray)):
            with zipfile.ZipFile(io.BytesIO(fmu)) as z:
                z.extractall(self.unzipdir)
        else:
            fmpy.extract(str(fmu), self.unzipdir)
        self.md = fmpy.read_model_description(self.unzipdir)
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
        # C-contiguous AND aligned (the library refuses misaligned arrays): an array
        # unpickled from a Dask message can start at any byte of its buffer.
        aligned = (lambda a, t: np.require(a, dtype=t, requirements=["C", "A"]))  # noqa: E731
        values = aligned(values, np.float64)
        n = values.shape[0] if values.ndim == 2 else len(stop_times)
        values = values.reshape(n, len(names))
        refs, kinds = [], []
        for name in names:
            vr, kind = self.plan.settable[name]
            if kind not in KIND_CODES:
                raise ValueError(f"{name}: cannot set a {kind} variable")
            refs.append(vr)
            kinds.append(KIND_CODES[kind])
        refs = np.array(refs, dtype=np.uint32)
        kinds = np.array(kinds, dtype=np.uint8)
        stop_times = aligned(stop_times, np.float64)
        tolerances = aligned(tolerances, np.float64)
        if pulse_peaks is not None:
            pulse_peaks = aligned(pulse_peaks, np.float64)
            pulse_durations = aligned(pulse_durations, np.float64)
        n_out = len(self._out_refs)
        outputs = np.empty((n, n_out), dtype=np.float64)
        status = np.empty(n, dtype=np.int32)
        # Written only for the rows that fail: left uninitialised (pages never touched
        # where no row fails).
        messages = np.empty(max(1, n * MESSAGE_LEN), dtype=np.uint8)
        pulse_vr = self.plan.settable.get("a_base", (0, "Real"))[0]
        spec = QzsBatchSpec(ABI_VERSION, str(self.binary).encode(), self.guid, self.resource_uri, self.instance_name,
                            n, len(names), _ptr(values, ctypes.c_double), _ptr(refs, ctypes.c_uint32),
                            _ptr(kinds, ctypes.c_uint8), _ptr(stop_times, ctypes.c_double),
                            _ptr(tolerances, ctypes.c_double), _ptr(pulse_peaks, ctypes.c_double),
                            _ptr(pulse_durations, ctypes.c_double), pulse_vr, pulse_steps, steps, n_out,
                            _ptr(self._out_refs, ctypes.c_uint32), _ptr(self._out_kinds, ctypes.c_uint8),
                            _ptr(outputs, ctypes.c_double), _ptr(status, ctypes.c_int32),
                            messages.ctypes.data_as(ctypes.c_char_p), MESSAGE_LEN)
        error = ctypes.create_string_buffer(1024)
        code = self._lib.qzs_batch_run(ctypes.byref(spec), error, len(error))
        if code != 0:
            raise BatchError(f"qzs_batch_run: {CODES.get(code, code)}: {error.value.decode('utf-8', 'replace')}")
        failed = {int(i): messages[i * MESSAGE_LEN:(i + 1) * MESSAGE_LEN].tobytes().split(b"\0", 1)[0]
                  .decode("utf-8", "replace") for i in np.flatnonzero(status != 0)}
        return outputs, status, failed

    def run(self, scenarios, tolerance=None, stop_time=None, steps=1):
        """The table of qzs_sweep.run_local for `scenarios` (a pandas DataFrame): its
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
