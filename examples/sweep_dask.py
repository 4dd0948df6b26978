"""Scenario sweeps and design studies of the QzsIsolator FMU on Dask distributed.

  sweep_dask.py run SCENARIOS OUT [--plot [X:Y,...]]   a scenario table in, results out
  sweep_dask.py design [--mass KG] [--energy ...|--drop-height ...|--shock ...]
                       [--stroke-limit M] [--objective ...] [--b0 ...] [--x-star ...]
                                                       the user's design question
  sweep_dask.py bench [--smoke]                        throughput (1 and 2 workers)

Every option of every subcommand is explained by `sweep_dask.py SUBCOMMAND --help`.
The sweeps run on examples/qzs_sweep.py (one FMU instance per Dask worker thread, one
fmi2DoStep per impact run; a half-sine shock is stepped with interpolated inputs).

run
---
SCENARIOS is a CSV or Parquet table, one row per scenario: its columns are FMU
parameters (or the input a_base, held constant), plus optional `scenario` (an id),
`stop_time`, `tolerance` and a half-sine base shock `pulse_peak` (m/s2, signed peak of
a_base, + down) with `pulse_duration` (s). OUT gets one row per scenario: its columns,
the running extremes (x_max, x_min, a_body_peak, F_base_max, F_base_min, a_body_max,
a_body_min), E_dissipated, the end state (x, v, stuck), the validity and end-state
outputs (in_valid_range, t_left_valid_range, stroke_margin, stop_contacts, x_offset,
t_last_stick, residual_amplitude; all values at the stop time), status and error. An
output the FMU does not declare (an FMU built before SPEC 2.2's issue-19 variables) is
an empty column, and the tool names it: it is never computed or guessed.

`--plot` writes OUT's name with .png (or `--plot-file`): without a value (or with
`summary`; a bare --plot goes after SCENARIOS OUT), a summary of
x_max, x_min, a_body_peak and the residual deflection x_offset (x at the end when the
FMU has no x_offset) against the first scenario column that varies (else the row
number); with `X:Y[,X:Y...]`, one panel of column Y against column X each (`row` is the
row number). In every panel a row that left the valid range of the spring
characteristic is a red cross (in_valid_range false; with an FMU without it, the
fallback x_min < -x0 for the tanh fit, said in the legend), a row with an end stop
contact an orange triangle, failed rows are left out (their number in the title).

design
------
The question: which friction design (b0, x_star; optionally c_v) protects a payload
of `--mass` kg best against a set of impact cases, within a stroke limit?

- The isolator is the paper's design scaled to the payload by dynamic similarity
  (`scaled_design`: the paper's 142.85 kg / 2000 J design with forces * mu = m'/m and
  lengths * lambda = (E'/m')/(E/m), for the largest impact energy of the cases), so that
  x = 0 stays the static equilibrium and the paper's share of dissipated energy is kept.
  b0 and x_star are swept around the scaled values (defaults: 0.5..2 times b0 and
  0.1..1.9 times x_star, 7 values each), the other parameters stay scaled.
- The impact cases: `--energy` (J; the body hits at x = 0 with v = sqrt(2 E / m)),
  `--drop-height` (m; v = sqrt(2 g H), E = m g H), or `--shock` (half-sine base
  acceleration, body at rest in the static equilibrium). For a shock the scaling energy
  is m dv^2 / 2 with dv = 2 |A| T / pi, the velocity change of the pulse.
- A row (design x case) is feasible when the run succeeded, x_max <= --stroke-limit,
  x_min >= --rebound-limit (if given), the motion stayed in the valid range of the
  spring characteristic (the FMU's in_valid_range; with an FMU that lacks it, the
  documented fallback x_min >= -x0 for the tanh fit, valid everywhere for the geometric
  and linear models), and, with --end-stops, the body never touched a stop
  (stop_contacts = 0). A design is feasible when all its cases are.
- The objective (least is best) is its worst case over the impact cases:
  a_body_peak (m/s2, largest |a_body|), F_base_peak (N, largest |F_base|: max of
  |F_base_max| and |F_base_min|), stroke (m, x_max) or residual (m, the deviation from
  the static equilibrium left at the stop time: |x_offset| when the body is stuck
  there, |x_offset| + residual_amplitude when it still moves, its last half swing
  added; it needs the FMU's x_offset and residual_amplitude).
- Output (in --report-dir, default target/report): sweep_design_study.csv, every
  design x case row with the design, the case, every FMU setting, the FMU outputs
  (validity, end state, extremes; empty where the FMU lacks them), F_base_peak, valid
  (and valid_source: the FMU's flag or the fallback), feasible, infeasible_reason and
  objective; sweep_design_study.md, the question, the optimum, each design's worst case
  and the full table; sweep_design_study.png, the worst-case objective over
  (b0, x_star) with infeasible designs grey and hatched by reason (a design failing
  several constraints carries all their hatches), the optimum starred
  (at the optimum's c_v when c_v is swept).
- The best feasible design is printed; when it lies on the boundary of a swept range
  it is marked "on the grid edge" with the parameter and the side (widen that range:
  the true optimum may lie beyond it).
- Exit status: 0 with a feasible optimum; 3 when no design is feasible (the table,
  the report and the plot are still written, so that one sees why: the reasons per
  design); 2 for a usage error (bad ranges, an FMU without a variable the question
  needs, e.g. --end-stops on an FMU without end stops or --objective residual without
  x_offset); 1 for any other failure.

Examples:
  sweep_dask.py design --mass 50 --drop-height 0.3 0.6 4 --stroke-limit 0.3
  sweep_dask.py design --mass 50 --shock -30 6 --shock -20 11 --objective stroke
  sweep_dask.py design --energy 500 4000 8 --stroke-limit 0.8 --objective F_base_peak \\
      --b0 1000 12000 12 --x-star 0.025 0.6 6      (the earlier fixed study)

bench
-----
Throughput of the same sweep on 1 and 2 local Dask workers against the direct fmpy
loop and the native C-API sweep; writes target/report/bench/sweep_dask.json.

Common options: --fmu PATH (default $QZS_FMU, else target/fmu/QzsIsolator.fmu),
--scheduler ADDR, --workers N, --threads, --batch-size N, --tolerance TOL,
--stop-time S, --progress / --no-progress.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import qzs_sweep as qs  # noqa: E402
import scale_design  # noqa: E402

REPORT_DIR = qs.REPO_ROOT / "target" / "report"
PAPER_MASS, PAPER_ENERGY = 142.85, 2000.0  # kg, J: the paper's design point
G_PAPER = 9.82  # m/s2, the paper's g and the FMU's default; standard gravity is 9.80665
EXIT_NO_FEASIBLE = 3


# ---------------------------------------------------------------------------
# The paper's design scaled to a payload
# ---------------------------------------------------------------------------

# The paper's design (the FMU defaults, SPEC 2.2), with how each parameter scales:
# value, exponent of mu (force scale m'/m), exponent of lambda (length scale).
# The start values the scaling changes (every other parameter keeps the FMU default).
_SCALED = ("h", "a", "b0", "k", "x0", "x_star", "l1", "l2", "x_stroke_max", "x_stroke_min",
           "c1", "c2", "c_lin", "k_stop", "c_v", "c_stop", "m", "v_start")


def scaled_design(mass, energy):
    """The paper's isolator (142.85 kg, 2000 J impact) scaled by dynamic similarity to a
    payload `mass` (kg) and an impact energy `energy` (J): the FMU start values the
    scaling changes (examples/scale_design.py holds the rule: forces * mu, lengths *
    lambda, ...). x = 0 stays the static equilibrium, a_body is the paper's, and so is the
    share of the impact energy dissipated.
    """
    if not (mass > 0 and energy > 0):
        raise UsageError(f"scaled_design needs mass > 0 kg and energy > 0 J, not {mass}, {energy}")
    full = scale_design.scaled_design(mass, energy=energy, include_stops=True)
    return {name: full[name] for name in _SCALED}


def length_scale(mass, energy):
    """lambda of scaled_design(mass, energy)."""
    return scale_design.scales(mass, energy=energy)[1]


# ---------------------------------------------------------------------------
# Shared by run and design
# ---------------------------------------------------------------------------

def sweep_kwargs(args):
    return dict(scheduler=args.scheduler, n_workers=args.workers, processes=not args.threads,
                batch_size=args.batch_size, tolerance=args.tolerance, stop_time=args.stop_time,
                progress=progress_flag(args))


def progress_flag(args):
    return False if args.no_progress else (True if args.progress else None)


def missing_note(plan):
    if not plan.missing:
        return ""
    return (f"The FMU does not declare {', '.join(plan.missing)}: "
            "these columns are empty (not available; nothing is computed in their place).")


def row_parameter(res, plan, name):
    """The value of parameter `name` per row: the table's column where set, else the
    FMU's start value."""
    import pandas as pd

    start = (plan.starts or {}).get(name)
    if name in res.columns:
        return pd.to_numeric(res[name], errors="coerce").fillna(start)
    return pd.Series([start] * len(res), index=res.index, dtype=float)


