"""`qzs optimize` with two objectives or more (SPEC 5.3): the Pareto front searched inside
the bounds by multi-objective differential evolution (multiobjective.search), against
the front of `design`'s grid for the same question.

Every objective is minimised. An impact objective is its worst case over the impact
cases, as in `design`; the vibration objective (SEAT or a_w_body) is the design's value
on the question's floor record (one record, synthesised once, for every design). The
constraints are those of `design`, measured as `optimize`'s violation (stroke and
rebound overshoot, validity, stop contacts, failed runs): a design is feasible when its
violation is 0, and the vibration run is made only for feasible designs (constraint
domination never compares an infeasible design's objectives). The scaled paper design
starts in the population and is evaluated in full, feasible or not, to be marked.

Writes pareto.csv (every feasible design the search evaluated: the swept parameters,
the objectives at full precision, pareto true/false), pareto.png (the front, the
paper's design marked), optimize.md and optimize.json in --out.
"""

from __future__ import annotations

import json
import time

import numpy as np

from ..vibration import objectives as vibration_objectives
from ..vibration import pareto
from . import multiobjective
from .question import EXIT_NO_FEASIBLE, OBJECTIVES, out_dir, question_text, run_and_judge

# A point of the search whose objectives are not numbers although its impact cases are
# feasible (a failed vibration run) counts as a failed run: optimize's violation 10.
FAILED_RUN = 10.0


