"""Paper case 2 (SPEC section 4; the FMU's defaults): variable friction, 2000 J impact.

Run: python examples/paper_case2.py
Writes target/report/paper_case2.{md,csv} and paper_case2_*.png.
"""

from __future__ import annotations

import numpy as np

from qzs import fmu as H
from qzs.reference import reference_first_oscillation

NAME = "paper_case2"
STOP_TIME = 2.0
OUTPUT_INTERVAL = 1e-4


def spring_model_curves(xs):
    """R(x) of the three spring models: probed through the FMU and from the formulas."""
    curves = {}
    for model, label in H.SPRING_MODELS.items():
        sv = {"spring_model": model, "friction_model": 0}
        fmu = H.probe_spring_force(xs, sv)
        formula = H.restoring_force(xs, H.full_parameters(sv))
        curves[model] = (label, fmu, formula)
    return curves


def main():
    p = H.full_parameters()
    m, g = p["m"], p["g"]
    res = H.simulate(stop_time=STOP_TIME, output_interval=OUTPUT_INTERVAL)
    q = H.paper_quantities(res)
    ref_ev, _ = reference_first_oscillation(stop_time=STOP_TIME)
    ref = H.reference_case2_quantities(ref_ev)

    rows = H.case2_table_rows(q, ref)
    headers = ["quantity", "unit", "paper", "FMU", "FMU vs paper",
               "reference (scipy)", "FMU - reference"]
    table = H.markdown_table(headers, rows)

    xs = np.linspace(-0.15, 1.0, 47)
    curves = spring_model_curves(xs)
    probe_dev = {model: float(np.max(np.abs(fmu - formula)))
                 for model, (_, fmu, formula) in curves.items()}

    details = H.markdown_table(["detail", "value"], [
        ["time of x_max, s", q["t_x_max"]],
        ["time of x_2, s", q["t_x_2"]],
        ["x_max from the sampled x (Hermite), m", q["x_max_sampled"]],
        ["x_min output of the FMU after the upper stop, m", q["x_min_output"]],
        ["energy dissipated up to x_2, J", q["E_x2"]],
        ["body stuck at x_2", q["stuck_at_x2"]],
    ])
    probe_text = H.markdown_table(
        ["spring model", "max |R_FMU(x) - R_formula(x)| over -0.15 <= x <= 1.0 m, N"],
        [[H.SPRING_MODELS[mo], f"{dev:.3g}"] for mo, dev in probe_dev.items()])

    # ---------------- plots ----------------
    t, x, v = res["time"], res["x"], res["v"]
    figs = []

    fig, ax = H.new_figure("Case 2 (variable friction, 2000 J): displacement",
                           "time t [s]", "displacement x [m] (+ down)")
    ax.plot(t, x, label="FMU x(t)")
    ax.axhline(0.70, color="tab:red", ls="--", lw=1, label="paper x_max = 0.70 m")
    ax.axhline(-0.11, color="tab:green", ls="--", lw=1, label="paper x_2 = -0.11 m")
    ax.axhline(p["x_star"], color="grey", ls=":", lw=1, label="x_star = 0.35 m (end of ramp)")
    ax.plot([q["t_x_max"]], [q["x_max"]], "o", color="tab:red",
            label=f"FMU x_max = {q['x_max']:.4f} m")
    ax.plot([q["t_x_2"]], [q["x_2"]], "o", color="tab:green",
            label=f"FMU x_2 = {q['x_2']:.4f} m")
    ax.set_ylim(0.8, -0.2)  # inverted: down is down
    ax.legend(loc="lower right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_x.png").name,
                 "x(t) from the FMU (axis inverted: down is down), paper's x_max and x_2 "
                 "as dashed lines, the FMU's stops as dots."))

    fig, ax = H.new_figure("Case 2 (variable friction, 2000 J): velocity",
                           "time t [s]", "velocity v [m/s] (+ down)")
    ax.plot(t, v, label="FMU v(t)")
    for tk, vk, paper, name in [
        ("t_x_star_down", "v_x_star_down", 4.12, "x = x_star going down"),
        ("t_x_star_up", "v_x_star_up", -0.74, "x = x_star coming up"),
        ("t_zero_up", "v_zero_up", -1.82, "x = 0 coming up"),
    ]:
        line, = ax.plot([q[tk]], [q[vk]], "o", label=f"FMU at {name}: {q[vk]:.3f} m/s")
        ax.plot([q[tk]], [paper], "x", ms=10, mew=2, color=line.get_color(),
                label=f"paper at {name}: {paper} m/s")
    ax.axhline(0, color="black", lw=0.5)
    ax.legend(loc="upper right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_v.png").name,
                 "v(t) from the FMU; dots: FMU velocity where x crosses x_star and 0, "
                 "crosses: the paper's values, drawn at the FMU's crossing times."))

    first = t <= q["t_x_2"]
    loop = res["F_spring"] + res["F_friction"] - m * g
    fig, ax = H.new_figure(
        "Case 2: force-displacement hysteresis (cf. paper picture 10)",
        "displacement x [m] (+ down)", "force [N] (+ up, on the body)")
    ax.plot(x[~first], loop[~first], color="lightgrey", lw=0.8,
            label="later oscillations (t > t(x_2))")
    ax.plot(x[first], loop[first], color="tab:blue", lw=1.5,
            label="F_spring + F_friction - m*g, first oscillation (FMU)")
    order = np.argsort(x[first])
    ax.plot(x[first][order], (res["F_spring"][first] - m * g)[order], "k:",
            label="F_spring - m*g = R(x) - m*g, no friction (FMU)")
    c1 = p["h"] - p["a"] - m * g + p["b0"] / 2
    c2 = p["h"] - p["a"] - m * g - p["b0"] / 2
    ax.axhline(c1, color="tab:orange", ls="--", lw=1, label=f"paper c_1 = {c1:.1f} N")
    ax.axhline(c2, color="tab:purple", ls="--", lw=1, label=f"paper c_2 = {c2:.1f} N")
    ax.axvline(0.70, color="tab:red", ls="--", lw=1, label="paper x_max = 0.70 m")
    ax.axvline(-0.11, color="tab:green", ls="--", lw=1, label="paper x_2 = -0.11 m")
    ax.plot([-0.11], [-5450], "x", ms=10, mew=2, color="tab:green",
            label="paper F(x_2) = -5450 N")
    ax.plot([q["x_2"]], [q["F_x2"]], "o", color="tab:green",
            label=f"FMU F(x_2) = {q['F_x2']:.0f} N")
    ax.text(0.52, c1 - 380, "going down (v > 0)  \u2192", ha="center", fontsize=9)
    ax.text(0.52, c2 + 200, "\u2190  coming up (v < 0)", ha="center", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    figs.append((H.save_figure(fig, f"{NAME}_hysteresis.png").name,
                 "Force on the body from the isolator minus its weight, "
                 "F_spring + F_friction - m*g (FMU outputs), against x: upper branch "
                 "going down, lower branch coming up; dotted: R(x) - m*g without "
                 "friction. Dashed: the paper's levels c_1, c_2 and stops."))

    fig, ax = H.new_figure("Restoring force R(x) of the three spring models "
                           "(cf. paper pictures 3, 12)",
                           "displacement x [m] (+ down; x0 = 0.045 m)",
                           "restoring force R(x) [N] (+ up)")
    for model, (label, fmu, formula) in curves.items():
        line, = ax.plot(xs, formula, lw=1.2, label=f"{label}: formula (Python)")
        ax.plot(xs, fmu, "o", ms=3.5, color=line.get_color(),
                label=f"{label}: F_spring of the FMU at x_start = x")
    ax.axhline(p["h"] - p["a"], color="grey", ls="--", lw=1,
               label=f"h - a = {p['h'] - p['a']:.2f} N (plateau)")
    ax.axhline(m * g, color="black", ls=":", lw=1, label=f"m*g = {m * g:.1f} N")
    ax.axvspan(0.2 - p["x0"], 0.5 - p["x0"], color="yellow", alpha=0.15,
               label="SPEC plateau 0.2 < x + x0 < 0.5 m")
    ax.set_ylim(-8000, 9000)
    ax.legend(loc="lower right", fontsize=7, ncol=2)
    figs.append((H.save_figure(fig, f"{NAME}_spring_models.png").name,
                 "R(x) of the tanh, geometric and linear spring models with the default "
                 "parameters (x0 = 0.045 m). Dots: F_spring reported by the FMU after "
                 "initialization with x_start = x, v_start = 0, friction none (static "
                 "probe, one point per run); lines: the SPEC formulas evaluated in Python. "
                 "The linear model leaves the frame above x = 0.24 m."))

    sections = [
        ("", "FMU defaults (variable friction, eq. 9, x0 = 0.045 m, b0 = 3366.69 N, "
             f"2000 J impact), fmpy Co-Simulation, output interval {OUTPUT_INTERVAL} s, "
             f"stop time {STOP_TIME} s. The reference column is an independent Python "
             "solution of the SPEC equation of motion (scipy DOP853, rtol 1e-12, events at "
             "v = 0, x = x_star, x = 0), see qzs/reference.py."),
        ("SPEC section 4, case 2", table),
        ("Details", details),
        ("R(x): FMU against the formulas", probe_text),
    ]
    csv_rows = [[key, label, unit, paper, q[key], H.rel_diff(q[key], paper), ref[key]]
                for key, label, paper, unit in H.CASE2_ROWS]
    H.write_report(NAME, "Paper case 2: variable friction, 2000 J impact (picture 10)",
                   sections,
                   ["key", "quantity", "unit", "paper", "fmu", "rel_diff_to_paper",
                    "reference_scipy"], csv_rows, figs, runs=[("paper case 2", res)])
    return dict(q=q, ref=ref, table=table, probe_dev=probe_dev)


if __name__ == "__main__":
    H.run_script(main)
