"""Scenario sweeps of the QzsIsolator FMU through fmpy, in process or on Dask distributed.

A scenario table (CSV or Parquet; pandas) has one row per scenario. Its columns are
FMU variable names (parameters, or the input a_base, held constant), plus optional
``scenario`` (an id, kept as it is), ``stop_time`` (s, default: the model's
DefaultExperiment), ``tolerance`` (default: the DefaultExperiment's, or the
``tolerance`` argument) and a half-sine base shock ``pulse_peak`` (m/s2, the signed peak
of a_base, SPEC sign: + down, so a negative peak pushes the base up into the body) with
``pulse_duration`` (s): a_base(t) = pulse_peak * sin(pi t / pulse_duration) for
0 <= t <= pulse_duration, 0 afterwards (see ``FmuRunner.run``). An empty cell leaves that
variable at its start value. The result has one row per scenario, in the table's
order: the scenario's columns, then the outputs the FMU has of ``RESULT_OUTPUTS`` (the
running extremes x_max, x_min, a_body_peak and, when the model description has them,
F_base_max, F_base_min, a_body_max, a_body_min; E_dissipated; the final state x, v,
stuck; the validity and end-state outputs of SPEC 2.2, in_valid_range,
t_left_valid_range, stroke_margin, stop_contacts, x_offset, t_last_stick,
residual_amplitude, all read at the stop time), then ``status`` ("ok" or "error") and
``error`` (the failure and the FMU's log messages; empty when ok). An FMU built before
those outputs existed simply lacks them: ``Plan.missing`` names them, and
``with_missing_columns`` adds them as empty (NA) columns, never as computed values.

Two backends run the same FMI calls and give the same table, bit for bit. "native"
(``run_sweep``'s default): each Dask task is one partition of the table, run by one
call of the batch runner over the FMU's C API (qzs/batch.py, batch/; see
docs/sweeps.md). "fmpy" (``run_local``'s default, the reference), described here: each
worker thread extracts the FMU once and instantiates one FMU2Slave once; every
scenario then is fmi2Reset (except the first), fmi2Set* of its
values, fmi2SetupExperiment, initialization, ONE fmi2DoStep to the stop time (the FMU
steps internally and its results do not depend on the communication step), and the
outputs read back. A scenario that fails (an FMU call returning fmi2Error, or a value
the model refuses) becomes an error row, and the instance is recovered with fmi2Reset,
or, when the FMU refuses that, freed and instantiated again. The library stays loaded:
fmpy's ``FMU2Slave.freeInstance()`` also unloads it, so the raw fmi2FreeInstance is
used instead.

Entry points: ``run_local`` (this process, no Dask), ``run_sweep`` (Dask: a
LocalCluster by default, or an existing client / a scheduler address; ``backend``),
``read_table`` and ``write_table``. ``qzs run`` (qzs/cli.py) is the command line.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import hashlib
import io
import itertools
import math
import os
import shutil
import tempfile
import threading
import time
import weakref
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

REPO_ROOT = Path(__file__).resolve().parent.parent

# Wanted outputs, in the result's column order; those the FMU lacks are left out (and
# listed in Plan.missing). The last seven are the validity and end-state outputs of
# SPEC 2.2; an FMU built before them does not declare them.
RESULT_OUTPUTS = ["x_max", "x_min", "a_body_peak", "F_base_max", "F_base_min", "a_body_max",
                  "a_body_min", "E_dissipated", "x", "v", "stuck",
                  "in_valid_range", "t_left_valid_range", "stroke_margin", "stop_contacts",
                  "x_offset", "t_last_stick", "residual_amplitude"]
VALIDITY_OUTPUTS = ("in_valid_range", "t_left_valid_range", "stroke_margin", "stop_contacts",
                    "x_offset", "t_last_stick", "residual_amplitude")
# The half-sine base shock of a scenario (FmuRunner.run): peak of a_base (m/s2, signed)
# and duration (s).
PULSE_COLUMNS = ("pulse_peak", "pulse_duration")
RESERVED = ("scenario", "stop_time", "tolerance") + PULSE_COLUMNS
# Communication steps over a half-sine pulse. Over each step the FMU follows the
# quadratic Taylor polynomial of the sine at the step's start (value, first and second
# derivative: fmi2SetRealInputDerivatives orders 1 and 2); its error is at most
# |peak| (pi/n)^3 / 6, 2e-5 |peak| for n = 64, and its effect on the motion is far
# smaller (the errors of the two halves of the pulse nearly cancel): on an undamped
# linear isolator x_max is off by 7e-8 relative at n = 64 (1.2e-6 at 32, 4.5e-9 at 128;
# tests/test_sweep_dask.py compares it with the closed-form solution). Each step
# restarts the integrator, so n costs time: a 64-step pulse run takes several times an
# impact run.
PULSE_STEPS = 64
SETTABLE = ("parameter", "input")


def default_fmu() -> Path:
    """The FMU the tools use by default (qzs.fmu.fmu_path: one rule)."""
    from qzs import fmu

    return fmu.fmu_path()


# ---------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------

def not_utf8(path: Path) -> str:
    """'PATH:LINE: not UTF-8 text (byte 0x..)' of a file that does not decode as UTF-8:
    where its first such byte is (every study tool's text readers say it so)."""
    raw = path.read_bytes()
    try:
        raw.decode("utf-8")
        at = 0
    except UnicodeDecodeError as e:
        at = e.start
    line = raw[:at].count(b"\n") + 1
    return f"{path}:{line}: not UTF-8 text (byte 0x{raw[at]:02x})"


class TableError(ValueError):
    """A table file that cannot be read: the message names the file (and the line,
    where the reader tells it) and the problem."""


def read_table(path: str | Path) -> pd.DataFrame:
    """A scenario (or result) table from CSV or Parquet, by the file's suffix. A file
    that cannot be read raises TableError, naming it."""
    import pandas as pd

    path = Path(path)
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path)  # (pandas skips the byte-order mark of Excel's "CSV UTF-8")
    except OSError as e:
        raise TableError(f"{path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:  # (pandas decodes in chunks: its offset is not the file's)
        raise TableError(f"{not_utf8(path)}; save the table as UTF-8 or plain ASCII CSV") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise TableError(f"{path}: {e}") from None
    except Exception as e:  # pyarrow's errors of a file that is no Parquet
        if type(e).__module__.startswith("pyarrow"):
            raise TableError(f"{path}: not a Parquet table: {e}") from None
        raise
    if "status" in df.columns and "error" in df.columns:  # a result table
        # An all-empty error column reads back as float NaN: back to empty strings.
        df["error"] = df["error"].astype(object).where(df["error"].notna(), "").astype(str)
    for col in df.columns:  # True/False columns (stuck), empty where a scenario failed
        if df[col].dtype == object:
            values = set(df[col].dropna().unique())
            if values and values <= {True, False, "True", "False"}:
                df[col] = df[col].map(lambda v: v if pd.isna(v) else v in (True, "True")).astype("boolean")
    return df


def write_table(df: pd.DataFrame, path: str | Path) -> Path:
    """Writes a table as CSV or Parquet, by the file's suffix (directories made), with
    TableWriter: CSV floats in their shortest exact form, so a round trip is exact."""
    with TableWriter(path) as w:
        w.write(df)
    return Path(path)


class TableWriter:
    """Writes a table chunk by chunk, in order, with pyarrow's writers: Parquet
    (pyarrow.parquet.ParquetWriter) for a .parquet / .pq path, else CSV
    (pyarrow.csv.CSVWriter: a header, true/false, an empty field for a missing value,
    floats in the shortest form that reads back to the same double). Every chunk is
    cast to the first chunk's columns (a column without any value in the first chunk
    is a string column). A table pyarrow cannot convert (a column of mixed Python
    objects) is written by pandas instead, in one piece."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.parquet = self.path.suffix.lower() in (".parquet", ".pq")
        self.rows = 0
        self._writer = None
        self._schema = None

    def write(self, df: pd.DataFrame) -> None:
        import pyarrow as pa

        try:
            table = pa.Table.from_pandas(df, preserve_index=False)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            if self._writer is not None:
                raise
            self._write_pandas(df)
            return
        if self._writer is None:
            self._schema = pa.schema([f.with_type(pa.string()) if pa.types.is_null(f.type) else f
                                      for f in table.schema], metadata=table.schema.metadata)
            if self.parquet:
                import pyarrow.parquet as pq

                self._writer = pq.ParquetWriter(self.path, self._schema)
            else:
                import pyarrow.csv as pacsv

                self._writer = pacsv.CSVWriter(self.path, self._schema)
        if not table.schema.equals(self._schema, check_metadata=False):
            table = table.cast(self._schema)
        self._writer.write_table(table)
        self.rows += len(df)

    def _write_pandas(self, df):
        if self.parquet:
            df.to_parquet(self.path, index=False)
        else:
            df.to_csv(self.path, index=False, float_format="%.17g")
        self._writer = False
        self.rows += len(df)

    def close(self):
        if self._writer:
            self._writer.close()
        self._writer = None if self._writer is None else False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


# ---------------------------------------------------------------------------
# The model description: what can be set, what is read back
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Plan:
    """What a sweep sets and reads, from the model description."""
    settable: dict   # name -> (value reference, 'Real'|'Integer'|'Boolean')
    reals: tuple     # (name, vr) of the Real outputs read back
    booleans: tuple  # (name, vr) of the Boolean outputs read back
    default_stop_time: float
    default_tolerance: float | None
    integers: tuple = ()  # (name, vr) of the Integer outputs read back (stop_contacts)
    missing: tuple = ()   # names of RESULT_OUTPUTS the FMU does not declare
    starts: dict = None   # parameter name -> start value from the model description

    def output_names(self):
        """The outputs read back, in the result's column order."""
        return [n for n, _ in self.reals] + [n for n, _ in self.booleans] + [n for n, _ in self.integers]

    def has(self, name):
        """True if the FMU declares the variable `name` (any causality)."""
        return name in (self.starts or {}) or name in self.settable or name in self.output_names()


def make_plan(md, outputs=None) -> Plan:
    variables = {v.name: v for v in md.modelVariables}
    settable = {}
    for v in md.modelVariables:
        if v.causality in SETTABLE:
            kind = {"Enumeration": "Integer"}.get(v.type, v.type)
            settable[v.name] = (v.valueReference, kind)
    reals, booleans, integers, missing = [], [], [], []
    for name in (outputs or RESULT_OUTPUTS):
        v = variables.get(name)
        if v is None:
            if outputs:
                raise ValueError(f"the FMU has no variable {name!r}")
            missing.append(name)
            continue
        kind = {"Enumeration": "Integer"}.get(v.type, v.type)
        {"Real": reals, "Boolean": booleans, "Integer": integers}.get(kind, []).append(
            (name, v.valueReference))
    de = md.defaultExperiment
    stop = float(de.stopTime) if de is not None and de.stopTime is not None else 2.0
    tol = float(de.tolerance) if de is not None and de.tolerance is not None else None
    starts = {}
    for v in md.modelVariables:
        if v.start is not None:
            starts[v.name] = _typed_start(v.type, v.start)
        else:
            starts.setdefault(v.name, None)
    return Plan(settable, tuple(reals), tuple(booleans), stop, tol, tuple(integers), tuple(missing),
                starts)


def _typed_start(kind, text):
    if kind == "Boolean":
        return str(text).strip().lower() in ("true", "1")
    if kind in ("Integer", "Enumeration"):
        return int(text)
    if kind == "Real":
        return float(text)
    return text


def check_columns(columns, plan: Plan):
    """Refuses a table with a column that is neither settable nor reserved (before any
    scenario runs, so that a typo does not cost a whole sweep of error rows)."""
    unknown = [c for c in columns if c not in RESERVED and c not in plan.settable]
    if unknown:
        raise ValueError(f"scenario columns {unknown} are not parameters or inputs of the FMU "
                         f"(settable: {sorted(plan.settable)}; reserved: {list(RESERVED)})")


def result_columns(scenario_columns, plan: Plan):
    return list(scenario_columns) + plan.output_names() + ["status", "error"]


def with_missing_columns(df, plan: Plan):
    """The result table with a column for every RESULT_OUTPUTS name, in that order:
    those the FMU does not declare (plan.missing) are empty (NA), so that a table from an
    older FMU says "not available" instead of dropping the column or inventing a value."""
    import pandas as pd

    df = df.copy()
    for name in plan.missing:
        df[name] = pd.array([pd.NA] * len(df), dtype="boolean" if name in ("stuck", "in_valid_range")
                            else "Int64" if name == "stop_contacts" else "Float64")
    first = [c for c in df.columns if c not in RESULT_OUTPUTS and c not in ("status", "error")]
    return df[first + [c for c in RESULT_OUTPUTS if c in df.columns] + ["status", "error"]]


def _is_missing(value):
    return value is None or (isinstance(value, float) and math.isnan(value))


# ---------------------------------------------------------------------------
# One worker's FMU instance
# ---------------------------------------------------------------------------

# fmpy formats the FMU's printf-style log messages in a small C proxy
# (fmpy.logging.addLoggerProxy), which keeps ONE Python logger per process in a C global:
# each call replaces it, for every instance already made. A logger per runner therefore
# sent one runner's messages to another's list, and once that runner was freed, the next
# message of any FMU in the process (fmpy.simulate_fmu's too) called freed memory: a
# segmentation fault. So the proxy's logger is one dispatcher that lives as long as the
# process: it routes a message by the instance's componentEnvironment (a runner's id) to
# that runner's list, and anything else to fmpy's own printLogMessage, as if the proxy
# had not been touched. It is installed again before each scenario, so that code which
# replaced the proxy's logger in between (simulate_fmu(logger=...)) cannot redirect it.
_LOG_SINKS = {}  # componentEnvironment id -> a runner's message list
_LOG_IDS = itertools.count(1)
_LOG_STATE = {}  # "dispatcher": the C callback, "install": the struct handed to the proxy


def _dispatch_log(env, name, status, category, message):
    sink = _LOG_SINKS.get(env or 0)
    if sink is None:
        from fmpy.fmi2 import printLogMessage
        printLogMessage(env, name, status, category, message)
        return
    sink.append((int(status), (category or b"").decode("utf-8", "replace"),
                 (message or b"").decode("utf-8", "replace")))


def _log_dispatcher():
    """The process's one C logger callback (made once, never freed)."""
    if "dispatcher" not in _LOG_STATE:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        _LOG_STATE["dispatcher"] = fmi2CallbackLoggerTYPE(_dispatch_log)
    return _LOG_STATE["dispatcher"]


def _install_log_dispatcher(callbacks=None):
    """Makes the dispatcher fmpy's proxied logger. With `callbacks`, their logger (the
    dispatcher) is swapped for the proxy, as fmpy does; without, a private struct is used."""
    try:
        from fmpy.logging import addLoggerProxy
    except Exception:  # noqa: BLE001 - no proxy: the raw format string ("%s") is logged
        return
    if callbacks is None:
        from fmpy.fmi2 import fmi2CallbackFunctions
        callbacks = _LOG_STATE.get("install")
        if callbacks is None:
            callbacks = _LOG_STATE["install"] = fmi2CallbackFunctions()
        callbacks.logger = _log_dispatcher()
    addLoggerProxy(ctypes.byref(callbacks))


def extract_fmu(fmu, prefix):
    """The FMU (a path, or its bytes as shipped to a worker) extracted into a new
    temporary folder that is removed at exit: (the folder, its model description)."""
    import fmpy

    unzipdir = tempfile.mkdtemp(prefix=prefix)
    atexit.register(shutil.rmtree, unzipdir, True)
    if isinstance(fmu, (bytes, bytearray)):
        with zipfile.ZipFile(io.BytesIO(fmu)) as z:
            z.extractall(unzipdir)
    else:
        fmpy.extract(str(fmu), unzipdir)
    return unzipdir, fmpy.read_model_description(unzipdir)


class FmuRunner:
    """One FMU instance, extracted and instantiated once, reused across scenarios."""

    def __init__(self, fmu, outputs=None, instance_name="sweep"):
        """fmu: the .fmu's path, or its bytes (as shipped to a worker)."""
        from fmpy.fmi2 import FMU2Slave

        self.unzipdir, self.md = extract_fmu(fmu, "qzs_sweep_")
        self.plan = make_plan(self.md, outputs)
        self.messages = []
        self._callbacks = self._make_callbacks()
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self._instantiate()
        self.fresh = True  # no scenario run since instantiation
        self.reinstantiations = 0

    def _make_callbacks(self):
        """The FMI callbacks of this runner's instance. The logger is the process-wide
        dispatcher behind fmpy's formatting proxy (see _install_log_dispatcher); this
        runner's messages reach self.messages through its componentEnvironment id."""
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions
        from fmpy import calloc, free

        log_id = next(_LOG_IDS)
        _LOG_SINKS[log_id] = self.messages
        weakref.finalize(self, _LOG_SINKS.pop, log_id, None)
        cb = fmi2CallbackFunctions()
        cb.logger = _log_dispatcher()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = log_id
        _install_log_dispatcher(cb)
        return cb

    def _instantiate(self):
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=False)

    def _recover(self):
        """Back to the instantiated state after a failure: fmi2Reset, or (when the
        FMU refuses it, e.g. after fmi2Fatal) the raw fmi2FreeInstance, which keeps
        the library loaded, and a new instance."""
        try:
            self.fmu.reset()
            return
        except Exception:  # noqa: BLE001
            pass
        self.fmu.fmi2FreeInstance(self.fmu.component)
        self.fmu.component = None
        self._instantiate()
        self.reinstantiations += 1

    def run(self, scenario: dict, tolerance=None, stop_time=None, steps=1):
        """Runs one scenario (a dict of column -> value); returns the result row.

        A half-sine pulse (pulse_peak, pulse_duration) is stepped in PULSE_STEPS
        communication steps, each with the value and the first two time derivatives of
        the sine at its start (the FMU follows that Taylor polynomial over the step);
        then a_base is set to 0 and the rest of the run is `steps` step(s), as without
        a pulse. A table that sets a_base in the same row is refused (error row)."""
        plan = self.plan
        row = dict(scenario)
        self._clear_outputs(row)
        self.messages.clear()
        _install_log_dispatcher()  # in case other code replaced fmpy's one logger since
        try:
            if not self.fresh:
                self.fmu.reset()
            self.fresh = False
            t_stop = scenario.get("stop_time")
            t_stop = float(t_stop) if not _is_missing(t_stop) else (
                stop_time if stop_time is not None else plan.default_stop_time)
            tol = scenario.get("tolerance")
            tol = float(tol) if not _is_missing(tol) else (
                tolerance if tolerance is not None else plan.default_tolerance)
            peak, duration = (scenario.get(c) for c in PULSE_COLUMNS)
            pulse = not _is_missing(peak) and not _is_missing(duration) and float(duration) > 0.0
            if not _is_missing(peak) and (_is_missing(duration) or float(duration) <= 0.0):
                raise ValueError(f"pulse_peak = {peak} needs a pulse_duration > 0 s")
            if pulse and not _is_missing(scenario.get("a_base")):
                raise ValueError("a_base and a pulse (pulse_peak, pulse_duration) in one scenario: "
                                 "the pulse is the a_base signal; leave a_base empty")
            for name, value in scenario.items():
                if name in RESERVED or _is_missing(value):
                    continue
                vr, kind = plan.settable[name]
                if kind == "Real":
                    self.fmu.setReal([vr], [float(value)])
                elif kind == "Integer":
                    self.fmu.setInteger([vr], [int(value)])
                elif kind == "Boolean":
                    self.fmu.setBoolean([vr], [bool(value)])
                else:
                    raise ValueError(f"{name}: cannot set a {kind} variable")
            self.fmu.setupExperiment(tolerance=tol, startTime=0.0, stopTime=t_stop)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
            t_rest = 0.0  # where the steps after the pulse (or the whole run) start
            if pulse:
                t_rest = self._step_pulse(float(peak), float(duration), t_stop)
            for i in range(steps):
                if t_rest >= t_stop:
                    break
                t0 = t_rest + (t_stop - t_rest) * i / steps
                t1 = t_rest + (t_stop - t_rest) * (i + 1) / steps
                self.fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
            if plan.reals:
                values = self.fmu.getReal([vr for _, vr in plan.reals])
                row.update({name: float(v) for (name, _), v in zip(plan.reals, values)})
            if plan.booleans:
                values = self.fmu.getBoolean([vr for _, vr in plan.booleans])
                row.update({name: bool(v) for (name, _), v in zip(plan.booleans, values)})
            if plan.integers:
                values = self.fmu.getInteger([vr for _, vr in plan.integers])
                row.update({name: int(v) for (name, _), v in zip(plan.integers, values)})
            row["status"], row["error"] = "ok", ""
        except Exception as e:  # noqa: BLE001 - the scenario's failure, not the sweep's
            log = "; ".join(m for s, _, m in self.messages if s >= 1)
            row["status"] = "error"
            row["error"] = f"{e}" + (f" [FMU log: {log}]" if log else "")
            self._clear_outputs(row)
            self._recover()
            self.fresh = True
        return row

    def _clear_outputs(self, row):
        for name, _ in self.plan.reals:
            row[name] = math.nan
        for name, _ in self.plan.booleans + self.plan.integers:
            row[name] = None

    def _step_pulse(self, peak, duration, t_stop):
        """Steps a_base(t) = peak sin(pi t / duration) over [0, min(duration, t_stop)];
        returns the time reached. After the pulse a_base is 0, held."""
        if "a_base" not in self.plan.settable:
            raise ValueError("the FMU has no input a_base for a pulse")
        vr = self.plan.settable["a_base"][0]
        omega = math.pi / duration
        t_end = min(duration, t_stop)
        n = max(1, math.ceil(PULSE_STEPS * t_end / duration))
        for i in range(n):
            t0 = duration * i / PULSE_STEPS
            t1 = min(duration * (i + 1) / PULSE_STEPS, t_end)
            self.fmu.setReal([vr], [peak * math.sin(omega * t0)])
            self.fmu.setRealInputDerivatives([vr, vr], [1, 2], [peak * omega * math.cos(omega * t0),
                                                                -peak * omega * omega * math.sin(omega * t0)])
            self.fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
        # The pulse is over: a_base 0 from here, held (its derivatives zero).
        self.fmu.setReal([vr], [0.0])
        self.fmu.setRealInputDerivatives([vr, vr], [1, 2], [0.0, 0.0])
        return t_end