def validity(res, plan):
    """(valid per row, source). The FMU's in_valid_range when it declares it; else the
    fallback of SPEC 1: the tanh fit (spring_model 1) holds for x >= -x0, so a row is
    valid when x_min >= -x0 (x0 of the row); the geometric and linear models are valid
    everywhere. NA for failed rows."""
    import pandas as pd

    ok = res["status"] == "ok"
    if "in_valid_range" not in plan.missing:
        valid = res["in_valid_range"].astype("boolean")
        source = "FMU in_valid_range"
    else:
        x0 = row_parameter(res, plan, "x0")
        tanh = row_parameter(res, plan, "spring_model") == 1
        valid = pd.Series(~tanh | (res["x_min"] >= -x0), index=res.index).astype("boolean")
        source = "fallback x_min >= -x0 (the FMU has no in_valid_range)"
    return valid.where(ok, pd.NA), source


# ---------------------------------------------------------------------------
# run
# ---------------------------------------------------------------------------

SUMMARY_PANELS = ("x_max", "x_min", "a_body_peak", "x_offset")


def cmd_run(args):
    scenarios = qs.read_table(args.scenarios)
    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    stats = {}
    res = qs.run_sweep(scenarios, fmu, stats=stats, **sweep_kwargs(args))
    res = qs.with_missing_columns(res, plan)
    qs.write_table(res, args.out)
    errors = int((res["status"] != "ok").sum())
    print(f"{len(res)} scenarios, {errors} failed, {stats['wall_s']:.2f} s "
          f"({len(res) / stats['wall_s']:,.0f} scenarios/s on {stats['threads']} worker threads) -> {args.out}")
    valid, source = validity(res, plan)
    n_out = int((valid == False).sum())  # noqa: E712 - NA (failed rows) counts as neither
    print(f"{n_out} of {int(valid.notna().sum())} runs left the valid range of the spring characteristic "
          f"({source})")
    if "stop_contacts" not in plan.missing:
        print(f"{int((res['stop_contacts'] > 0).sum())} runs touched an end stop")
    note = missing_note(plan)
    if note:
        print(note)
    if args.plot is not None:
        path = Path(args.plot_file) if args.plot_file else Path(args.out).with_suffix(".png")
        plot_run(res, plan, args.plot, path, scenarios.columns)
        print(f"plot -> {path}")


def parse_plot_spec(spec, columns):
    """'X:Y,X:Y' -> [(X, Y)]; checks the names against the result's columns."""
    pairs = []
    for item in spec.split(","):
        if item.count(":") != 1:
            raise SystemExit(f"--plot {spec!r}: each panel is X:Y (two column names), not {item!r}")
        x, y = (s.strip() for s in item.split(":"))
        for name in (x, y):
            if name != "row" and name not in columns:
                raise SystemExit(f"--plot: no column {name!r} in the result; columns: {', '.join(columns)}, row")
        pairs.append((x, y))
    return pairs


def default_axis(res, scenario_columns):
    """The first scenario column with more than one numeric value among the runs that
    succeeded (a failed row is not plotted, so it must not choose the axis), else the
    row number."""
    import pandas as pd

    ok = res["status"] == "ok"
    for c in scenario_columns:
        if c in ("scenario", "tolerance"):
            continue
        values = pd.to_numeric(res.loc[ok, c], errors="coerce")
        if len(values) and values.notna().all() and values.nunique() > 1:
            return c
    return "row"