def run(args, q, fmu, runner, names, bounds, ev):
    """The search and its report; returns (exit status, summary)."""
    import pandas as pd


    objectives = list(args.objectives)
    impact = [o for o in objectives if o not in vibration_objectives.VIBRATION_OBJECTIVES]
    columns = [OBJECTIVES[o][0] for o in impact]
    vibration = args.vibration
    workers = max(1, int(args.workers or 1))

    def vibration_of(points):
        designs = [ev.design(p) for p in points]
        values = vibration_objectives.vibration_values(vibration, fmu, designs, q.fixed, workers=workers)
        return [v[vibration.objective] for v in values]

    def evaluate(points, all_objectives=False):
        worst, viol, _ = ev.worst_cases(points, columns)
        f = np.full((len(points), len(objectives)), np.nan)
        f[:, :len(impact)] = worst
        wanted = np.ones(len(points), bool) if all_objectives else viol == 0
        if vibration is not None and wanted.any():
            f[wanted, -1] = vibration_of(points[wanted])
        failed = (viol == 0) & ~np.isfinite(f).all(axis=1)
        viol = np.where(failed, FAILED_RUN, viol)
        if not all_objectives:
            f[viol > 0] = np.nan
        return f, viol

    base = np.array([[float(q.base[n]) for n in names]])
    base_f, base_v = evaluate(base, all_objectives=True)

    started = time.perf_counter()
    pop_size = max(4, args.popsize * len(names))
    found = multiobjective.search(evaluate, bounds, pop_size, args.maxiter, seed=args.seed, initial=base)
    search_wall = time.perf_counter() - started

    points = [ev.design(x) for x in found.x]
    table = pd.DataFrame(points)
    for j, name in enumerate(objectives):
        table[name] = found.f[:, j]
    table["feasible"] = found.violation == 0
    table = vibration_objectives.pareto_table(table, objectives)
    # (None in the JSON for an objective that is no number: its runs failed)
    paper = dict(ev.design(base[0]), **{n: float(base_f[0, j]) if np.isfinite(base_f[0, j]) else None
                                        for j, n in enumerate(objectives)},
                 feasible=bool(base_v[0] == 0), violation=float(base_v[0]))
    why = "" if paper["feasible"] else f" (infeasible: violation {paper['violation']:.3g})"
    marked = None
    if paper[objectives[0]] is not None and paper[objectives[1]] is not None:
        marked = (paper[objectives[0]], paper[objectives[1]],
                  f"the paper's design (scaled): b0 {paper['b0']:.5g} N, x_star {paper['x_star']:.4g} m{why}")
    folder = out_dir(args)
    front = vibration_objectives.write_pareto(table, objectives, folder, marked=marked,
                                              swept=("b0", "x_star", "c_v")).sort_values(objectives[0])

    # The grid of `design` for the same question, through the same runner.
    started = time.perf_counter()
    res, grid = run_and_judge(q, runner=runner, tolerance=args.tolerance)
    grid = vibration_objectives.extend_designs(args, q, fmu, res, grid, OBJECTIVES)
    grid_wall = time.perf_counter() - started
    grid_ok = grid[grid["feasible"] & grid[objectives].notna().all(axis=1)]
    grid_front = grid_ok[grid_ok["pareto"]]
    search_front = front[objectives].to_numpy(dtype=float)
    grid_beaten = int(pareto.dominated_by(grid_front[objectives].to_numpy(dtype=float), search_front).sum())
    search_beaten = int(pareto.dominated_by(search_front, grid_ok[objectives].to_numpy(dtype=float)).sum())

    summary = dict(
        objectives=objectives, names=names, bounds=bounds,
        vibration=vibration.describe() if vibration is not None else None,
        search=dict(method="DEMO/parent (multi-objective differential evolution, constraint domination)",
                    seed=args.seed, population=pop_size, generations=found.generations,
                    designs_evaluated=found.evaluations, runs=ev.runs, wall_s=search_wall,
                    feasible=int(table["feasible"].sum()), front_size=len(front)),
        front=[{c: float(r[c]) for c in ("b0", "x_star", "c_v", *objectives)} for _, r in front.iterrows()],
        paper_design=paper,
        grid=dict(designs=len(grid), feasible=len(grid_ok), front_size=len(grid_front), wall_s=grid_wall,
                  front_dominated_by_search=grid_beaten, search_front_dominated_by_grid=search_beaten),
    )
    text = report_text(args, q, summary, front, objectives)
    (folder / "optimize.md").write_text(text)
    (folder / "optimize.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    print(text.rstrip())
    print(f"wrote {folder / 'pareto.csv'}, pareto.png, optimize.md and .json")
    return (0 if len(front) else EXIT_NO_FEASIBLE), summary


def report_text(args, q, summary, front, objectives):
    s, g, paper = summary["search"], summary["grid"], summary["paper_design"]
    lines = ["# Pareto search (qzs optimize, several objectives)\n", question_text(q) + "\n"]
    if summary["vibration"]:
        lines.append(f"Vibration objective: {summary['vibration']}.\n")
    lines.append(f"{s['method']}, seed {s['seed']}, population {s['population']}, {s['generations']} generations "
                 f"over " + ", ".join(f"{n} in [{lo:.4g}, {hi:.4g}]" for n, (lo, hi) in
                                      zip(summary["names"], summary["bounds"]))
                 + f": {s['designs_evaluated']} designs ({s['runs']} impact runs) in {s['wall_s']:.1f} s, "
                 f"{s['feasible']} feasible, {s['front_size']} on the front (all minimised: "
                 f"{', '.join(objectives)}).\n")
    if len(front) == 0:
        lines.append(f"**No feasible design**: none of the {s['designs_evaluated']} designs evaluated meets the "
                     "constraints at every case (the scaled paper design's violation is below). Widen the "
                     "bounds, relax the limits or change the cases. Exit status 3.\n")
    shown = front  # every non-dominated design (SPEC 5.3), by the first objective
    lines.append("| b0, N | x_star, m | c_v, N.s/m | " + " | ".join(objectives) + " |")
    lines.append("|---|---|---|" + "---|" * len(objectives))
    for _, r in shown.iterrows():
        lines.append(f"| {r['b0']:.5g} | {r['x_star']:.4g} | {r['c_v']:.4g} | "
                     + " | ".join(f"{r[n]:.6g}" for n in objectives) + " |")
    state = "feasible" if paper["feasible"] else f"infeasible (violation {paper['violation']:.3g})"
    lines.append(f"\nThe scaled paper design (b0 {paper['b0']:.5g} N, x_star {paper['x_star']:.4g} m): "
                 + ", ".join(f"{n} {paper[n]:.6g}" if paper[n] is not None else f"{n} (its runs failed)"
                             for n in objectives) + f"; {state}.\n")
    lines.append(f"Against `design`'s grid ({g['designs']} designs, {g['feasible']} feasible, {g['front_size']} on "
                 f"its front, {g['wall_s']:.1f} s): the search's front dominates {g['front_dominated_by_search']} "
                 f"of the grid's front designs; {g['search_front_dominated_by_grid']} of its own are dominated by "
                 "a grid design.\n")
    return "\n".join(lines) + "\n"