# ---------------------------------------------------------------------------
# Per-worker cache and the Dask task
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FmuBlob:
    """The FMU's bytes, shipped to the workers once (scattered), with their digest."""
    digest: str
    data: bytes

    @classmethod
    def from_path(cls, path):
        data = Path(path).read_bytes()
        return cls(hashlib.sha256(data).hexdigest(), data)


_RUNNERS = {}
_RUNNERS_LOCK = threading.Lock()


def worker_runner(blob: FmuBlob, outputs=None) -> FmuRunner:
    """This thread's runner for the FMU `blob` (extracted and instantiated on first use)."""
    key = (blob.digest, tuple(outputs or ()), threading.get_ident())
    runner = _RUNNERS.get(key)
    if runner is None:
        runner = FmuRunner(blob.data, outputs, instance_name=f"sweep-{os.getpid()}-{threading.get_ident()}")
        with _RUNNERS_LOCK:
            _RUNNERS[key] = runner
    return runner


def run_batch(blob: FmuBlob, batch, tolerance=None, stop_time=None, outputs=None, steps=1):
    """Dask task: runs a batch [(row index, scenario dict)] on this worker's instance;
    returns [(row index, result dict)]."""
    runner = worker_runner(blob, outputs)
    return [(i, runner.run(s, tolerance=tolerance, stop_time=stop_time, steps=steps)) for i, s in batch]