def plot_run(res, plan, spec, path, scenario_columns):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    if spec == "summary":
        x = default_axis(res, scenario_columns)
        ys = [y if not (y == "x_offset" and "x_offset" in plan.missing) else "x" for y in SUMMARY_PANELS]
        pairs = [(x, y) for y in ys]
    else:
        pairs = parse_plot_spec(spec, list(res.columns))
    ok = res["status"] == "ok"
    valid, source = validity(res, plan)
    contact = (res["stop_contacts"].fillna(0) > 0) if "stop_contacts" not in plan.missing else \
        pd.Series(False, index=res.index)
    n = len(pairs)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 4.2 * rows), squeeze=False)
    for ax, (xc, yc) in zip(axes.flat, pairs):
        xv = pd.Series(np.arange(len(res)), index=res.index) if xc == "row" else pd.to_numeric(res[xc], errors="coerce")
        yv = pd.Series(np.arange(len(res)), index=res.index) if yc == "row" else pd.to_numeric(res[yc], errors="coerce")
        inside = ok & (valid == True)  # noqa: E712 - boolean with NA
        outside = ok & (valid == False)  # noqa: E712
        ax.plot(xv[inside], yv[inside], "o", ms=4, color="C0", label="in the valid range")
        ax.plot(xv[outside], yv[outside], "x", ms=6, color="red",
                label=f"left the valid range ({source.split(' (')[0]})")
        if contact.any():
            ax.plot(xv[ok & contact], yv[ok & contact], "^", ms=7, mfc="none", color="orange",
                    label="end stop contact")
        if yc not in ("row",) and yv[ok].isna().all():
            ax.text(0.5, 0.5, f"{yc}: not available from this FMU", transform=ax.transAxes, ha="center")
        names = dict(row="row number", x="x at the end, m", x_offset="x_offset at the end, m")
        ax.set_xlabel(names.get(xc, xc))
        ax.set_ylabel(names.get(yc, yc))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    failed = int((~ok).sum())
    fig.suptitle(f"{len(res)} scenarios" + (f", {failed} failed (not shown)" if failed else ""), fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------
# design: the question
# ---------------------------------------------------------------------------

OBJECTIVES = {
    # name: (column of the row table, unit, label, FMU outputs it needs)
    "a_body_peak": ("a_body_peak", "m/s2", "peak body acceleration |a_body|", ("a_body_peak",)),
    "F_base_peak": ("F_base_peak", "N", "peak force on the base |F_base|", ("F_base_max", "F_base_min")),
    "stroke": ("x_max", "m", "stroke x_max", ("x_max",)),
    "residual": ("residual", "m", "residual deviation from equilibrium at the end",
                 ("x_offset", "residual_amplitude", "stuck")),
}


class UsageError(ValueError):
    """The question cannot be asked: a bad option value, or an FMU without a variable
    the question needs (exit status 2)."""


def _number(text, option):
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"{option}: {text!r} is not a number") from None


def parse_values(values, option, unit, default_n=3):
    """The values of --energy / --drop-height: 'V' (one), 'V1 V2' (default_n evenly
    spaced), 'V1 V2 N' (N evenly spaced), or a comma list 'V1,V2,...' (exactly these)."""
    if len(values) == 1 and "," in values[0]:
        out = [_number(v, option) for v in values[0].split(",") if v.strip()]
    else:
        if any("," in v for v in values):
            raise UsageError(f"{option}: a comma list is one argument without spaces, e.g. 100,200,400")
        nums = [_number(v, option) for v in values]
        if len(nums) == 1:
            out = nums
        elif len(nums) == 2:
            out = list(np.linspace(nums[0], nums[1], default_n))
        elif len(nums) == 3:
            if nums[2] != int(nums[2]) or nums[2] < 1:
                raise UsageError(f"{option} {' '.join(values)}: N must be a whole number >= 1")
            out = list(np.linspace(nums[0], nums[1], int(nums[2])))
        else:
            raise UsageError(f"{option}: give V, V1 V2, V1 V2 N or a comma list V1,V2,... ({unit})")
    if not out or any(not (v > 0) for v in out):
        raise UsageError(f"{option}: every value must be > 0 {unit}, got {out}")
    return [float(v) for v in out]


def parse_grid(triple, option, unit):
    """MIN MAX N -> N evenly spaced values (N = 1: MIN alone)."""
    lo, hi, n = triple
    if n != int(n) or n < 1:
        raise UsageError(f"{option}: N must be a whole number >= 1, not {n}")
    if hi < lo:
        raise UsageError(f"{option}: MAX {hi} {unit} is below MIN {lo} {unit}")
    return np.linspace(lo, hi, int(n)) if int(n) > 1 else np.array([float(lo)])


def impact_cases(args):
    """[(case columns for the table, scenario settings)], and the scaling energy (J)."""
    m, g = args.mass, args.g
    cases = []
    if args.shock:
        for a_g, t_ms in args.shock:
            if not t_ms > 0:
                raise UsageError(f"--shock {a_g} {t_ms}: the duration must be > 0 ms")
            peak, duration = a_g * g, t_ms / 1e3
            dv = 2.0 * abs(peak) * duration / math.pi  # the pulse's velocity change
            cases.append((dict(case=f"shock {a_g:g} g / {t_ms:g} ms", energy_J=0.5 * m * dv * dv,
                               shock_peak_g=a_g, shock_duration_ms=t_ms),
                          dict(pulse_peak=peak, pulse_duration=duration, v_start=0.0, x_start=0.0,
                               start_in_equilibrium=True)))
    elif args.drop_height:
        for h in parse_values(args.drop_height, "--drop-height", "m"):
            cases.append((dict(case=f"drop {h:g} m", energy_J=m * g * h, drop_height_m=h),
                          dict(v_start=math.sqrt(2.0 * g * h), x_start=0.0, start_in_equilibrium=False)))
    else:
        for e in parse_values(args.energy or ["500", "4000", "8"], "--energy", "J"):
            cases.append((dict(case=f"impact {e:g} J", energy_J=e),
                          dict(v_start=math.sqrt(2.0 * e / m), x_start=0.0, start_in_equilibrium=False)))
    reference_energy = max(c["energy_J"] for c, _ in cases)
    if not reference_energy > 0:
        raise UsageError("the impact cases carry no energy (a shock of 0 g?)")
    return cases, reference_energy


# Parameters the study sets from its own options (per design or per case).
OWN_OPTIONS = dict(b0="--b0", x_star="--x-star", c_v="--c-v", m="--mass", g="--g", v_start="the impact option",
                   x_start="the impact option", start_in_equilibrium="the impact option",
                   a_base="--shock", end_stops="--end-stops", x_stroke_max="--stroke-limit",
                   x_stroke_min="--rebound-limit")


def parse_set(items, plan):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: NAME=VALUE")
        name, text = (s.strip() for s in item.split("=", 1))
        if name not in plan.settable:
            raise UsageError(f"--set {name}: not a parameter of the FMU")
        if name in OWN_OPTIONS:
            raise UsageError(f"--set {name}: the study sets {name} itself; use {OWN_OPTIONS[name]}")
        kind = plan.settable[name][1]
        if kind == "Boolean":
            out[name] = text.lower() in ("1", "true", "yes")
        else:
            value = _number(text, f"--set {name}")
            out[name] = int(value) if kind == "Integer" else value
    return out


