"""`qzs run`: a scenario table in, the result table out (optionally a plot)."""

from __future__ import annotations

import time
from pathlib import Path

from .. import sweep as qs
from ..plots import plot_run
from .question import UsageError, missing_note, out_dir, parse_set_any, record_columns, sweep_kwargs


EXAMPLE = 'qzs run scenarios.csv --out target/report --plot'

HELP = """\
SCENARIOS is a CSV or Parquet table, one row per scenario: its columns are FMU
parameters (or the input a_base, held constant), plus optional `scenario` (an id),
`stop_time`, `tolerance` and a half-sine base shock `pulse_peak` (m/s2, signed peak of
a_base, + down) with `pulse_duration` (s). DIR/run.parquet (or run.csv with --format csv) gets one row per scenario: its columns,
the running extremes (x_max, x_min, a_body_peak, F_base_max, F_base_min, a_body_max,
a_body_min), E_dissipated, the end state (x, v, stuck), the validity and end-state
outputs (in_valid_range, t_left_valid_range, stroke_margin, stop_contacts, x_offset,
t_last_stick, residual_amplitude; all values at the stop time), status and error. An
output the FMU does not declare (an FMU built before SPEC 2.2's end stop and validity variables) is
an empty column, and the tool names it: it is never computed or guessed.

`--plot` writes DIR/run.png: without a value (or with `summary`), a summary of
x_max, x_min, a_body_peak and the residual deflection x_offset (x at the end when the
FMU has no x_offset) against the first scenario column that varies (else the row
number); with `X:Y[,X:Y...]`, one panel of column Y against column X each (`row` is the
row number). In every panel a row that left the valid range of the spring
characteristic is a red cross (in_valid_range false; with an FMU without it, the
fallback x_min < -x0 for the tanh fit, said in the legend), a row with an end stop
contact an orange triangle, failed rows are left out (their number in the title).
"""


class RunRecords:
    """The sink of `qzs run`'s sweep: each piece of the result table gets its record
    columns and goes to the file at once (qs.TableWriter), while the workers run the
    rest; the counts the command prints are kept, and the pieces only for --plot."""

    def __init__(self, path, plan, keep):
        self.writer = qs.TableWriter(path)
        self.plan, self.keep = plan, keep
        self.pieces = []
        self.rows = self.failed = self.invalid = self.judged = self.contacts = 0
        self.source = ""

    def __call__(self, piece):
        piece = record_columns(qs.with_missing_columns(piece, self.plan), self.plan)
        self.writer.write(piece)
        self.rows += len(piece)
        self.failed += int((piece["status"] != "ok").sum())
        valid = piece["valid"]
        self.invalid += int((valid == False).sum())  # noqa: E712 - NA (failed rows) counts as neither
        self.judged += int(valid.notna().sum())
        if len(piece):
            self.source = str(piece["valid_source"].iloc[0])
        if "stop_contacts" not in self.plan.missing:
            self.contacts += int((piece["stop_contacts"] > 0).sum())
        if self.keep:
            self.pieces.append(piece)


def cmd_run(args):
    import pandas as pd

    started = time.perf_counter()
    try:
        scenarios = qs.read_table(args.scenarios)
    except qs.TableError as e:
        raise UsageError(str(e)) from None
    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    for name, value in parse_set_any(args.set, plan).items():
        scenarios[name] = value
    folder = out_dir(args)
    path = folder / f"run.{args.format}"
    stats = {}
    records = RunRecords(path, plan, keep=args.plot is not None)
    try:
        qs.run_sweep(scenarios, fmu, stats=stats, sink=records, **sweep_kwargs(args))
    finally:
        records.writer.close()
    wall = time.perf_counter() - started
    print(f"{records.rows} scenarios, {records.failed} failed: {wall:.2f} s from reading the table to the last "
          f"row written ({records.rows / wall:,.0f} scenarios/s), the sweep {stats['wall_s']:.2f} s "
          f"({records.rows / stats['wall_s']:,.0f} scenarios/s on {stats['threads']} worker threads) -> {path}")
    print(f"{records.invalid} of {records.judged} runs left the valid range of the spring characteristic "
          f"({records.source})")
    if "stop_contacts" not in plan.missing:
        print(f"{records.contacts} runs touched an end stop")
    note = missing_note(plan)
    if note:
        print(note)
    if args.plot is not None:
        res = pd.concat(records.pieces) if records.pieces else None
        png = path.with_suffix(".png")
        plot_run(res, plan, args.plot, png, scenarios.columns)
        print(f"plot -> {png}")