# ---------------------------------------------------------------------------
# Sweeps
# ---------------------------------------------------------------------------

def _records(scenarios, plan):
    check_columns(scenarios.columns, plan)
    cols = list(scenarios.columns)
    out = []
    for i, values in enumerate(scenarios.itertuples(index=False, name=None)):
        rec = {}
        for c, v in zip(cols, values):
            if isinstance(v, np.generic):
                v = v.item()
            rec[c] = v
        out.append((i, rec))
    return out


def _frame(rows, scenarios, plan):
    import pandas as pd

    df = pd.DataFrame(rows, columns=result_columns(scenarios.columns, plan))
    for name, _ in plan.booleans:
        df[name] = df[name].astype("boolean")
    for name, _ in plan.integers:
        df[name] = df[name].astype("Int64")
    return df


BACKENDS = ("native", "fmpy")


def run_local(scenarios, fmu=None, tolerance=None, stop_time=None, outputs=None, steps=1, runner=None,
              backend="fmpy"):
    """The sweep in this process, one instance, no Dask (the direct loop). backend:
    "fmpy" (FmuRunner, the default here: the reference) or "native" (the batch
    runner, qzs/batch.py: one call for the whole table); `runner` may be
    either's runner, made beforehand."""
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: one of {', '.join(BACKENDS)}")
    if backend == "native" or (runner is not None and not isinstance(runner, FmuRunner)):
        from . import batch as qzs_batch

        runner = runner or qzs_batch.BatchRunner(fmu or default_fmu(), outputs)
        return runner.run(scenarios, tolerance=tolerance, stop_time=stop_time, steps=steps)
    runner = runner or FmuRunner(fmu or default_fmu(), outputs)
    rows = [runner.run(s, tolerance=tolerance, stop_time=stop_time, steps=steps)
            for _, s in _records(scenarios, runner.plan)]
    return _frame(rows, scenarios, runner.plan)