class Question:
    """The user's question, resolved: the cases, the grid, the fixed settings."""

    def __init__(self, args, plan):
        self.args, self.plan = args, plan
        if not args.mass > 0:
            raise UsageError(f"--mass must be > 0 kg, not {args.mass}")
        self.cases, self.reference_energy = impact_cases(args)
        self.base = scaled_design(args.mass, self.reference_energy)
        self.lam = length_scale(args.mass, self.reference_energy)
        b0, xs, cv = self.base["b0"], self.base["x_star"], self.base["c_v"]
        self.grid = {
            "b0": parse_grid(args.b0 or (0.5 * b0, 2.0 * b0, 7), "--b0", "N"),
            "x_star": parse_grid(args.x_star or (0.1 * xs, 1.9 * xs, 7), "--x-star", "m"),
            "c_v": parse_grid(args.c_v or (cv, cv, 1), "--c-v", "N.s/m"),
        }
        if (self.grid["b0"] < 0).any() or (self.grid["x_star"] <= 0).any() or (self.grid["c_v"] < 0).any():
            raise UsageError("b0 and c_v must be >= 0, x_star > 0")
        self.stroke_limit = args.stroke_limit if args.stroke_limit is not None else self.base["x_stroke_max"]
        self.stroke_limit_given = args.stroke_limit is not None
        self.rebound_limit = args.rebound_limit
        if self.stroke_limit <= 0:
            raise UsageError(f"--stroke-limit must be > 0 m, not {self.stroke_limit}")
        if self.rebound_limit is not None and self.rebound_limit >= 0:
            raise UsageError(f"--rebound-limit must be < 0 m (x is + down), not {self.rebound_limit}")
        if args.end_stops and not plan.has("end_stops"):
            raise UsageError("--end-stops: this FMU has no end_stops parameter (an FMU built before the "
                             "end stops of SPEC 2.2); build the FMU from main, or leave --end-stops out")
        if args.end_stops and "stop_contacts" in plan.missing:
            raise UsageError("--end-stops: this FMU has no stop_contacts output to tell a contact")
        column, _, _, needs = OBJECTIVES[args.objective]
        lacking = [n for n in needs if n in plan.missing]
        if lacking:
            raise UsageError(f"--objective {args.objective} needs the FMU outputs {', '.join(needs)}; "
                             f"this FMU lacks {', '.join(lacking)}")
        self.objective_column = column
        duration = max((s.get("pulse_duration", 0.0) for _, s in self.cases), default=0.0)
        # By similarity the scaled design's motion takes sqrt(lambda) times the paper's
        # time; the FMU's DefaultExperiment (2 s) holds the paper's impact and its rebounds.
        self.stop_time = args.stop_time if args.stop_time is not None else \
            duration + plan.default_stop_time * math.sqrt(self.lam)
        self.fixed = self._fixed_settings(parse_set(args.set, plan))

    def _fixed_settings(self, overrides):
        """The FMU settings every row shares: the scaled design (those parameters the FMU
        declares), g, the stroke limits and the end stops; --set wins."""
        fixed = {k: v for k, v in self.base.items() if k not in ("b0", "x_star", "c_v", "v_start")}
        fixed["g"] = self.args.g
        fixed["x_stroke_max"] = self.stroke_limit
        if self.rebound_limit is not None:
            fixed["x_stroke_min"] = self.rebound_limit
        if self.args.end_stops:
            fixed["end_stops"] = True
        self.not_declared = sorted(k for k in fixed if k not in self.plan.settable)
        fixed = {k: v for k, v in fixed.items() if k in self.plan.settable}
        fixed.update(overrides)
        return fixed

    def designs(self):
        return [(b0, xs, cv) for cv in self.grid["c_v"] for b0 in self.grid["b0"] for xs in self.grid["x_star"]]

    def tables(self):
        """(scenario table for the FMU, metadata table) of every design x case."""
        import pandas as pd

        scen, meta = [], []
        for i, (b0, xs, cv) in enumerate(self.designs()):
            for case, settings in self.cases:
                scen.append(dict(self.fixed, b0=float(b0), x_star=float(xs), c_v=float(cv), **settings,
                                 stop_time=self.stop_time))
                meta.append(dict(design=i, **case))
        scen = pd.DataFrame(scen)
        meta = pd.DataFrame(meta)
        for col in ("drop_height_m", "shock_peak_g", "shock_duration_ms"):
            if col not in meta:
                meta[col] = np.nan
        return scen, meta[["design", "case", "energy_J", "drop_height_m", "shock_peak_g", "shock_duration_ms"]]


# ---------------------------------------------------------------------------
# design: evaluation
# ---------------------------------------------------------------------------

def evaluate_rows(res, q):
    """Adds F_base_peak, residual, valid, valid_source, feasible, infeasible_reason and
    objective to the row table."""
    import pandas as pd

    plan = q.plan
    ok = res["status"] == "ok"
    if "F_base_max" not in plan.missing and "F_base_min" not in plan.missing:
        res["F_base_peak"] = np.maximum(res["F_base_max"].abs(), res["F_base_min"].abs())
    else:
        res["F_base_peak"] = pd.array([pd.NA] * len(res), dtype="Float64")
    if "x_offset" not in plan.missing and "residual_amplitude" not in plan.missing:
        still_moving = ~res["stuck"].fillna(False).astype(bool)
        res["residual"] = res["x_offset"].abs() + res["residual_amplitude"].where(still_moving, 0.0)
    else:
        res["residual"] = pd.array([pd.NA] * len(res), dtype="Float64")
    valid, source = validity(res, plan)
    res["valid"] = valid
    res["valid_source"] = source
    reasons = [[] for _ in range(len(res))]

    def flag(mask, text):
        for i in np.flatnonzero(np.asarray(mask, dtype=bool)):
            reasons[i].append(text)

    flag(~ok, "run failed")
    flag(ok & (res["x_max"] > q.stroke_limit), "x_max > stroke limit")
    if q.rebound_limit is not None:
        flag(ok & (res["x_min"] < q.rebound_limit), "x_min < rebound limit")
    flag(ok & (valid == False).fillna(False), "left valid range")  # noqa: E712
    if q.args.end_stops:
        flag(ok & (res["stop_contacts"].fillna(0) > 0), "end stop contact")
    res["infeasible_reason"] = ["; ".join(r) for r in reasons]
    res["feasible"] = res["infeasible_reason"] == ""
    res["objective"] = pd.to_numeric(res[q.objective_column], errors="coerce").where(ok)
    return res


