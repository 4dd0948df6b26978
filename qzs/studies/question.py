"""The design question shared by the studies (design, optimize; montecarlo takes its
payload and impact options): the payload, the impact cases, the paper's design scaled to
the payload, the fixed settings (--set), the feasibility rules and the record columns.

The isolator of a question is the paper's design scaled to the payload by dynamic
similarity (`scaled_design`: the paper's 142.85 kg / 2000 J design with forces * mu =
m'/m and lengths * lambda = (E'/m')/(E/m), for the largest impact energy of the cases),
so that x = 0 stays the static equilibrium and the paper's share of dissipated energy is
kept.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import argparse

    import pandas as pd

from .. import scale as scale_design
from .. import sweep as qs

REPORT_DIR = qs.REPO_ROOT / "target" / "report"
PAPER_MASS, PAPER_ENERGY = 142.85, 2000.0  # kg, J: the paper's design point
G_PAPER = 9.82  # m/s2, the paper's g and the FMU's default; standard gravity is 9.80665
EXIT_NO_FEASIBLE = 3


# The paper's design (the FMU defaults, SPEC 2.2), with how each parameter scales:
# value, exponent of mu (force scale m'/m), exponent of lambda (length scale).
# The start values the scaling changes (every other parameter keeps the FMU default).
_SCALED = ("h", "a", "b0", "k", "x0", "x_star", "l1", "l2", "x_stroke_max", "x_stroke_min",
           "c1", "c2", "c_lin", "k_stop", "c_v", "c_stop", "m", "v_start")


def scaled_design(mass, energy):
    """The paper's isolator (142.85 kg, 2000 J impact) scaled by dynamic similarity to a
    payload `mass` (kg) and an impact energy `energy` (J): the FMU start values the
    scaling changes (qzs/scale.py holds the rule: forces * mu, lengths *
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


def out_dir(args: argparse.Namespace) -> Path:
    """--out DIR (default: target/report/ of the checkout), created."""
    path = Path(args.out) if getattr(args, "out", None) else REPORT_DIR
    path.mkdir(parents=True, exist_ok=True)
    return path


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


def parse_set_any(items, plan):
    """--set NAME=VALUE items -> {NAME: value}, any FMU parameter (typed by the FMU)."""
    return parse_set(items, plan, own={})


def parse_set(items, plan, own=OWN_OPTIONS):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: NAME=VALUE")
        name, text = (s.strip() for s in item.split("=", 1))
        if name not in plan.settable:
            raise UsageError(f"--set {name}: not a parameter of the FMU")
        if name in own:
            raise UsageError(f"--set {name}: the study sets {name} itself; use {own[name]}")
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

    def tables(self, designs=None):
        """(scenario table for the FMU, metadata table) of every design x case; designs:
        [(b0, x_star, c_v), ...], default the grid's."""
        import pandas as pd

        scen, meta = [], []
        for i, (b0, xs, cv) in enumerate(self.designs() if designs is None else designs):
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


# The columns every command adds to the FMU's outputs (record_columns).
DERIVED_COLUMNS = ("F_base_peak", "residual", "valid", "valid_source")


def record_columns(res: pd.DataFrame, plan: qs.Plan) -> pd.DataFrame:
    """Adds the derived record columns of every command (run, design, montecarlo,
    optimize) to a result table: F_base_peak (N, max of |F_base_max| and |F_base_min|),
    residual (m: |x_offset| when stuck at the end, else |x_offset| + residual_amplitude),
    valid and valid_source (see `validity`). Empty (NA) where the FMU lacks an input."""
    import pandas as pd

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
    return res


def evaluate_rows(res, q):
    """Adds the record columns (record_columns), feasible, infeasible_reason and
    objective to the row table."""
    import pandas as pd

    plan = q.plan
    ok = res["status"] == "ok"
    res = record_columns(res, plan)
    valid = res["valid"]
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


def judged(q, meta, res):
    """The FMU's results of `q.tables()`' scenarios, judged: (the row table: the metadata
    beside the results, the outputs the FMU lacks as empty columns, evaluate_rows;
    one row per design: per_design). Every study that runs designs judges them here."""
    import pandas as pd

    res = qs.with_missing_columns(res, q.plan)
    res = evaluate_rows(pd.concat([meta.reset_index(drop=True), res.reset_index(drop=True)], axis=1), q)
    return res, per_design(res, q)


def run_and_judge(q, designs=None, **run_local):
    """`q.tables(designs)` run in this process (qs.run_local with these keywords: the
    runner or fmu and backend, the tolerance) and judged (`judged`)."""
    scen, meta = q.tables(designs)
    return judged(q, meta, qs.run_local(scen, **run_local))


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


SET_HELP = ("hold another FMU parameter at VALUE in every run, over the scaled design, e.g. "
            "--set friction_model=1 --set k_stop=5e6; repeatable; not for what the options above "
            "set (b0, x_star, c_v, m, g, v_start, x_start, start_in_equilibrium, a_base, end_stops, "
            "x_stroke_max, x_stroke_min) (default: none)")


def add_question_options(p):
    """The options of the design question, shared by design and optimize."""
    add_payload_options(p)
    add_design_options(p)


def add_payload_options(p, montecarlo=False):
    """The payload and its impact: every study's (design, optimize, montecarlo).
    montecarlo: one impact case, and without any of these options the FMU's own design
    and impact (its start values)."""
    if montecarlo:
        p.add_argument("--mass", type=float, default=None, metavar="KG",
                       help="payload mass m, kg: the isolator is then the paper's design scaled to it and to the "
                            "impact, as in design (default: none, the FMU's start values: the paper's design, "
                            f"{PAPER_MASS} kg, unless an impact option is given, which scales to {PAPER_MASS} kg)")
    else:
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
    if montecarlo:
        for action in impact._group_actions:
            action.help = action.help.split(" (default")[0] + (
                "; montecarlo takes ONE impact case, held in every sample while the --param distributions "
                "vary (default: none, the FMU's v_start, or --param energy / drop_height)")


def add_design_options(p):
    """The design question's own options: limits, objective, the grid."""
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
    from ..vibration import objectives as vibration_objectives

    p.add_argument("--objective", choices=sorted(OBJECTIVES) + list(vibration_objectives.VIBRATION_OBJECTIVES),
                   action="append", default=None,
                   help="what to minimise, its worst case over the cases: a_body_peak (m/s2), F_base_peak "
                        "(N, max |F_base|), stroke (m, x_max), residual (m: |x_offset| if stuck at the end, "
                        "else |x_offset| + residual_amplitude); or on a vibrating floor (with --vibration-psd "
                        "or --vibration-flat): SEAT (a_w body / a_w base, ISO 2631-1 Wk) or a_w_body (m/s2). "
                        "Repeatable: with two or more (a vibration one alone is paired with a_body_peak), "
                        "design also writes the Pareto front, pareto.csv and pareto.png (default: a_body_peak)")
    vibration_objectives.add_options(p)
    p.add_argument("--b0", nargs=3, type=float, default=None, metavar=("MIN", "MAX", "N"),
                   help="friction scale b0 swept, N: N values from MIN to MAX (N = 1: MIN only) "
                        "(default: 0.5 to 2 times the scaled design's b0, 7 values)")
    p.add_argument("--x-star", nargs=3, type=float, default=None, metavar=("MIN", "MAX", "N"),
                   help="end of the friction ramp x_star swept, m: N values from MIN to MAX "
                        "(default: 0.1 to 1.9 times the scaled design's x_star, 7 values)")
    p.add_argument("--c-v", nargs=3, type=float, default=None, metavar=("MIN", "MAX", "N"),
                   help="viscous damping c_v swept, N.s/m: N values from MIN to MAX; the plot shows the "
                        "optimum's c_v (default: not swept, c_v = 0 as in the paper)")
    p.add_argument("--stop-time", type=float, default=None, metavar="S",
                   help="length of every run, s; the end state (x, stuck, x_offset, residual_amplitude, ...) "
                        "is read there (default: the FMU's DefaultExperiment 2 s times sqrt(lambda), the "
                        "scaled design's time scale, plus the longest shock)")
