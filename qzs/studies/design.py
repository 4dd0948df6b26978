"""`qzs design`: the best friction design (b0, x_star; optionally c_v) for a payload,
a set of impact cases and a stroke limit, on a grid."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from .. import sweep as qs
from ..plots import plot_design
from ..vibration import objectives as vibration_objectives
from .question import (EXIT_NO_FEASIBLE, OBJECTIVES, Question, UsageError, best_design, grid_edges, judged,
                       md_table, missing_note, out_dir, question_text, run_and_judge, sweep_kwargs)

EXAMPLE = 'qzs design --mass 50 --drop-height 0.3 0.6 4 --stroke-limit 0.3'

HELP = """\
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
- Output (in --out DIR, default target/report): sweep_design_study.csv, every
  design x case row with the design, the case, every FMU setting, the FMU outputs
  (validity, end state, extremes; empty where the FMU lacks them), F_base_peak, valid
  (and valid_source: the FMU's flag or the fallback), feasible, infeasible_reason and
  objective; sweep_design_study.md, the question, the optimum, each design's worst case
  and the full table; sweep_design_study.png, the worst-case objective over
  (b0, x_star) with infeasible designs grey and hatched by reason (a design failing
  several constraints carries all their hatches), the optimum starred
  (at the optimum's c_v when c_v is swept).
- With `--objective` given more than once, or a vibration objective (SEAT or a_w_body
  on the floor of `--vibration-psd` or `--vibration-flat`, `--vibration-duration` s,
  qzs/vibration/objectives.py; a vibration objective alone is paired with a_body_peak),
  each design gets every objective (an impact one: its worst case over the cases) and
  the run also writes pareto.csv (every feasible design: b0, x_star, c_v, the
  objectives at full precision, pareto true/false) and pareto.png (the front, the
  paper's design marked: off the grid it is run and judged apart, by the same rules,
  and is no candidate), and prints the non-dominated designs.
  The best design of the report is still the first impact objective's.
- The best feasible design is printed; when it lies on the boundary of a swept range
  it is marked "on the grid edge" with the parameter and the side (widen that range:
  the true optimum may lie beyond it).
- Exit status: 0 with a feasible optimum; 3 when no design is feasible (the table,
  the report and the plot are still written, so that one sees why: the reasons per
  design); 2 for a usage error (bad ranges, an FMU without a variable the question
  needs, e.g. --end-stops on an FMU without end stops or --objective residual without
  x_offset); 1 for any other failure.


More examples:
  qzs design --mass 50 --shock -30 6 --shock -20 11 --objective stroke
  qzs design --energy 500 4000 8 --stroke-limit 0.8 --objective F_base_peak \\
      --b0 1000 12000 12 --x-star 0.025 0.6 6
"""


ROW_COLUMNS = ["design", "b0", "x_star", "c_v", "case", "feasible", "infeasible_reason", "objective",
               "x_max", "x_min", "a_body_peak", "F_base_peak", "E_dissipated", "valid", "in_valid_range",
               "t_left_valid_range", "x", "stuck", "x_offset", "t_last_stick", "residual_amplitude",
               "stroke_margin", "stop_contacts", "status"]


def run_design(args):
    """The study; returns (exit status, summary dict)."""

    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    vibration_objectives.resolve(args, OBJECTIVES, UsageError)
    q = Question(args, plan)
    vibration_objectives.check_settings(args, q.fixed, UsageError)
    scen, meta = q.tables()
    stats = {}
    started = time.perf_counter()
    res = qs.run_sweep(scen, fmu, stats=stats, **dict(sweep_kwargs(args), stop_time=None))
    wall = time.perf_counter() - started
    res, designs = judged(q, meta, res)
    designs = vibration_objectives.extend_designs(args, q, fmu, res, designs, OBJECTIVES)
    best = best_design(designs)
    edges = grid_edges(best, q.grid) if best is not None else []

    folder = out_dir(args)
    front = [c for c in ROW_COLUMNS if c in res.columns]
    table = res[front + [c for c in res.columns if c not in front]]
    qs.write_table(table, folder / "sweep_design_study.csv")
    text = report_text(q, res, designs, best, edges, wall, stats, fmu)
    (folder / "sweep_design_study.md").write_text(text)
    plot_design(q, designs, best, folder / "sweep_design_study.png")
    summary_lines = text.split("\n## Every design")[0]
    print(summary_lines)
    print(f"wrote {folder / 'sweep_design_study.csv'}, .md and .png")
    reference = None
    if len(args.objectives) > 1 and vibration_objectives.paper_design(q, designs) is None:
        reference = paper_reference(args, q, fmu)
    front = vibration_objectives.write_front(args, q, designs, folder, reference=reference)
    summary = dict(rows=len(res), wall_s=wall, scenarios_per_s=len(res) / stats["wall_s"] if stats.get("wall_s") else None,
                   best=None if best is None else dict(best), edges=edges, table=table, designs=designs,
                   front=front)
    return (0 if best is not None else EXIT_NO_FEASIBLE), summary


def paper_reference(args, q, fmu):
    """The scaled paper design's row of the design table when it is not on the grid:
    its cases run and judged as a grid design's (in this process: one design), its
    objectives computed, feasible or not, to mark it beside the front. Not a candidate:
    the front and the best design stay the grid's."""
    res, designs = run_and_judge(q, [(q.base["b0"], q.base["x_star"], q.base["c_v"])], fmu=fmu,
                                 tolerance=args.tolerance, backend=args.backend)
    row = vibration_objectives.extend_designs(args, q, fmu, res, designs, OBJECTIVES)
    return row.drop(columns=["pareto"], errors="ignore").iloc[0]


def report_text(q, res, designs, best, edges, wall, stats, fmu):
    a = q.args
    _, unit, label, _ = OBJECTIVES[a.objective]
    n_feasible = int(designs["feasible"].sum())
    lines = ["# Design study (qzs design)\n",
             question_text(q) + "\n",
             f"{len(res)} runs ({len(designs)} designs x {len(q.cases)} case{'s' if len(q.cases) > 1 else ''}) in {wall:.1f} s with the "
             f"cluster's start ({len(res) / stats['wall_s']:,.0f} scenarios/s on {stats['threads']} worker threads). "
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


def cmd_design(args):
    status, _ = run_design(args)
    if status == EXIT_NO_FEASIBLE:
        print("no feasible design: exit status 3", file=sys.stderr)
    return status

