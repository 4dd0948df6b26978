"""Scenario sweeps and design studies of the QzsIsolator FMU on Dask distributed.

  sweep_dask.py run SCENARIOS OUT [--plot [X:Y,...]]   a scenario table in, results out
  sweep_dask.py design [--mass KG] [--energy ...|--drop-height ...|--shock ...]
                       [--stroke-limit M] [--objective ...] [--b0 ...] [--x-star ...]
                                                       the user's design question
  sweep_dask.py montecarlo --param NAME=normal:MEAN:SD|uniform:LOW:HIGH ... [--samples N]
                                                       robustness: quantiles and sensitivities
  sweep_dask.py optimize [the options of design]       differential evolution vs the grid
  sweep_dask.py bench [--smoke]                        throughput (1 and 2 workers)

Every option of every subcommand is explained by `sweep_dask.py SUBCOMMAND --help`.
The sweeps run on examples/qzs_sweep.py: by default each Dask task is one partition of
the table, run by one call of the batch runner over the FMU's C API
(examples/qzs_batch.py, batch/), one instance per call; `--backend fmpy` runs it row by
row through fmpy instead (the same results, bit for bit). One fmi2DoStep per impact
run; a half-sine shock is stepped with interpolated inputs.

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

montecarlo
----------
The question: how robust is a design to its manufacturing tolerances and to the
spread of its load? Each `--param NAME=normal:MEAN:SD` or `NAME=uniform:LOW:HIGH` gives
a parameter's distribution (an FMU Real parameter such as b0, x_star, h, k, a, x0, c1,
m, or the pseudo-parameters energy, J, and drop_height, m, which set v_start); every
other parameter is the FMU's start value or `--set NAME=VALUE`. `--samples` runs are
drawn (each parameter from its own stream of (--seed, its name), so a parameter's
samples do not change when others are added) and run on Dask like `run`.

- Output: a table of the quantiles P50, P95 and P99.9 (each with its distribution-free
  95 % interval, from the order statistics) of the peak body acceleration a_body_peak,
  the stroke x_max and the peak base force max(|F_base_max|, |F_base_min|), their max,
  and the share of runs that left the valid range of the spring characteristic
  (in_valid_range false); failed runs are counted and left out. The sensitivity of
  each output to each parameter is Spearman's rank correlation over the samples.
  Written to --report-dir: montecarlo.md, montecarlo.json, montecarlo_hist.png (the
  histograms, runs out of the valid range in red, the quantiles marked),
  montecarlo_sensitivity.png; `--out` writes every sample and its outputs.

Example (the paper's design, 2 % on b0, 1 mm on x_star, 3 kg on the payload, the
impact energy uniform between 1800 and 2200 J):
  sweep_dask.py montecarlo --samples 100000 --param b0=normal:3366.69:67 \
      --param x_star=normal:0.35:0.001 --param m=normal:142.85:3 --param energy=uniform:1800:2200

optimize
--------
The design question of `design` (the same options: payload, cases, stroke limit,
objective, and --b0, --x-star, --c-v as the bounds: MIN and MAX, N is not used; c_v
is optimised when its MAX > MIN) answered by scipy's differential evolution inside the
bounds instead of on a grid. Each generation is one batch of the batch runner (every
candidate x case, in this process: a population of 30 takes milliseconds, less than a
Dask round trip). The minimised function is the worst-case objective plus a penalty
for the constraints: --penalty times the scaled paper design's objective per unit of
violation (the stroke's overshoot over --stroke-limit relative to it, the rebound's,
1 per case out of the valid range or touching a stop, 10 per failed run). The result
is checked with the rules of `design` and compared with the optimum of `design`'s grid
(the same question, through the same runner); both go to optimize.md and .json in
--report-dir. Exit status 0 with a feasible optimum, 3 without.

Example:
  sweep_dask.py optimize --mass 50 --drop-height 0.3 0.6 --stroke-limit 0.3

bench
-----
Throughput of the same sweep on 1 and 2 local Dask workers, native backend at
tolerances 1e-6 and 1e-8, each beside the native C-API sweep (examples/sweep.rs, run
just before at the same tolerance), the fmpy backend and the direct fmpy loop (the
baseline), and the Monte Carlo study's wall time on 1 and 2 workers (10^6 samples and
10^5 for the quantiles' convergence; --smoke: a few thousand); writes
target/report/bench/sweep_dask.json.

Common options: --fmu PATH (default $QZS_FMU, else target/fmu/QzsIsolator.fmu),
--scheduler ADDR, --workers N, --threads, --batch-size N, --tolerance TOL,
--stop-time S, --progress / --no-progress, --backend native|fmpy (default native: the
batch runner, examples/qzs_batch.py), --batch-lib PATH.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
import zlib
from dataclasses import dataclass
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
                batch_size=args.batch_size, tolerance=args.tolerance, stop_time=getattr(args, "stop_time", None),
                progress=progress_flag(args), backend=args.backend, library=args.batch_lib)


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
# montecarlo: the design's robustness to manufacturing tolerances
# ---------------------------------------------------------------------------

# Pseudo-parameters a distribution may be given for; they set v_start.
DERIVED = {"energy": "J: v_start = sqrt(2 energy / m)", "drop_height": "m: v_start = sqrt(2 g drop_height)"}
MC_QUANTILES = (0.5, 0.95, 0.999)
# name, unit, label: the three outputs the study gives quantiles of.
MC_METRICS = (("a_body_peak", "m/s2", "peak body acceleration abs(a_body)"),
              ("x_max", "m", "stroke x_max"),
              ("F_base_peak", "N", "peak base force abs(F_base)"))
MC_OUTPUTS = ("a_body_peak", "x_max", "x_min", "F_base_max", "F_base_min", "in_valid_range")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: normal (a = mean, b = standard deviation) or
    uniform (a = low, b = high)."""
    name: str
    kind: str
    a: float
    b: float

    def sample(self, n, seed):
        """n samples from this parameter's own stream: numpy's PCG64 seeded with
        (seed, crc32 of the name), so a parameter's samples do not depend on which
        other parameters vary or in what order they are given, and the first n of a
        larger N are the same numbers."""
        rng = np.random.default_rng([int(seed), zlib.crc32(self.name.encode())])
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        return rng.uniform(self.a, self.b, n)

    def describe(self):
        return (f"{self.name} ~ normal(mean {self.a:.6g}, sd {self.b:.4g})" if self.kind == "normal"
                else f"{self.name} ~ uniform({self.a:.6g}, {self.b:.6g})")