def plan_for(fmu, outputs=None) -> Plan:
    """The plan of the FMU file `fmu` (read once per file version: path, size and
    modification time)."""
    st = Path(fmu).stat()
    return _plan_for(str(Path(fmu).resolve()), st.st_size, st.st_mtime_ns, tuple(outputs) if outputs else None)


@functools.lru_cache(maxsize=32)
def _plan_for(path, size, mtime_ns, outputs):
    import fmpy

    return make_plan(fmpy.read_model_description(path), list(outputs) if outputs else None)


# Blobs already scattered, per client: {client: {(digest, workers): future}}. A client's
# workers keep the FMU's (and the batch library's) bytes for as long as it lives, so
# a series of sweeps on one client (a benchmark, an optimiser's generations) ships them
# once; the future is dropped with the client.
_SCATTERED = weakref.WeakKeyDictionary()


def scattered(client, blob, workers=None):
    """The future of `blob` (FmuBlob or qzs_batch.LibraryBlob) on every worker of
    `client` (or on `workers`), scattered on first use."""
    key = (type(blob).__name__, blob.digest, tuple(sorted(workers)) if workers else None)
    per_client = _SCATTERED.setdefault(client, {})
    future = per_client.get(key)
    if future is None or future.status != "finished":
        future = per_client[key] = client.scatter(blob, broadcast=True, workers=workers, hash=False)
    return future


