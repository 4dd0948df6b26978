"""`qzs optimize`: the design question of `design` answered by differential evolution
within the bounds, against the grid's optimum; with several objectives, the Pareto
front (pareto_search)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .. import sweep as qs
from ..vibration import objectives as vibration_objectives
from .question import (EXIT_NO_FEASIBLE, OBJECTIVES, Question, UsageError, best_design, evaluate_rows, judged,
                       out_dir, question_text, record_columns, validity)

EXAMPLE = 'qzs optimize --mass 50 --drop-height 0.3 0.6 --stroke-limit 0.3'

HELP = """\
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
--out. Exit status 0 with a feasible optimum, 3 without.

With --objective given twice (two impact objectives, or one and SEAT or a_w_body with
--vibration-flat / --vibration-psd) the answer is a Pareto front: multi-objective
differential evolution (DEMO, constraint domination: qzs/studies/pareto_search.py),
population --popsize x parameters, --maxiter generations, the paper's design in the
first population; pareto.csv (every feasible design evaluated, pareto true/false),
pareto.png (the paper's design marked) and the comparison with design's grid front in
optimize.md and .json. Exit status 0 with a feasible design, 3 without.

"""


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

    def design(self, d):
        """{b0, x_star, c_v} of the point d (the optimised names' values; the others
        their one grid value)."""
        values = dict(zip(self.names, (float(x) for x in d)))
        for name in ("b0", "x_star", "c_v"):
            values.setdefault(name, float(self.q.grid[name][0]))
        return values

    def table(self, designs):
        import pandas as pd

        rows = []
        for d in designs:
            values = self.design(d)
            for _, settings in self.q.cases:
                rows.append(dict(self.q.fixed, **values, **settings, stop_time=self.q.stop_time))
        return pd.DataFrame(rows)

    def worst_cases(self, designs, columns):
        """designs: S x d. Returns (the worst case over the cases of each result column,
        S x len(columns); total violation S; result rows)."""
        res = qs.run_local(self.table(designs), runner=self.runner, tolerance=self.q.args.tolerance)
        self.runs += len(res)
        n_cases = len(self.q.cases)
        res = record_columns(qs.with_missing_columns(res, self.q.plan), self.q.plan)
        worst = []
        for column in columns:
            obj = pd_numeric(res[column]).reshape(-1, n_cases)
            worst.append(np.nanmax(np.where(np.isnan(obj), -np.inf, obj), axis=1))
        viol = violations(res, self.q).reshape(-1, n_cases)
        return np.column_stack(worst), viol.sum(axis=1), res

    def __call__(self, designs):
        """designs: S x d. Returns (worst objective S, total violation S, result rows)."""
        worst, viol, res = self.worst_cases(designs, [self.q.objective_column])
        return worst[:, 0], viol, res


def pd_numeric(col):
    import pandas as pd

    return pd.to_numeric(col, errors="coerce").to_numpy(dtype=float, na_value=np.nan)


# An optimum within this share of a bound's width (MAX - MIN) from the bound is "on the
# bound": differential evolution approaches a bound that binds only to within its own
# convergence (a run of the README's question ended 1.3e-6 of the width from it).
ON_BOUND_SHARE = 1e-3


def bounds_reached(names: list[str], x, bounds: list[tuple[float, float]], share: float = ON_BOUND_SHARE) -> list[str]:
    """["b0 = 600 is at the lower bound", ...]: the parameters whose value lies within
    `share` of its bound's width from the lower or the upper bound."""
    out = []
    for n, v, (lo, hi) in zip(names, x, bounds):
        width = hi - lo
        if abs(v - lo) <= share * width:
            out.append(f"{n} = {v:.5g} is at the lower bound ({lo:.5g}, within {share:g} of the range)")
        elif abs(hi - v) <= share * width:
            out.append(f"{n} = {v:.5g} is at the upper bound ({hi:.5g}, within {share:g} of the range)")
    return out


def run_optimize(args):
    """Differential evolution over the design's box, and the grid's optimum of the same
    question; returns (exit status, summary)."""
    from scipy.optimize import differential_evolution

    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    vibration_objectives.resolve(args, OBJECTIVES, UsageError)
    q = Question(args, plan)
    vibration_objectives.check_settings(args, q.fixed, UsageError)
    if args.backend == "native":
        from .. import batch as qzs_batch

        runner = qzs_batch.BatchRunner(fmu, library=args.batch_lib)
    else:
        runner = qs.FmuRunner(fmu)
    names = [n for n in ("b0", "x_star", "c_v") if len(q.grid[n]) > 1 and q.grid[n].max() > q.grid[n].min()]
    if not names:
        raise UsageError("nothing to optimise: give ranges with MAX > MIN (--b0, --x-star, --c-v)")
    bounds = [(float(q.grid[n].min()), float(q.grid[n].max())) for n in names]
    if len(args.objectives) > 1:
        from . import pareto_search

        return pareto_search.run(args, q, fmu, runner, names, bounds, DesignEvaluator(q, runner, names))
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
    on_bound = bounds_reached(names, de.x, bounds)

    # The grid of `design` for the same question, through the same runner.
    started = time.perf_counter()
    scen, meta = q.tables()
    res = qs.run_local(scen, runner=runner, tolerance=args.tolerance)
    grid_wall = time.perf_counter() - started
    res, designs = judged(q, meta, res)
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
    lines = ["# Optimisation (qzs optimize)\n", question_text(q) + "\n",
             f"Differential evolution (scipy, seed {args.seed}, population {args.popsize} x {len(names)}, "
             f"at most {args.maxiter} generations, penalty {args.penalty:g} x {scale:.4g} {unit} per unit of "
             f"constraint violation) over " + ", ".join(f"{n} in [{lo:.4g}, {hi:.4g}]" for n, (lo, hi) in
                                                      zip(names, bounds)) + ".\n",
             "| | " + " | ".join(names) + f" | worst-case {args.objective}, {unit} | feasible | scenarios | wall, s | scenarios/s |",
             "|---|" + "---|" * (len(names) + 5)]
    lines.append("| differential evolution | " + " | ".join(f"{de_point[n]:.5g}" for n in names)
                 + f" | {obj[0]:.5g} | {'yes' if de_feasible else 'no: ' + de_reasons} | {de_runs} | {de_wall:.2f} | {de_runs / de_wall:,.0f} |")
    if best is not None:
        lines.append(f"| grid of `design` ({len(designs)} designs) | " + " | ".join(f"{best[n]:.5g}" for n in names)
                     + f" | {best['objective']:.5g} | yes | {len(res)} | {grid_wall:.2f} | {len(res) / grid_wall:,.0f} |")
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
    folder = out_dir(args)
    (folder / "optimize.md").write_text(text)
    (folder / "optimize.json").write_text(json.dumps(summary, indent=1) + "\n")
    qs.write_table(rows, folder / "optimize_rows.csv")
    print(text.rstrip())
    print(f"wrote {folder / 'optimize.md'}, .json and optimize_rows.csv (the optimum at every case)")
    return (0 if de_feasible else EXIT_NO_FEASIBLE), summary


def cmd_optimize(args):
    return run_optimize(args)[0]


def add_options(p):
    p.add_argument("--maxiter", type=int, default=60, metavar="N",
                   help="generations of differential evolution at most (default: 60)")
    p.add_argument("--popsize", type=int, default=15, metavar="N",
                   help="population per optimised parameter (scipy's popsize) (default: 15)")
    p.add_argument("--seed", type=int, default=1, metavar="S", help="seed of differential evolution (default: 1)")
    p.add_argument("--penalty", type=float, default=100.0, metavar="W",
                   help="penalty per unit of constraint violation, in units of the scaled paper design's "
                        "objective: violation = relative stroke (and rebound) overshoot, + 1 per case out of the "
                        "valid range or touching a stop, + 10 per failed run (default: 100)")