def parse_distribution(text, plan):
    """'NAME=normal:MEAN:SD' or 'NAME=uniform:LOW:HIGH' -> Distribution."""
    if "=" not in text:
        raise UsageError(f"--param {text!r}: NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH")
    name, spec = (s.strip() for s in text.split("=", 1))
    parts = spec.split(":")
    if len(parts) != 3 or parts[0] not in ("normal", "uniform"):
        raise UsageError(f"--param {text!r}: NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH")
    a, b = _number(parts[1], f"--param {name}"), _number(parts[2], f"--param {name}")
    if name not in DERIVED:
        if name not in plan.settable:
            raise UsageError(f"--param {name}: not a parameter of the FMU (nor {', '.join(DERIVED)})")
        if plan.settable[name][1] != "Real":
            raise UsageError(f"--param {name}: a {plan.settable[name][1]} parameter; only Real ones vary")
    if parts[0] == "normal" and not b > 0:
        raise UsageError(f"--param {name}: the standard deviation must be > 0, not {b}")
    if parts[0] == "uniform" and not b > a:
        raise UsageError(f"--param {name}: HIGH {b} must be above LOW {a}")
    return Distribution(name, parts[0], a, b)


def mc_table(dists, fixed, n, seed, plan):
    """The sample table: a column per FMU setting (sampled, or --set / derived),
    and the pseudo-parameters' samples (kept for the sensitivities) separately."""
    import pandas as pd

    cols = {name: np.full(n, float(value)) for name, value in fixed.items()}
    derived = {}
    for d in dists:
        (derived if d.name in DERIVED else cols)[d.name] = d.sample(n, seed)
    if len({d.name for d in dists} & set(DERIVED)) > 1 or (derived and "v_start" in fixed):
        raise UsageError("give one of energy, drop_height or --set v_start, not several")
    start = lambda name: float(fixed.get(name, (plan.starts or {}).get(name)))  # noqa: E731
    m = cols["m"] if "m" in cols else np.full(n, start("m"))
    g = cols["g"] if "g" in cols else np.full(n, start("g"))
    if "energy" in derived:
        e = derived["energy"]
        cols["v_start"] = np.sqrt(np.maximum(2.0 * e / m, 0.0))
    elif "drop_height" in derived:
        cols["v_start"] = np.sqrt(np.maximum(2.0 * g * derived["drop_height"], 0.0))
    return pd.DataFrame(cols), pd.DataFrame(derived)


def order_statistic_interval(sorted_values, p, z=1.96):
    """A distribution-free 95 % confidence interval of the p-quantile: the order
    statistics at ranks n p -+ z sqrt(n p (1 - p)) (the binomial's normal
    approximation)."""
    n = len(sorted_values)
    half = z * math.sqrt(n * p * (1.0 - p))
    lo = int(max(0, math.floor(n * p - half) - 1))
    hi = int(min(n - 1, math.ceil(n * p + half) - 1))
    return float(sorted_values[lo]), float(sorted_values[hi])


def mc_summary(res):
    """Quantiles (with their 95 % intervals), mean and max of each metric over the
    runs that succeeded; the share that left the valid range; the failures."""
    ok = (res["status"] == "ok").to_numpy()
    out = dict(samples=len(res), ok=int(ok.sum()), failed=int((~ok).sum()), metrics={})
    for name, unit, label in MC_METRICS:
        v = np.sort(res.loc[ok, name].to_numpy(dtype=float))
        q = {}
        for p in MC_QUANTILES:
            lo, hi = order_statistic_interval(v, p) if len(v) else (math.nan, math.nan)
            q[f"P{100 * p:g}"] = dict(value=float(np.quantile(v, p)) if len(v) else math.nan, ci95=[lo, hi])
        out["metrics"][name] = dict(unit=unit, label=label, quantiles=q,
                                    mean=float(v.mean()) if len(v) else math.nan,
                                    max=float(v[-1]) if len(v) else math.nan)
    if "in_valid_range" in res.columns:
        valid = res.loc[ok, "in_valid_range"].astype("boolean")
        out["invalid_share"] = float((valid == False).sum() / max(1, ok.sum()))  # noqa: E712
    else:
        out["invalid_share"] = None
    return out