def local_cluster(n_workers=2, threads_per_worker=1, processes=True):
    """A LocalCluster for sweeps: one FMU instance per worker thread; no dashboard."""
    from distributed import LocalCluster

    return LocalCluster(n_workers=n_workers, threads_per_worker=threads_per_worker, processes=processes,
                        dashboard_address=None, silence_logs=40)


def package_zip():
    """The qzs package's modules in a zip (once per process), for Client.upload_file:
    a worker puts a zip on its sys.path."""
    global _PACKAGE_ZIP
    if _PACKAGE_ZIP is None:
        root = Path(__file__).resolve().parent
        path = Path(tempfile.mkdtemp(prefix="qzs_package_")) / "qzs.zip"
        with zipfile.ZipFile(path, "w") as z:
            for f in sorted(root.rglob("*.py")):
                z.write(f, Path("qzs") / f.relative_to(root))
        atexit.register(shutil.rmtree, path.parent, True)
        _PACKAGE_ZIP = path
    return _PACKAGE_ZIP


_PACKAGE_ZIP = None


def run_sweep(scenarios, fmu=None, *, client=None, scheduler=None, n_workers=2, threads_per_worker=1,
              processes=True, batch_size=None, tolerance=None, stop_time=None, outputs=None, steps=1,
              progress=None, workers=None, stats=None, backend="native", library=None, sink=None):
    """The sweep on Dask distributed; returns the result table (pandas), one row per
    scenario in the table's order.

    sink: a function to receive the result table in consecutive pieces, in the table's
    order, as the tasks finish (native backend: each piece as soon as every row up to
    its end is done; fmpy: the whole table at the end); then nothing is returned, and
    the whole table is never assembled here (`qzs run` writes the pieces to its file
    while the workers run the rest).

    backend: "native" (default): each task is one partition of the table, run by one
    call of the batch runner (qzs/batch.py; the FMU's and the batch
    library's bytes are scattered to the workers once, `library` its path, default
    qzs_batch.library_path()); "fmpy": each task is a batch of rows run one by one by
    an FmuRunner through fmpy. Both give the same table, bit for bit.

    client: an existing distributed.Client; else `scheduler` (address of a running
    scheduler, e.g. tcp://host:8786), else a LocalCluster of `n_workers` workers
    (processes by default, `threads_per_worker` each), closed at the end.
    batch_size: scenarios per task (default: fmpy, about 8 tasks per worker thread, at
    most 500 scenarios each; native, about 4 tasks per worker thread, at most 20000
    scenarios each). progress: a tqdm bar on stderr (default: when stderr is a
    terminal). workers: restrict the tasks to these worker addresses.
    stats: a dict to receive timings (wall_s, tasks, batch_size).
    """
    from distributed import Client, as_completed

    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: one of {', '.join(BACKENDS)}")
    fmu = Path(fmu or default_fmu())
    plan = plan_for(fmu, outputs)
    if backend == "native":
        from . import batch as qzs_batch

        check_columns(scenarios.columns, plan)
        lib_blob = qzs_batch.LibraryBlob.from_path(library or qzs_batch.library_path())
        records = None
    else:
        records = _records(scenarios, plan)
    n_rows = len(scenarios)
    own_client = client is None
    cluster = None
    if own_client:
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = local_cluster(n_workers, threads_per_worker, processes)
            client = Client(cluster)
    try:
        if scheduler and own_client:
            # Workers elsewhere may not have the package: ship it (a zip on their sys.path).
            client.upload_file(str(package_zip()))
        started = time.perf_counter()
        blob_future = scattered(client, FmuBlob.from_path(fmu), workers)
        n_threads = sum(client.nthreads(workers).values()) if workers else sum(client.nthreads().values())
        show = progress if progress is not None else _stderr_is_tty()
        bar = None
        if show and n_rows:
            from tqdm import tqdm
            bar = tqdm(total=n_rows, unit="scenario", desc="sweep", smoothing=0.1)
        if backend == "native":
            if batch_size is None:
                batch_size = max(1, min(20000, math.ceil(n_rows / (4 * max(1, n_threads)))))
            lib_future = scattered(client, lib_blob, workers)
            # The table becomes arrays here, once; each task is one batch call on a
            # slice of them and returns arrays; the result table is made here, once.
            table, prep = qzs_batch.prepare(scenarios, plan, tolerance, stop_time)
            out_arrays, ok, messages = prep.empty_results(len(plan.output_names()))
            run_rows = prep.run_rows
            batches = [run_rows[i:i + batch_size] for i in range(0, len(run_rows), batch_size)]
            futures = {client.submit(qzs_batch.run_chunk, blob_future, lib_future, prep.arrays(rows), outputs,
                                     steps, workers=workers, pure=False): k for k, rows in enumerate(batches)}
            if bar is not None and prep.errors:
                bar.update(len(prep.errors))
            # Table row k*batch_size.. of batch k: when batches 0..k are done, the rows up
            # to the end of batch k are final (refused rows are final from the start).
            ends = [int(b[-1]) + 1 for b in batches]
            if ends:
                ends[-1] = n_rows
            done, written, next_k = [False] * len(batches), 0, 0
            for future in as_completed(futures):
                k = futures[future]
                rows = batches[k]
                prep.store(rows, future.result(), out_arrays, ok, messages)
                done[k] = True
                if bar is not None:
                    bar.update(len(rows))
                while sink is not None and next_k < len(batches) and done[next_k]:
                    sink(_frame_slice(qzs_batch, table, plan, out_arrays, ok, messages, written, ends[next_k]))
                    written, next_k = ends[next_k], next_k + 1
            if sink is not None and (written < n_rows or n_rows == 0):  # refused rows only, or none
                sink(_frame_slice(qzs_batch, table, plan, out_arrays, ok, messages, written, n_rows))
        else:
            if batch_size is None:
                batch_size = max(1, min(500, math.ceil(len(records) / (8 * max(1, n_threads)))))
            batches = [records[i:i + batch_size] for i in range(0, len(records), batch_size)]
            futures = [client.submit(run_batch, blob_future, b, tolerance, stop_time, outputs, steps,
                                     workers=workers, pure=False) for b in batches]
            rows = [None] * len(records)
            for future in as_completed(futures):
                done = future.result()
                for i, row in done:
                    rows[i] = row
                if bar is not None:
                    bar.update(len(done))
        if bar is not None:
            bar.close()
        if stats is not None:
            stats.update(wall_s=time.perf_counter() - started, tasks=len(batches), batch_size=batch_size,
                         threads=n_threads)
    finally:
        if own_client:
            client.close()
            if cluster is not None:
                cluster.close()
    if backend == "native":
        return None if sink is not None else qzs_batch.frame(table, plan, out_arrays, ok, messages)
    if sink is not None:
        sink(_frame(rows, scenarios, plan))
        return None
    return _frame(rows, scenarios, plan)


def _frame_slice(qzs_batch, table, plan, out_arrays, ok, messages, start, stop):
    """qzs_batch.frame of the table rows start..stop (their index start.., as in the
    whole table)."""
    part = table.iloc[start:stop].reset_index(drop=True)
    msgs = {i - start: t for i, t in messages.items() if start <= i < stop}
    df = qzs_batch.frame(part, plan, out_arrays[start:stop], ok[start:stop], msgs)
    df.index = df.index + start
    return df


def _stderr_is_tty():
    import sys

    try:
        return sys.stderr.isatty()
    except Exception:  # noqa: BLE001
        return False


def impact_velocity(energy, m=142.85):
    """v_start of an impact of `energy` J into mass m: sqrt(2 E / m)."""
    return np.sqrt(2.0 * np.asarray(energy, dtype=float) / m)
