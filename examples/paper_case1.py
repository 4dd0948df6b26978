"""Paper case 1 (SPEC section 4): constant friction, x0 = 0, b0 = 2805.57 N, 2000 J.

Run: python examples/paper_case1.py
Writes target/report/paper_case1.{md,csv} and paper_case1_*.png.
"""

from __future__ import annotations

import math

import numpy as np

from qzs import fmu as H
from qzs.reference import reference_first_oscillation

NAME = "paper_case1"
SV = H.CASE1_START_VALUES
STOP_TIME = 2.0
OUTPUT_INTERVAL = 1e-4


def eq4_x1(p, energy=H.IMPACT_ENERGY):
    """Solve the paper's eq. 4, (h/k) ln(cosh(k x1 + d)/cosh(d)) - a x1 = E, by bisection."""
    h, k, d, a = p["h"], p["k"], p["d"], p["a"]

    def work(x1):
        return h / k * (math.log(math.cosh(k * x1 + d)) - math.log(math.cosh(d))) - a * x1 - energy

    lo, hi = 0.0, 5.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if work(mid) > 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def main():
    p = H.full_parameters(SV)
    m, g, b0 = p["m"], p["g"], p["b0"]
    res = H.simulate(SV, stop_time=STOP_TIME, output_interval=OUTPUT_INTERVAL)
    q = H.paper_quantities(res, SV)
    ref = H.reference_case2_quantities(reference_first_oscillation(SV, STOP_TIME)[0], SV)
    x1_eq4 = eq4_x1(p)
    e_imp = q["E_impact"]

    rows = [
        ["lower stop x_max, m", "0.703 (eq. 4)", q["x_max"],
         H.pct(H.rel_diff(q["x_max"], H.CASE1_PAPER_X_MAX)), ref["x_max"]],
        ["eq. 4 solved in Python (bisection), m", "0.703", x1_eq4,
         H.pct(H.rel_diff(x1_eq4, H.CASE1_PAPER_X_MAX)), "-"],
        ["hysteresis balance (x_max - x_min)*b0, J (eq. 8)", "2000", q["eq8_balance"],
         H.pct(H.rel_diff(q["eq8_balance"], e_imp)), ref["eq8_balance"]],
        ["upper stop x_2 = first x_min after x_max, m", "see note", q["x_2"], "-", ref["x_2"]],
        ["F(x_2) = R(x_2) - m*g, N", "see note", q["F_x2"], "-", ref["F_x2"]],
        ["|F(x_2)|/(h - a) (the paper's 1.34 ratio)", "see note",
         abs(q["F_x2"]) / (p["h"] - p["a"]), "-", abs(ref["F_x2"]) / (p["h"] - p["a"])],
        ["energy dissipated up to x_2 (E_dissipated), J", "-", q["E_x2"], "-", ref["E_x2"]],
        ["body stuck at x_2", "-", q["stuck_at_x2"], "-", ref["stuck_at_x2"]],
    ]
    headers = ["quantity", "paper", "FMU", "FMU vs paper", "reference (scipy)"]
    table = H.markdown_table(headers, rows)
    final = dict(x=float(res["x"][-1]), v=float(res["v"][-1]), stuck=bool(res["stuck"][-1]))
    note = (
        "The paper's text gives x_2 = 0.05 m, then 0.003 m for F*(x_2) = F1(x1), then "
        "-0.05 m with F*(x_2) = 4300 N (ratio 1.34) for the same b0 = 2805.57 N; these "
        "statements are not consistent with each other (SPEC section 4), so no paper "
        f"value is compared. The model gives x_2 = {q['x_2']:.4f} m; at x_2 the net "
        f"static force |m*g - R(x_2)| = {abs(q['F_x2']):.0f} N exceeds the friction "
        f"level b0/2 = {b0 / 2:.1f} N, so the body {'sticks' if q['stuck_at_x2'] else 'turns back down'}. "
        f"At t = {STOP_TIME} s: x = {final['x']:.4f} m, v = {final['v']:.3g} m/s, "
        f"stuck = {final['stuck']}.\n\n"
        "Note on eq. 8: it counts the hysteresis area (x_max - x_min)*b0; the friction work "
        "E_dissipated over the path 0 -> x_max -> x_2 is b0/2*(2*x_max - x_2), a different "
        "quantity (both are close to 2000 J here).")

    t, x, v = res["time"], res["x"], res["v"]
    figs = []
    fig, ax = H.new_figure("Case 1 (constant friction, x0 = 0, 2000 J): displacement",
                           "time t [s]", "displacement x [m] (+ down)")
    ax.plot(t, x, label="FMU x(t)")
    ax.axhline(0.703, color="tab:red", ls="--", lw=1, label="paper x_1 = 0.703 m (eq. 4)")
    ax.plot([q["t_x_max"]], [q["x_max"]], "o", color="tab:red",
            label=f"FMU x_max = {q['x_max']:.4f} m")
    ax.plot([q["t_x_2"]], [q["x_2"]], "o", color="tab:green",
            label=f"FMU x_2 = {q['x_2']:.4f} m")
    ax.axhline(0, color="black", lw=0.5)
    ax.invert_yaxis()
    ax.legend(loc="lower right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_x.png").name,
                 "x(t) from the FMU (axis inverted), paper's x_1 from eq. 4 dashed."))

    fig, ax = H.new_figure("Case 1 (constant friction, x0 = 0, 2000 J): velocity",
                           "time t [s]", "velocity v [m/s] (+ down)")
    ax.plot(t, v, label="FMU v(t)")
    ax.axhline(0, color="black", lw=0.5)
    ax.axvline(q["t_x_max"], color="tab:red", ls=":", lw=1,
               label=f"lower stop, t = {q['t_x_max']:.3f} s")
    ax.axvline(q["t_x_2"], color="tab:green", ls=":", lw=1,
               label=f"upper stop x_2, t = {q['t_x_2']:.3f} s")
    ax.legend(loc="upper right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_v.png").name, "v(t) from the FMU."))

    first = t <= q["t_x_2"]
    loop = res["F_spring"] + res["F_friction"] - m * g
    xf = np.linspace(-0.05, 0.75, 300)
    rf = H.restoring_force(xf, p)
    fig, ax = H.new_figure("Case 1: force-displacement hysteresis (cf. paper picture 4)",
                           "displacement x [m] (+ down)", "force [N] (+ up, on the body)")
    ax.plot(xf, rf, "--", color="tab:orange", lw=1,
            label="paper's upper curve F(x) = h*tanh(k*x + d) - a (formula)")
    ax.plot(xf, rf - b0, "--", color="tab:purple", lw=1,
            label="paper's lower curve F*(x) = F(x) - b0 (formula)")
    ax.plot(x[~first], loop[~first], color="lightgrey", lw=0.8,
            label="later motion (t > t(x_2))")
    ax.plot(x[first], loop[first], color="tab:blue", lw=1.5,
            label="F_spring + F_friction - m*g, first oscillation (FMU)")
    ax.axvline(0.703, color="tab:red", ls="--", lw=1, label="paper x_1 = 0.703 m")
    ax.plot([q["x_2"]], [q["F_x2"] + m * g - b0], "o", color="tab:green",
            label=f"FMU upper stop x_2 = {q['x_2']:.4f} m")
    ax.axhline(0, color="black", lw=0.5)
    ax.legend(loc="lower right", fontsize=7)
    figs.append((H.save_figure(fig, f"{NAME}_hysteresis.png").name,
                 "F_spring + F_friction - m*g from the FMU against x (here b0/2 = m*g, so "
                 "the downward branch is R(x) and the upward one R(x) - b0, the paper's "
                 "F and F*); dashed: the paper's curves from the formula."))

    sections = [
        ("", f"friction_model = 1 (constant), x0 = 0, b0 = {b0} N, other parameters "
             f"default, 2000 J impact; fmpy Co-Simulation, output interval "
             f"{OUTPUT_INTERVAL} s, stop time {STOP_TIME} s."),
        ("SPEC section 4, case 1", table),
        ("Notes", note),
    ]
    csv_rows = [[r[0], r[1], r[2], r[4]] for r in rows]
    H.write_report(NAME, "Paper case 1: constant friction, 2000 J impact (pictures 3-9)",
                   sections, ["quantity", "paper", "fmu", "reference_scipy"], csv_rows, figs,
                   runs=[("paper case 1", res)])
    return dict(q=q, ref=ref, x1_eq4=x1_eq4, table=table)


if __name__ == "__main__":
    H.run_script(main)