def per_design(res, q):
    """One row per design: the parameters, feasible (every case), the reasons, the
    worst-case objective and the case it comes from, the worst x_max and x_min."""
    import pandas as pd

    out = []
    for d, grp in res.groupby("design", sort=True):
        first = grp.iloc[0]
        worst = grp["objective"].idxmax() if grp["objective"].notna().any() else grp.index[0]
        reasons = sorted({r for text in grp["infeasible_reason"] for r in text.split("; ") if r})
        out.append(dict(design=int(d), b0=float(first["b0"]), x_star=float(first["x_star"]),
                        c_v=float(first["c_v"]), feasible=bool(grp["feasible"].all()),
                        infeasible_reason="; ".join(reasons),
                        objective=float(grp["objective"].max()) if grp["objective"].notna().all() else math.nan,
                        worst_case=str(grp.loc[worst, "case"]),
                        x_max=float(grp["x_max"].max()), x_min=float(grp["x_min"].min())))
    return pd.DataFrame(out)


def best_design(designs):
    """The feasible design with the least worst-case objective (None if none): ties go to
    the first in grid order."""
    feasible = designs[designs["feasible"] & designs["objective"].notna()]
    if feasible.empty:
        return None
    return feasible.loc[feasible["objective"].idxmin()]


def grid_edges(best, grid):
    """The swept parameters (more than one value) at whose smallest or largest value
    `best` lies: ["b0 = 1234 N is the largest b0 swept", ...]. Empty: an inner point."""
    units = dict(b0="N", x_star="m", c_v="N.s/m")
    edges = []
    for name, values in grid.items():
        values = np.asarray(values, dtype=float)
        if len(np.unique(values)) < 2:
            continue
        if best[name] == values.min():
            edges.append(f"{name} = {best[name]:.4g} {units[name]} is the smallest {name} swept")
        elif best[name] == values.max():
            edges.append(f"{name} = {best[name]:.4g} {units[name]} is the largest {name} swept")
    return edges


# ---------------------------------------------------------------------------
# design: the command
# ---------------------------------------------------------------------------

ROW_COLUMNS = ["design", "b0", "x_star", "c_v", "case", "feasible", "infeasible_reason", "objective",
               "x_max", "x_min", "a_body_peak", "F_base_peak", "E_dissipated", "valid", "in_valid_range",
               "t_left_valid_range", "x", "stuck", "x_offset", "t_last_stick", "residual_amplitude",
               "stroke_margin", "stop_contacts", "status"]


def run_design(args):
    """The study; returns (exit status, summary dict)."""
    import pandas as pd

    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    q = Question(args, plan)
    scen, meta = q.tables()
    stats = {}
    started = time.perf_counter()
    res = qs.run_sweep(scen, fmu, stats=stats, **dict(sweep_kwargs(args), stop_time=None))
    wall = time.perf_counter() - started
    res = qs.with_missing_columns(res, plan)
    res = pd.concat([meta.reset_index(drop=True), res.reset_index(drop=True)], axis=1)
    res = evaluate_rows(res, q)
    designs = per_design(res, q)
    best = best_design(designs)
    edges = grid_edges(best, q.grid) if best is not None else []

    out_dir = Path(args.report_dir) if args.report_dir else REPORT_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    front = [c for c in ROW_COLUMNS if c in res.columns]
    table = res[front + [c for c in res.columns if c not in front]]
    qs.write_table(table, out_dir / "sweep_design_study.csv")
    text = report_text(q, res, designs, best, edges, wall, stats, fmu)
    (out_dir / "sweep_design_study.md").write_text(text)
    plot_design(q, designs, best, out_dir / "sweep_design_study.png")
    summary_lines = text.split("\n## Every design")[0]
    print(summary_lines)
    print(f"wrote {out_dir / 'sweep_design_study.csv'}, .md and .png")
    summary = dict(rows=len(res), wall_s=wall, rows_per_s=len(res) / stats["wall_s"] if stats.get("wall_s") else None,
                   best=None if best is None else dict(best), edges=edges, table=table, designs=designs)
    return (0 if best is not None else EXIT_NO_FEASIBLE), summary


def fmt(v, digits=4):
    import pandas as pd

    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
        return "missing"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.{digits}g}"
    return str(v)


def md_table(df, columns):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for rec in df[columns].itertuples(index=False):
        lines.append("| " + " | ".join(fmt(v).replace("|", "/") for v in rec) + " |")
    return "\n".join(lines) + "\n"


def question_text(q):
    a = q.args
    cases = ", ".join(c["case"] for c, _ in q.cases)
    grid = "; ".join(f"{n} {v.min():.4g}..{v.max():.4g} ({len(v)} values)" if len(v) > 1 else f"{n} = {v[0]:.4g}"
                     for n, v in q.grid.items())
    _, unit, label, _ = OBJECTIVES[a.objective]
    limit = (f"x_max <= {q.stroke_limit:.4g} m" + ("" if q.stroke_limit_given else
                                                    " (the scaled design's x_stroke_max: no --stroke-limit given)"))
    rebound = f", x_min >= {q.rebound_limit:.4g} m" if q.rebound_limit is not None else ""
    stops = ", end stops on (no contact allowed)" if a.end_stops else ""
    return (f"Payload {a.mass:g} kg, g = {a.g:g} m/s2; cases: {cases}. The isolator: the paper's design "
            f"scaled to {a.mass:g} kg and {q.reference_energy:.4g} J (the largest case; length scale "
            f"lambda = {q.lam:.4g}: b0 = {q.base['b0']:.5g} N, x_star = {q.base['x_star']:.4g} m, "
            f"x0 = {q.base['x0']:.4g} m, h = {q.base['h']:.5g} N, a = {q.base['a']:.5g} N, k = {q.base['k']:.4g} 1/m). "
            f"Swept: {grid}. Feasible: {limit}{rebound}, in the valid range at every case{stops}. "
            f"Objective: least worst-case {label}, {unit} ({a.objective}). Runs of {q.stop_time:.4g} s "
            f"(end state at that time), tolerance {a.tolerance if a.tolerance is not None else q.plan.default_tolerance}."
            + (f" --set: {', '.join(f'{k}={v}' for k, v in parse_set(a.set, q.plan).items())}." if a.set else ""))