def spearman(x, y):
    """Spearman's rank correlation (ranks by argsort; ties are measure-zero here)."""
    rx = np.empty(len(x))
    rx[np.argsort(x, kind="stable")] = np.arange(len(x))
    ry = np.empty(len(y))
    ry[np.argsort(y, kind="stable")] = np.arange(len(y))
    if rx.std() == 0 or ry.std() == 0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


def sensitivities(samples, res):
    """{parameter: {metric: Spearman's rho}} over the runs that succeeded."""
    ok = (res["status"] == "ok").to_numpy()
    return {p: {name: spearman(samples[p].to_numpy()[ok], res.loc[ok, name].to_numpy(dtype=float))
                for name, _, _ in MC_METRICS} for p in samples.columns}


def plot_montecarlo(res, summary, rho, hist_path, sens_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = res["status"] == "ok"
    valid = res["in_valid_range"].astype("boolean") if "in_valid_range" in res.columns else None
    fig, axes = plt.subplots(1, len(MC_METRICS), figsize=(5.2 * len(MC_METRICS), 4.0))
    for ax, (name, unit, label) in zip(axes, MC_METRICS):
        v = res.loc[ok, name].to_numpy(dtype=float)
        bins = np.histogram_bin_edges(v, bins=80) if len(v) else 10
        if valid is not None:
            inside = (valid[ok] == True).to_numpy(dtype=bool)  # noqa: E712
            ax.hist([v[inside], v[~inside]], bins=bins, stacked=True, color=["C0", "C3"],
                    label=["in the valid range", "left the valid range"])
        else:
            ax.hist(v, bins=bins, color="C0")
        for (qname, q), ls in zip(summary["metrics"][name]["quantiles"].items(), (":", "--", "-")):
            ax.axvline(q["value"], color="black", ls=ls, lw=1, label=f"{qname} {q['value']:.4g} {unit}")
        ax.set_xlabel(f"{label}, {unit}")
        ax.set_ylabel("samples")
        ax.legend(fontsize=7)
    fig.suptitle(f"{summary['ok']:,} samples" + (f" ({summary['failed']} failed, not shown)"
                                                  if summary["failed"] else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(hist_path, dpi=110)
    plt.close(fig)

    params = list(rho)
    fig, ax = plt.subplots(figsize=(7.5, 0.6 + 0.7 * len(params) * 1.2))
    h = 0.8 / len(MC_METRICS)
    for k, (name, _, label) in enumerate(MC_METRICS):
        ax.barh(np.arange(len(params)) + (k - (len(MC_METRICS) - 1) / 2) * h,
                [rho[p][name] for p in params], height=h, label=label, color=f"C{k}")
    ax.set_yticks(np.arange(len(params)), params)
    ax.invert_yaxis()  # the parameters top down in the order given
    ax.axvline(0.0, color="black", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel("Spearman rank correlation with the output")
    ax.set_title("Sensitivity of the design to each parameter", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(sens_path, dpi=110)
    plt.close(fig)


def montecarlo_text(summary, rho, dists, fixed, n, seed, wall, stats, tol):
    lines = ["# Monte Carlo robustness study (examples/sweep_dask.py montecarlo)\n",
             f"{n:,} samples (seed {seed}) of: " + "; ".join(d.describe() for d in dists) + "."
             + (f" Held: {', '.join(f'{k} = {v:g}' for k, v in fixed.items())}." if fixed else "")
             + f" Tolerance {tol}. {summary['ok']:,} runs ok, {summary['failed']:,} failed; {wall:.1f} s "
             f"({n / stats['wall_s']:,.0f} runs/s on {stats['threads']} worker threads).\n"]
    rows = []
    for name, m in summary["metrics"].items():
        rows.append([m["label"], m["unit"]] + [f"{q['value']:.5g} ({q['ci95'][0]:.5g} .. {q['ci95'][1]:.5g})"
                                               for q in m["quantiles"].values()] + [f"{m['max']:.5g}"])
    lines.append("| output | unit | " + " | ".join(f"P{100 * p:g} (95 % interval)" for p in MC_QUANTILES)
                 + " | max |\n|" + "---|" * (3 + len(MC_QUANTILES)) + "\n"
                 + "\n".join("| " + " | ".join(r) + " |" for r in rows) + "\n")
    if summary["invalid_share"] is not None:
        lines.append(f"Left the valid range of the spring characteristic (in_valid_range false): "
                     f"{100 * summary['invalid_share']:.3g} % of the runs that succeeded.\n")
    lines.append("Sensitivity (Spearman's rank correlation of each parameter with each output):\n")
    lines.append("| parameter | " + " | ".join(n for n, _, _ in MC_METRICS) + " |\n|" + "---|" * (1 + len(MC_METRICS))
                 + "\n" + "\n".join(f"| {p} | " + " | ".join(f"{r[n]:+.3f}" for n, _, _ in MC_METRICS) + " |"
                                    for p, r in rho.items()) + "\n")
    return "\n".join(lines)


def run_montecarlo(args):
    """The study; returns (exit status, summary dict)."""
    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    if not args.param:
        raise UsageError("give at least one --param NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH")
    if not args.samples >= 1:
        raise UsageError(f"--samples must be >= 1, not {args.samples}")
    dists = [parse_distribution(t, plan) for t in args.param]
    if len({d.name for d in dists}) < len(dists):
        raise UsageError("--param: a parameter is given twice")
    fixed = {}
    for item in args.set or []:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: NAME=VALUE")
        name, text = (s.strip() for s in item.split("=", 1))
        if name not in plan.settable:
            raise UsageError(f"--set {name}: not a parameter of the FMU")
        fixed[name] = _number(text, f"--set {name}")
    if {d.name for d in dists} & set(fixed):
        raise UsageError("a parameter both varied (--param) and held (--set)")
    table, derived = mc_table(dists, fixed, args.samples, args.seed, plan)
    outputs = [o for o in MC_OUTPUTS if plan.has(o)]
    stats = {}
    started = time.perf_counter()
    res = qs.run_sweep(table, fmu, outputs=outputs, stats=stats, **sweep_kwargs(args))
    wall = time.perf_counter() - started
    if "F_base_max" in res.columns:
        res["F_base_peak"] = np.maximum(res["F_base_max"].abs(), res["F_base_min"].abs())
    samples = table[[d.name for d in dists if d.name not in DERIVED]]
    for name in derived.columns:
        samples = samples.assign(**{name: derived[name].to_numpy()})
        res[name] = derived[name].to_numpy()
    summary = mc_summary(res)
    rho = sensitivities(samples, res)
    tol = args.tolerance if args.tolerance is not None else plan.default_tolerance
    summary.update(wall_s=wall, sweep_wall_s=stats["wall_s"], threads=stats["threads"], seed=args.seed,
                   distributions=[d.describe() for d in dists], sensitivity=rho, tolerance=tol)
    out_dir = Path(args.report_dir) if args.report_dir else REPORT_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    text = montecarlo_text(summary, rho, dists, fixed, args.samples, args.seed, wall, stats, tol)
    (out_dir / "montecarlo.md").write_text(text)
    (out_dir / "montecarlo.json").write_text(json.dumps(summary, indent=1) + "\n")
    if not args.no_plots:
        plot_montecarlo(res, summary, rho, out_dir / "montecarlo_hist.png", out_dir / "montecarlo_sensitivity.png")
    if args.out:
        qs.write_table(res, args.out)
    print(text.split("Sensitivity")[0].rstrip())
    print(f"wrote {out_dir / 'montecarlo.md'}, .json" + ("" if args.no_plots else ", _hist.png, _sensitivity.png")
          + (f" and {args.out}" if args.out else ""))
    return 0, summary


def cmd_montecarlo(args):
    return run_montecarlo(args)[0]


# ---------------------------------------------------------------------------
# optimize: differential evolution within the design's bounds
# ---------------------------------------------------------------------------

def violations(res, q):
    """Per row, how far it is from feasible (0: feasible): the stroke overshoot over
    the limit (relative), the rebound's, 1 for leaving the valid range, 1 for an end
    stop contact (with --end-stops), 10 for a failed run."""
    ok = (res["status"] == "ok").to_numpy()
    x_max = res["x_max"].to_numpy(dtype=float, na_value=np.nan)
    v = np.where(ok, np.maximum(0.0, np.nan_to_num(x_max) - q.stroke_limit) / q.stroke_limit, 10.0)
    if q.rebound_limit is not None:
        x_min = res["x_min"].to_numpy(dtype=float, na_value=np.nan)
        v += np.where(ok, np.maximum(0.0, q.rebound_limit - np.nan_to_num(x_min)) / abs(q.rebound_limit), 0.0)
    valid, _ = validity(res, q.plan)
    v += np.where(ok & (valid == False).fillna(False).to_numpy(dtype=bool), 1.0, 0.0)  # noqa: E712
    if q.args.end_stops:
        v += np.where(ok & (res["stop_contacts"].fillna(0).to_numpy() > 0), 1.0, 0.0)
    return v


class DesignEvaluator:
    """Worst-case objective and constraint violation of designs (b0, x_star[, c_v]),
    each over every impact case, in one batch per call."""

    def __init__(self, q, runner, names):
        self.q, self.runner, self.names = q, runner, names
        self.runs = 0

    def table(self, designs):
        import pandas as pd

        rows = []
        for d in designs:
            values = dict(zip(self.names, (float(x) for x in d)))
            for name in ("b0", "x_star", "c_v"):  # those not optimised: their one grid value
                values.setdefault(name, float(self.q.grid[name][0]))
            for _, settings in self.q.cases:
                rows.append(dict(self.q.fixed, **values, **settings, stop_time=self.q.stop_time))
        return pd.DataFrame(rows)

    def __call__(self, designs):
        """designs: S x d. Returns (worst objective S, total violation S, result rows)."""
        res = qs.run_local(self.table(designs), runner=self.runner, tolerance=self.q.args.tolerance)
        self.runs += len(res)
        n_cases = len(self.q.cases)
        if self.q.objective_column == "F_base_peak":
            res["F_base_peak"] = np.maximum(res["F_base_max"].abs(), res["F_base_min"].abs())
        elif self.q.objective_column == "residual":
            moving = ~res["stuck"].fillna(False).astype(bool)
            res["residual"] = res["x_offset"].abs() + res["residual_amplitude"].where(moving, 0.0)
        obj = pd_numeric(res[self.q.objective_column]).reshape(-1, n_cases)
        viol = violations(res, self.q).reshape(-1, n_cases)
        return np.nanmax(np.where(np.isnan(obj), -np.inf, obj), axis=1), viol.sum(axis=1), res


def pd_numeric(col):
    import pandas as pd

    return pd.to_numeric(col, errors="coerce").to_numpy(dtype=float, na_value=np.nan)


def run_optimize(args):
    """Differential evolution over the design's box, and the grid's optimum of the same
    question; returns (exit status, summary)."""
    import pandas as pd
    from scipy.optimize import differential_evolution

    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    q = Question(args, plan)
    if args.backend == "native":
        import qzs_batch

        runner = qzs_batch.BatchRunner(fmu, library=args.batch_lib)
    else:
        runner = qs.FmuRunner(fmu)
    names = [n for n in ("b0", "x_star", "c_v") if len(q.grid[n]) > 1 and q.grid[n].max() > q.grid[n].min()]
    if not names:
        raise UsageError("nothing to optimise: give ranges with MAX > MIN (--b0, --x-star, --c-v)")
    bounds = [(float(q.grid[n].min()), float(q.grid[n].max())) for n in names]
    ev = DesignEvaluator(q, runner, names)
    base = [[q.base[n] if n in q.base else q.grid[n][0] for n in names]]
    scale, _, _ = ev(np.array(base))
    scale = float(scale[0]) if np.isfinite(scale[0]) and scale[0] > 0 else 1.0

    def penalised(x):  # x: d x S (vectorized)
        obj, viol, _ = ev(np.atleast_2d(x.T))
        obj = np.where(np.isfinite(obj), obj, 0.0)
        return obj + args.penalty * scale * viol

    started = time.perf_counter()
    de = differential_evolution(penalised, bounds, vectorized=True, updating="deferred", seed=args.seed,
                                maxiter=args.maxiter, popsize=args.popsize, tol=1e-8, polish=False)
    de_wall = time.perf_counter() - started
    de_runs = ev.runs
    obj, viol, rows = ev(np.array([de.x]))
    # Checked by the rules of `design` (evaluate_rows), not by the penalty alone.
    rows = qs.with_missing_columns(rows, plan)
    rows.insert(0, "case", [c["case"] for c, _ in q.cases])
    rows.insert(0, "design", 0)
    rows = evaluate_rows(rows, q)
    de_feasible = bool(rows["feasible"].all())
    de_reasons = "; ".join(sorted({r for t in rows["infeasible_reason"] for r in t.split("; ") if r}))
    on_bound = [f"{n} = {x:.5g} is at the {'lower' if abs(x - lo) <= 1e-6 * (hi - lo) else 'upper'} bound"
                for n, x, (lo, hi) in zip(names, de.x, bounds)
                if min(abs(x - lo), abs(x - hi)) <= 1e-6 * (hi - lo)]

    # The grid of `design` for the same question, through the same runner.
    started = time.perf_counter()
    scen, meta = q.tables()
    res = qs.run_local(scen, runner=runner, tolerance=args.tolerance)
    grid_wall = time.perf_counter() - started
    res = qs.with_missing_columns(res, plan)
    res = pd.concat([meta.reset_index(drop=True), res.reset_index(drop=True)], axis=1)
    designs = per_design(evaluate_rows(res, q), q)
    best = best_design(designs)
    _, unit, label, _ = OBJECTIVES[args.objective]
    de_point = dict(zip(names, (float(x) for x in de.x)))
    summary = dict(objective=args.objective, unit=unit, names=names, bounds=bounds,
                   de=dict(**de_point, worst_case=float(obj[0]), feasible=de_feasible, violation=float(viol[0]),
                           infeasible_reason=de_reasons, on_bound=on_bound,
                           generations=int(de.nit), runs=de_runs, wall_s=de_wall, message=str(de.message)),
                   grid=None if best is None else dict(b0=float(best["b0"]), x_star=float(best["x_star"]),
                                                       c_v=float(best["c_v"]), worst_case=float(best["objective"]),
                                                       designs=len(designs), runs=len(res), wall_s=grid_wall))
    lines = [f"# Optimisation (examples/sweep_dask.py optimize)\n", question_text(q) + "\n",
             f"Differential evolution (scipy, seed {args.seed}, population {args.popsize} x {len(names)}, "
             f"at most {args.maxiter} generations, penalty {args.penalty:g} x {scale:.4g} {unit} per unit of "
             f"constraint violation) over " + ", ".join(f"{n} in [{lo:.4g}, {hi:.4g}]" for n, (lo, hi) in
                                                      zip(names, bounds)) + ".\n",
             "| | " + " | ".join(names) + f" | worst-case {args.objective}, {unit} | feasible | runs | wall, s |",
             "|---|" + "---|" * (len(names) + 4)]
    lines.append("| differential evolution | " + " | ".join(f"{de_point[n]:.5g}" for n in names)
                 + f" | {obj[0]:.5g} | {'yes' if de_feasible else 'no: ' + de_reasons} | {de_runs} | {de_wall:.2f} |")
    if best is not None:
        lines.append(f"| grid of `design` ({len(designs)} designs) | " + " | ".join(f"{best[n]:.5g}" for n in names)
                     + f" | {best['objective']:.5g} | yes | {len(res)} | {grid_wall:.2f} |")
        diff = 100.0 * (obj[0] - best["objective"]) / best["objective"]
        lines.append(f"\nDifferential evolution's optimum is {abs(diff):.2f} % "
                     + ("lower" if diff < 0 else "higher") + " than the grid's" + ("" if de_feasible else
                                                                                 " but NOT feasible") + ".\n")
        summary["de_vs_grid_percent"] = diff
    else:
        lines.append("| grid of `design` | no feasible design | | | | |\n")
    if on_bound:
        lines.append("**On the bound**: " + "; ".join(on_bound) + ". The optimum may lie beyond it: widen the "
                     "range there.\n")
    text = "\n".join(lines) + "\n"
    out_dir = Path(args.report_dir) if args.report_dir else REPORT_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "optimize.md").write_text(text)
    (out_dir / "optimize.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(text.rstrip())
    print(f"wrote {out_dir / 'optimize.md'}, .json")
    return (0 if de_feasible else EXIT_NO_FEASIBLE), summary


def cmd_optimize(args):
    return run_optimize(args)[0]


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


BENCH_TOLERANCES = (1e-6, 1e-8)
# The Monte Carlo of the benchmark: the paper's design with the README recipe's
# tolerances (2 % on b0, 1 mm on x_star, 3 kg on the payload, the impact energy
# uniform between 1800 and 2200 J).
BENCH_MC = ("b0=normal:3366.69:67", "x_star=normal:0.35:0.001", "m=normal:142.85:3", "energy=uniform:1800:2200")


def native_sweep(binary, tolerance, smoke):
    """Runs examples/sweep.rs's binary at `tolerance`; its JSON (scenarios/s on 1 and
    2 threads), or None without the binary."""
    import subprocess

    if binary is None or not Path(binary).exists():
        return None
    argv = [str(Path(binary).resolve()), "--tolerance", repr(tolerance)] + (["--smoke"] if smoke else [])
    text = subprocess.run(argv, check=True, capture_output=True, text=True, cwd=qs.REPO_ROOT).stdout
    return json.loads(text.strip().splitlines()[-1])


def timed_sweeps(table, fmu, client, addrs, tol, backend, repeats):
    """Median wall time of `repeats` back-to-back sweeps on 1 worker, then of as many
    on 2; the last result."""
    walls, res = {1: [], 2: []}, None
    for k in (1, 2):
        for _ in range(repeats):
            st = {}
            res = qs.run_sweep(table, fmu, client=client, tolerance=tol, progress=False, workers=addrs[:k],
                               stats=st, backend=backend)
            walls[k].append(st["wall_s"])
    return {k: statistics.median(w) for k, w in walls.items()}, res


def bench_montecarlo(fmu, client, addrs, n, seed, workers):
    """The benchmark's Monte Carlo of n samples on the first `workers` workers: wall
    time (sampling, the sweep, the quantiles; the cluster is up) and the summary."""
    plan = qs.plan_for(fmu)
    dists = [parse_distribution(t, plan) for t in BENCH_MC]
    t0 = time.perf_counter()
    table, derived = mc_table(dists, {}, n, seed, plan)
    res = qs.run_sweep(table, fmu, client=client, outputs=[o for o in MC_OUTPUTS if plan.has(o)],
                       workers=addrs[:workers], progress=False)
    res["F_base_peak"] = np.maximum(res["F_base_max"].abs(), res["F_base_min"].abs())
    summary = mc_summary(res)
    wall = time.perf_counter() - t0
    summary.pop("sensitivity", None)
    return dict(wall_s=wall, workers=workers, seed=seed, tolerance=plan.default_tolerance, **summary)


def cmd_bench(args):
    import os

    from distributed import Client

    smoke = args.smoke
    table = bench_table(smoke)
    n = len(table)
    repeats = 1 if smoke else 3
    fmu = Path(args.fmu or qs.default_fmu())
    binary = os.environ.get("QZS_NATIVE_SWEEP") or qs.REPO_ROOT / "target" / "release" / "examples" / "sweep"
    us = lambda s: s / n * 1e6  # noqa: E731
    rate = lambda wall: dict(wall_s=wall, us_per_scenario=us(wall), scenarios_per_s=n / wall)  # noqa: E731

    # The direct fmpy loop (the baseline): one instance in this process, no Dask.
    runner = qs.FmuRunner(fmu)
    qs.run_local(table.iloc[:20], runner=runner, tolerance=BENCH_TOLERANCES[0])  # warm-up
    direct = {}
    for tol in BENCH_TOLERANCES:
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            local = qs.run_local(table, runner=runner, tolerance=tol)
            walls.append(time.perf_counter() - t0)
        direct[tol] = (statistics.median(walls), local)

    t_start = time.perf_counter()
    cluster = qs.local_cluster(n_workers=2, threads_per_worker=1, processes=True)
    client = Client(cluster)
    client.wait_for_workers(2)
    startup = time.perf_counter() - t_start
    addrs = sorted(client.scheduler_info()["workers"])
    out = dict(smoke=smoke, scenarios=n, repeats=repeats, cluster_startup_s=startup, tolerances={})
    try:
        # Warm-up: every worker extracts the FMU and loads it, for both backends.
        for backend in qs.BACKENDS:
            qs.run_sweep(table.iloc[:40], fmu, client=client, tolerance=BENCH_TOLERANCES[0], progress=False,
                         batch_size=5, backend=backend)
        for tol in BENCH_TOLERANCES:
            # Rounds of (native sweep, Dask on 1 worker, Dask on 2), interleaved so that
            # both sides of the ratio see the same moments of a shared machine; medians
            # over the rounds (each native figure is the sweep binary's own median).
            # In each round the Dask sweeps run back to back, `repeats` on 1 worker and
            # `repeats` on 2, and give their median: on this VM a sweep that follows an
            # idle or otherwise busy moment starts slower (measured: 2 workers at ~15k
            # scenarios/s after 3 s idle, ~24k back to back), and the native sweep, too,
            # reports the median of its back-to-back sweeps after a warm-up.
            natives, d_walls = [], {1: [], 2: []}
            for _ in range(1 if smoke else 2):
                nat = native_sweep(binary, tol, smoke)
                if nat:
                    natives.append(nat)
                walls, res = timed_sweeps(table, fmu, client, addrs, tol, "native", repeats)
                for k in (1, 2):
                    d_walls[k].append(walls[k])
            nat = None
            if natives:
                nat = dict(natives[-1])
                for key in ("scenarios_per_s", "scenarios_per_s_1_thread", "wall_s", "wall_s_1_thread",
                            "us_per_scenario_1_thread"):
                    nat[key] = statistics.median(n[key] for n in natives)
            local = direct[tol][1]
            entry = dict(native=nat, direct_fmpy=rate(direct[tol][0]),
                         dask_native_1=rate(statistics.median(d_walls[1])),
                         dask_native_2=rate(statistics.median(d_walls[2])),
                         ok=int((res["status"] == "ok").sum()),
                         dask_native_equals_fmpy=bool(res.drop(columns=["error"]).equals(local.drop(columns=["error"]))))
            if not smoke:
                # The same sweep 4 times longer on 2 workers: what the per-sweep costs
                # (submitting, the first and last tasks' ramp, assembling) weigh.
                import pandas as pd

                big = pd.concat([table] * 4, ignore_index=True)
                walls = []
                for _ in range(repeats):
                    st = {}
                    qs.run_sweep(big, fmu, client=client, tolerance=tol, progress=False, workers=addrs, stats=st)
                    walls.append(st["wall_s"])
                w4 = statistics.median(walls)
                entry["dask_native_2_x4"] = dict(scenarios=len(big), wall_s=w4, us_per_scenario=w4 / len(big) * 1e6,
                                                 scenarios_per_s=len(big) / w4)
            if tol == BENCH_TOLERANCES[0]:
                f_walls, fres = timed_sweeps(table, fmu, client, addrs, tol, "fmpy", repeats)
                entry.update(dask_fmpy_1=rate(f_walls[1]), dask_fmpy_2=rate(f_walls[2]),
                             dask_fmpy_equals_fmpy=bool(fres.drop(columns=["error"]).equals(
                                 local.drop(columns=["error"]))))
            if nat:
                entry["per_core_ratio_1"] = entry["dask_native_1"]["scenarios_per_s"] / nat["scenarios_per_s_1_thread"]
                entry["per_core_ratio_2"] = entry["dask_native_2"]["scenarios_per_s"] / nat["scenarios_per_s"]
                if "dask_native_2_x4" in entry:
                    entry["per_core_ratio_2_x4"] = entry["dask_native_2_x4"]["scenarios_per_s"] / nat["scenarios_per_s"]
            out["tolerances"][f"{tol:g}"] = entry
        # The Monte Carlo: N samples on 2 workers and on 1, and N/10 (another seed)
        # for the quantiles' convergence.
        n_mc = 4000 if smoke else 1_000_000
        mc2 = bench_montecarlo(fmu, client, addrs, n_mc, 0, 2)
        mc1 = bench_montecarlo(fmu, client, addrs, n_mc, 0, 1)
        mc_small = bench_montecarlo(fmu, client, addrs, n_mc // 10, 1, 2)
        out["montecarlo"] = dict(samples=n_mc, distributions=list(BENCH_MC), workers_2=mc2, workers_1=mc1,
                                 scaling_1_to_2=mc1["wall_s"] / mc2["wall_s"], tenth=mc_small)
    finally:
        client.close()
        cluster.close()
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
                   help="scenarios per Dask task (default: native, about 4 tasks per worker thread, at most 20000; "
                        "fmpy, about 8 tasks per worker thread, at most 500)")
    p.add_argument("--backend", choices=qs.BACKENDS, default="native",
                   help="how each task runs its scenarios: native, one call of the batch runner over the FMU's C "
                        "API per task (examples/qzs_batch.py, batch/); fmpy, an fmpy FMU2Slave per worker, row by "
                        "row (the baseline; the same results, bit for bit) (default: native)")
    p.add_argument("--batch-lib", default=None, metavar="PATH",
                   help="the batch runner's library for --backend native, shipped to the workers (default: "
                        "$QZS_BATCH_LIB if set, else target/release/libqzs_batch.so, built with cargo if missing)")
    p.add_argument("--tolerance", type=float, default=None, metavar="TOL",
                   help="relative tolerance of the FMU's integrator, unless a row has its own "
                        "(default: the FMU's DefaultExperiment, 1e-8)")
    p.add_argument("--progress", action="store_true",
                   help="a tqdm progress bar even when stderr is no terminal (default: only on a terminal)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: only on a terminal)")


def _question_options(p):
    """The options of the design question, shared by design and optimize."""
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


class _Formatter(argparse.RawDescriptionHelpFormatter):
    pass


def build_parser():
    ap = argparse.ArgumentParser(prog="sweep_dask.py", description=__doc__.split("\n\n")[0],
                                 formatter_class=_Formatter,
                                 epilog="Each subcommand has its own --help. Documentation: the module docstring "
                                        "of examples/sweep_dask.py.")
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{run,design,montecarlo,optimize,bench}")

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
                       description=__doc__.split("design\n------\n")[1].split("montecarlo\n----------")[0])
    _question_options(p)
    p.add_argument("--report-dir", default=None, metavar="DIR",
                   help="where sweep_design_study.csv, .md and .png go (default: target/report)")
    _common(p)

    p = sub.add_parser("montecarlo", help="robustness: distributions of parameters in, quantiles of peak "
                                          "acceleration, stroke and base force out",
                       formatter_class=_Formatter,
                       description=__doc__.split("montecarlo\n----------\n")[1].split("optimize\n--------")[0])
    p.add_argument("--param", action="append", default=None, metavar="NAME=DIST:A:B",
                   help="a parameter's distribution: NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH, NAME an FMU "
                        "Real parameter or energy (J; v_start = sqrt(2 energy / m)) or drop_height (m; "
                        "v_start = sqrt(2 g H)); repeatable (default: none, at least one is needed)")
    p.add_argument("--samples", "-n", type=int, default=10000, metavar="N",
                   help="number of samples (default: 10000)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the samples; each parameter draws from its own stream of (S, its name) "
                        "(default: 0)")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE",
                   help="hold an FMU parameter at VALUE in every sample, e.g. --set friction_model=1; repeatable "
                        "(default: none, the FMU's start values)")
    p.add_argument("--stop-time", type=float, default=None, metavar="S",
                   help="length of every run, s (default: the FMU's DefaultExperiment, 2 s)")
    p.add_argument("--out", default=None, metavar="PATH",
                   help="also write every sample and its outputs, .csv or .parquet (default: not written)")
    p.add_argument("--no-plots", action="store_true",
                   help="skip the histograms and the sensitivity plot (default: off, they are drawn)")
    p.add_argument("--report-dir", default=None, metavar="DIR",
                   help="where montecarlo.md, .json, _hist.png and _sensitivity.png go (default: target/report)")
    _common(p)

    p = sub.add_parser("optimize", help="the design question by differential evolution within the bounds, "
                                        "against the grid's optimum",
                       formatter_class=_Formatter,
                       description=__doc__.split("optimize\n--------\n")[1].split("bench\n-----")[0])
    _question_options(p)
    p.add_argument("--maxiter", type=int, default=60, metavar="N",
                   help="generations of differential evolution at most (default: 60)")
    p.add_argument("--popsize", type=int, default=15, metavar="N",
                   help="population per optimised parameter (scipy's popsize) (default: 15)")
    p.add_argument("--seed", type=int, default=1, metavar="S", help="seed of differential evolution (default: 1)")
    p.add_argument("--penalty", type=float, default=100.0, metavar="W",
                   help="penalty per unit of constraint violation, in units of the scaled paper design's "
                        "objective: violation = relative stroke (and rebound) overshoot, + 1 per case out of the "
                        "valid range or touching a stop, + 10 per failed run (default: 100)")
    p.add_argument("--report-dir", default=None, metavar="DIR",
                   help="where optimize.md and .json go (default: target/report)")
    _common(p)

    p = sub.add_parser("bench", help="throughput on 1 and 2 local workers vs the direct loop",
                       formatter_class=_Formatter, description=__doc__.split("bench\n-----\n")[1].split("\n\n")[0])
    p.add_argument("--smoke", action="store_true",
                   help="a small grid of 200 scenarios, one repeat, a Monte Carlo of 4000 samples (default: 10000 "
                        "scenarios, 3 repeats, 10^6 samples)")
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
        if args.cmd == "montecarlo":
            return cmd_montecarlo(args)
        if args.cmd == "optimize":
            return cmd_optimize(args)
        return cmd_bench(args) or 0
    except UsageError as e:  # the question cannot be asked of this FMU, or a bad range
        ap.exit(2, f"sweep_dask.py {args.cmd}: error: {e}\n")


if __name__ == "__main__":
    sys.exit(main())