def report_text(q, res, designs, best, edges, wall, stats, fmu):
    a = q.args
    _, unit, label, _ = OBJECTIVES[a.objective]
    n_feasible = int(designs["feasible"].sum())
    lines = ["# Design study (examples/sweep_dask.py design)\n",
             question_text(q) + "\n",
             f"{len(res)} runs ({len(designs)} designs x {len(q.cases)} case{'s' if len(q.cases) > 1 else ''}) in {wall:.1f} s with the "
             f"cluster's start ({len(res) / stats['wall_s']:,.0f} runs/s on {stats['threads']} worker threads). "
             f"FMU: `{fmu}`. Validity: {res['valid_source'].iloc[0]}.\n"]
    note = missing_note(q.plan)
    if note:
        lines.append(note + "\n")
    if q.not_declared:
        lines.append(f"Not set (the FMU has no such parameter): {', '.join(q.not_declared)}.\n")
    if best is None:
        lines.append(f"**No feasible design**: none of the {len(designs)} designs meets the constraints at every "
                     f"case. Reasons: " + "; ".join(
                         f"{r} ({int(designs['infeasible_reason'].str.contains(r, regex=False).sum())} designs)"
                         for r in sorted({r for t in designs['infeasible_reason'] for r in t.split('; ') if r}))
                     + ". Widen the ranges, relax the limits or change the cases.\n")
    else:
        rows = res[res["design"] == best["design"]]
        lines.append(f"**Best feasible design: b0 = {best['b0']:.5g} N, x_star = {best['x_star']:.4g} m"
                     + (f", c_v = {best['c_v']:.4g} N.s/m" if len(q.grid['c_v']) > 1 or best['c_v'] else "")
                     + f"**: worst-case {label} {best['objective']:.5g} {unit} ({best['worst_case']}); "
                     f"x_max {best['x_max']:.4g} m (limit {q.stroke_limit:.4g} m), x_min {best['x_min']:.4g} m. "
                     f"{n_feasible} of {len(designs)} designs are feasible.\n")
        if edges:
            lines.append("**On the grid edge**: " + "; ".join(edges)
                         + ". The optimum may lie beyond the swept range: widen it there.\n")
        else:
            lines.append("The optimum is an inner point of the swept grid (not on its edge).\n")
        ref = designs[np.isclose(designs["b0"], q.base["b0"]) & np.isclose(designs["x_star"], q.base["x_star"])
                      & np.isclose(designs["c_v"], q.base["c_v"])]
        if len(ref):
            r = ref.iloc[0]
            lines.append(f"The scaled paper design (b0 {q.base['b0']:.5g} N, x_star {q.base['x_star']:.4g} m): "
                         f"worst-case {a.objective} {r['objective']:.5g} {unit}, "
                         + ("feasible" if r["feasible"] else f"infeasible ({r['infeasible_reason']})") + ".\n")
        lines.append("The best design at each case:\n")
        lines.append(md_table(rows, ["case", "objective", "x_max", "x_min", "a_body_peak", "F_base_peak", "valid",
                                     "x", "stuck", "x_offset", "residual_amplitude", "t_last_stick",
                                     "stroke_margin", "stop_contacts"]))
    lines.append("\n## Every design (worst case over the cases)\n")
    lines.append(md_table(designs, ["design", "b0", "x_star", "c_v", "feasible", "infeasible_reason", "objective",
                                    "worst_case", "x_max", "x_min"]))
    lines.append("\n## Every design x case\n")
    lines.append("`missing`: the FMU does not declare that output. `objective`: the row's "
                 f"{a.objective} ({unit}).\n\n")
    lines.append(md_table(res, [c for c in ROW_COLUMNS if c in res.columns]))
    return "\n".join(lines)


def cell_edges(values):
    """Cell boundaries around sorted grid values (midpoints; a single value gets +-5 %)."""
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        half = 0.05 * abs(v[0]) if v[0] else 0.5
        return np.array([v[0] - half, v[0] + half])
    mids = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mids[0] - v[0])], mids, [v[-1] + (v[-1] - mids[-1])]])


HATCHES = {"x_max > stroke limit": "///", "left valid range": "xx", "end stop contact": "..",
           "x_min < rebound limit": "\\\\\\", "run failed": "oo"}


def plot_design(q, designs, best, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    a = q.args
    _, unit, label, _ = OBJECTIVES[a.objective]
    c_v = best["c_v"] if best is not None else q.grid["c_v"][0]
    sl = designs[np.isclose(designs["c_v"], c_v)]
    b0s, xss = np.sort(sl["b0"].unique()), np.sort(sl["x_star"].unique())
    obj = sl.pivot(index="x_star", columns="b0", values="objective").loc[xss, b0s].values
    feas = sl.pivot(index="x_star", columns="b0", values="feasible").loc[xss, b0s].values.astype(bool)
    why = sl.pivot(index="x_star", columns="b0", values="infeasible_reason").loc[xss, b0s].values
    be, xe = cell_edges(b0s), cell_edges(xss)
    fig, ax = plt.subplots(figsize=(8.5, 6.0))
    masked = np.ma.masked_where(~feas | np.isnan(obj), obj)
    mesh = ax.pcolormesh(be, xe, masked, shading="flat", cmap="viridis")
    if masked.count():
        fig.colorbar(mesh, ax=ax, label=f"worst-case {label}, {unit}")
    used = set()
    for i in range(len(xss)):
        for j in range(len(b0s)):
            if feas[i, j]:
                continue
            reasons = [r for r in why[i, j].split("; ") if r]
            hatch = "".join(HATCHES.get(r, "++") for r in reasons)
            used.update(reasons)
            ax.add_patch(Rectangle((be[j], xe[i]), be[j + 1] - be[j], xe[i + 1] - xe[i], facecolor="lightgrey",
                                   edgecolor="dimgrey", hatch=hatch, lw=0.0))
    # The designs actually run (the cells are only their neighbourhoods).
    gb, gx = np.meshgrid(b0s, xss)
    ax.plot(gb.ravel(), gx.ravel(), ".", color="black", ms=2.5)
    handles = [Patch(facecolor="lightgrey", edgecolor="dimgrey", hatch=HATCHES.get(r, "++"), label=f"infeasible: {r}")
               for r in sorted(used)]
    if best is not None:
        handles += ax.plot(best["b0"], best["x_star"], marker="*", ls="none", color="white", markeredgecolor="black",
                           markersize=18, label=f"optimum: b0 {best['b0']:.4g} N, x_star {best['x_star']:.3g} m, "
                                                f"{best['objective']:.4g} {unit}")
    base_b0, base_xs = q.base["b0"], q.base["x_star"]
    if be[0] <= base_b0 <= be[-1] and xe[0] <= base_xs <= xe[-1]:
        handles += ax.plot(base_b0, base_xs, marker="o", ls="none", color="orange", markeredgecolor="black",
                           label="scaled paper design")
    ax.set_xlim(be[0], be[-1])
    ax.set_ylim(xe[0], xe[-1])
    ax.set_xlabel("b0, N (friction scale)")
    ax.set_ylabel("x_star, m (end of the friction ramp)")
    title = (f"{a.mass:g} kg, {len(q.cases)} case(s) ({q.cases[0][0]['case']}"
             + (f" .. {q.cases[-1][0]['case']}" if len(q.cases) > 1 else "") + f"), x_max <= {q.stroke_limit:.3g} m"
             + (f", c_v = {c_v:.4g} N.s/m" if len(q.grid["c_v"]) > 1 else "")
             + ("\nno feasible design" if best is None else ""))
    ax.set_title(title, fontsize=10)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def cmd_design(args):
    status, _ = run_design(args)
    if status == EXIT_NO_FEASIBLE:
        print("no feasible design: exit status 3", file=sys.stderr)
    return status


# ---------------------------------------------------------------------------
# bench
# ---------------------------------------------------------------------------

def bench_table(smoke):
    """The native sweep's grid (examples/sweep.rs): energy x b0 x x_star, tolerance 1e-6."""
    import pandas as pd

    n_e, n_b, n_x = (10, 5, 4) if smoke else (25, 20, 20)
    rows = [dict(v_start=float(qs.impact_velocity(e, PAPER_MASS)), b0=b0, x_star=xs)
            for xs in np.linspace(0.1, 0.575, n_x) for b0 in np.linspace(1500.0, 5300.0, n_b)
            for e in np.linspace(500.0, 5000.0, n_e)]
    return pd.DataFrame(rows)


def cmd_bench(args):
    from distributed import Client

    smoke = args.smoke
    table = bench_table(smoke)
    n = len(table)
    tol = 1e-6
    repeats = 1 if smoke else 3
    fmu = Path(args.fmu or qs.default_fmu())

    # The direct loop: one instance in this process, no Dask.
    runner = qs.FmuRunner(fmu)
    qs.run_local(table.iloc[:20], runner=runner, tolerance=tol)  # warm-up
    direct_walls, local = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        local = qs.run_local(table, runner=runner, tolerance=tol)
        direct_walls.append(time.perf_counter() - t0)
    direct = statistics.median(direct_walls)

    t_start = time.perf_counter()
    cluster = qs.local_cluster(n_workers=2, threads_per_worker=1, processes=True)
    client = Client(cluster)
    client.wait_for_workers(2)
    startup = time.perf_counter() - t_start
    addrs = sorted(client.scheduler_info()["workers"])
    try:
        # Warm-up: every worker extracts and instantiates the FMU once.
        qs.run_sweep(table.iloc[:40], fmu, client=client, tolerance=tol, progress=False, batch_size=5)
        walls = {1: [], 2: []}
        same = True
        for _ in range(repeats):
            for k, workers in ((1, addrs[:1]), (2, addrs)):
                st = {}
                res = qs.run_sweep(table, fmu, client=client, tolerance=tol, progress=False, workers=workers,
                                   stats=st)
                walls[k].append(st["wall_s"])
                same &= bool(res.drop(columns=["error"]).equals(local.drop(columns=["error"])))
        ok = int((res["status"] == "ok").sum())
    finally:
        client.close()
        cluster.close()
    w1, w2 = statistics.median(walls[1]), statistics.median(walls[2])

    native = None
    sweep_json = qs.REPO_ROOT / "target" / "report" / "bench" / "sweep.json"
    if sweep_json.exists():
        native = json.loads(sweep_json.read_text())
    us = lambda s: s / n * 1e6  # noqa: E731
    out = dict(smoke=smoke, scenarios=n, tolerance=tol, repeats=repeats, ok=ok,
               cluster_startup_s=startup,
               direct=dict(wall_s=direct, us_per_scenario=us(direct), scenarios_per_s=n / direct),
               dask_1=dict(wall_s=w1, us_per_scenario=us(w1), scenarios_per_s=n / w1),
               dask_2=dict(wall_s=w2, us_per_scenario=us(w2), scenarios_per_s=n / w2),
               dask_equals_direct=same,
               native_us_per_scenario_1_thread=native.get("us_per_scenario_1_thread") if native else None,
               native_scenarios_per_s_2_threads=native.get("scenarios_per_s") if native else None,
               native_scenarios=native.get("scenarios") if native else None)
    if native:
        nat = native["us_per_scenario_1_thread"]
        out["overhead_us_per_scenario"] = dict(direct=us(direct) - nat, dask_1=us(w1) - nat)
    bench_dir = qs.REPO_ROOT / "target" / "report" / "bench"
    bench_dir.mkdir(parents=True, exist_ok=True)
    (bench_dir / "sweep_dask.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps(out, indent=1, sort_keys=True))


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------

def _common(p):
    p.add_argument("--fmu", default=None, metavar="PATH",
                   help="the FMU (default: $QZS_FMU if set, else target/fmu/QzsIsolator.fmu)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: none, a "
                        "LocalCluster is started and closed)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="LocalCluster workers (default: 2); ignored with --scheduler")
    p.add_argument("--threads", action="store_true",
                   help="LocalCluster workers as threads of this process instead of processes "
                        "(default: off, worker processes); starts faster, suits small sweeps")
    p.add_argument("--batch-size", type=int, default=None, metavar="N",
                   help="scenarios per Dask task (default: about 8 tasks per worker thread, at most 500)")
    p.add_argument("--tolerance", type=float, default=None, metavar="TOL",
                   help="relative tolerance of the FMU's integrator, unless a row has its own "
                        "(default: the FMU's DefaultExperiment, 1e-8)")
    p.add_argument("--progress", action="store_true",
                   help="a tqdm progress bar even when stderr is no terminal (default: only on a terminal)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: only on a terminal)")


class _Formatter(argparse.RawDescriptionHelpFormatter):
    pass


def build_parser():
    ap = argparse.ArgumentParser(prog="sweep_dask.py", description=__doc__.split("\n\n")[0],
                                 formatter_class=_Formatter,
                                 epilog="Each subcommand has its own --help. Documentation: the module docstring "
                                        "of examples/sweep_dask.py.")
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{run,design,bench}")

    p = sub.add_parser("run", help="a scenario table in, the result table out (optionally a plot)",
                       formatter_class=_Formatter, description=__doc__.split("run\n---\n")[1].split("design\n---")[0])
    p.add_argument("scenarios", metavar="SCENARIOS",
                   help="scenario table, .csv or .parquet: columns are FMU parameters or a_base, plus scenario, "
                        "stop_time (s), tolerance, pulse_peak (m/s2, signed, + down), pulse_duration (s)")
    p.add_argument("out", metavar="OUT", help="result table to write, .csv or .parquet (by the suffix)")
    _common(p)
    p.add_argument("--stop-time", type=float, default=None, metavar="S",
                   help="stop time of a row without its own stop_time, s (default: the FMU's DefaultExperiment, 2 s)")
    p.add_argument("--plot", nargs="?", const="summary", default=None, metavar="X:Y[,X:Y...]",
                   help="also write a plot: without a value (or 'summary') a summary (x_max, x_min, a_body_peak, "
                        "x_offset against the first varying scenario column); with X:Y pairs one panel of column "
                        "Y against column X each ('row' = row number). Rows out of the valid range are red "
                        "crosses. Put a bare --plot after SCENARIOS OUT, or it takes SCENARIOS as its value "
                        "(default: no plot)")
    p.add_argument("--plot-file", default=None, metavar="PATH",
                   help="where --plot writes the PNG (default: OUT with the suffix .png)")

    p = sub.add_parser("design", help="the user's design question: best friction design for a payload, "
                                      "impact cases and a stroke limit",
                       formatter_class=_Formatter,
                       description=__doc__.split("design\n------\n")[1].split("bench\n-----")[0])
    p.add_argument("--mass", type=float, default=PAPER_MASS, metavar="KG",
                   help=f"payload mass m, kg (default: {PAPER_MASS}, the paper's)")
    p.add_argument("--g", type=float, default=G_PAPER, metavar="M_S2",
                   help=f"gravity, m/s2, passed to the FMU and used for the drop velocity sqrt(2 g H) and the "
                        f"shock amplitude in g (default: {G_PAPER}, the paper's and the FMU's; standard "
                        "gravity is 9.80665)")
    impact = p.add_mutually_exclusive_group()
    impact.add_argument("--energy", nargs="+", default=None, metavar="E",
                        help="impact energies, J: 'E' one case, 'E1 E2' 3 cases from E1 to E2, 'E1 E2 N' N cases, "
                             "or a comma list 'E1,E2,...'; the body hits at x = 0 with v = sqrt(2 E / m) "
                             "(default when no impact option is given: 500 4000 8)")
    impact.add_argument("--drop-height", nargs="+", default=None, metavar="H",
                        help="drop heights, m, given like --energy ('H', 'H1 H2', 'H1 H2 N', 'H1,H2,...'); "
                             "impact velocity sqrt(2 g H), energy m g H (default: not used)")
    impact.add_argument("--shock", nargs=2, type=float, action="append", default=None, metavar=("A_G", "T_MS"),
                        help="a half-sine base shock a_base(t) = A_G g sin(pi t / T) for 0 <= t <= T: A_G the "
                             "signed peak in g (SPEC sign, a_base + down: NEGATIVE pushes the base up into the "
                             "body, compressing the isolator), T_MS the duration in ms; the body starts at rest "
                             "in its static equilibrium. Repeat for several cases (default: not used)")
    p.add_argument("--stroke-limit", type=float, default=None, metavar="M",
                   help="compression limit, m: feasible only if x_max <= M at every case; also sets the FMU's "
                        "x_stroke_max (and the lower end stop with --end-stops) (default: the scaled design's "
                        "x_stroke_max, 0.8 m times lambda)")
    p.add_argument("--rebound-limit", type=float, default=None, metavar="M",
                   help="rebound limit, m, negative: feasible only if x_min >= M; also sets the FMU's "
                        "x_stroke_min (default: not checked; the FMU's x_stroke_min is the scaled design's, "
                        "-0.3 m times lambda)")
    p.add_argument("--end-stops", action="store_true",
                   help="turn the FMU's end stops on (at x_stroke_max and x_stroke_min); a row with a stop "
                        "contact (stop_contacts > 0) is infeasible (default: off; needs an FMU with end stops)")
    p.add_argument("--objective", choices=sorted(OBJECTIVES), default="a_body_peak",
                   help="what to minimise, its worst case over the cases: a_body_peak (m/s2), F_base_peak "
                        "(N, max |F_base|), stroke (m, x_max), residual (m: |x_offset| if stuck at the end, "
                        "else |x_offset| + residual_amplitude) (default: a_body_peak)")
    p.add_argument("--b0", nargs=3, type=float, default=None, metavar=("MIN", "MAX", "N"),
                   help="friction scale b0 swept, N: N values from MIN to MAX (N = 1: MIN only) "
                        "(default: 0.5 to 2 times the scaled design's b0, 7 values)")
    p.add_argument("--x-star", nargs=3, type=float, default=None, metavar=("MIN", "MAX", "N"),
                   help="end of the friction ramp x_star swept, m: N values from MIN to MAX "
                        "(default: 0.1 to 1.9 times the scaled design's x_star, 7 values)")
    p.add_argument("--c-v", nargs=3, type=float, default=None, metavar=("MIN", "MAX", "N"),
                   help="viscous damping c_v swept, N.s/m: N values from MIN to MAX; the plot shows the "
                        "optimum's c_v (default: not swept, c_v = 0 as in the paper)")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE",
                   help="hold another FMU parameter at VALUE in every run, over the scaled design, e.g. "
                        "--set friction_model=1 --set k_stop=5e6; repeatable; not for what the options above "
                        "set (b0, x_star, c_v, m, g, v_start, x_start, start_in_equilibrium, a_base, end_stops, "
                        "x_stroke_max, x_stroke_min) (default: none)")
    p.add_argument("--stop-time", type=float, default=None, metavar="S",
                   help="length of every run, s; the end state (x, stuck, x_offset, residual_amplitude, ...) "
                        "is read there (default: the FMU's DefaultExperiment 2 s times sqrt(lambda), the "
                        "scaled design's time scale, plus the longest shock)")
    p.add_argument("--report-dir", default=None, metavar="DIR",
                   help="where sweep_design_study.csv, .md and .png go (default: target/report)")
    _common(p)

    p = sub.add_parser("bench", help="throughput on 1 and 2 local workers vs the direct loop",
                       formatter_class=_Formatter, description=__doc__.split("bench\n-----\n")[1].split("\n\n")[0])
    p.add_argument("--smoke", action="store_true",
                   help="a small grid of 200 scenarios, one repeat (default: 10000 scenarios, 3 repeats)")
    p.add_argument("--fmu", default=None, metavar="PATH",
                   help="the FMU (default: $QZS_FMU if set, else target/fmu/QzsIsolator.fmu)")
    return ap


def main(argv=None):
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        if args.cmd == "run":
            return cmd_run(args) or 0
        if args.cmd == "design":
            return cmd_design(args)
        return cmd_bench(args) or 0
    except UsageError as e:  # the question cannot be asked of this FMU, or a bad range
        ap.exit(2, f"sweep_dask.py {args.cmd}: error: {e}\n")


if __name__ == "__main__":
    sys.exit(main())
