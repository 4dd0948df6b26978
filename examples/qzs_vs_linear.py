"""QZS (tanh spring) against a linear isolator with the same static deflection.

Linear: spring_model = 3, c_lin = 31173 N/m (= m*g/x0, so R(0) = m*g as for the QZS
default). Both keep the default variable friction. Two excitations: the paper's 2000 J
impact (v_start = 5.2916 m/s) and the half-sine base shock of half_sine_shock.py.

Run: python examples/qzs_vs_linear.py
Writes target/report/qzs_vs_linear.{md,csv} and qzs_vs_linear_*.png.
"""

from __future__ import annotations

import numpy as np

from qzs import fmu as H
from half_sine_shock import AMPLITUDE, DURATION, run_shock, shock_metrics

NAME = "qzs_vs_linear"
STOP_TIME = 2.0
OUTPUT_INTERVAL = 1e-4
ISOLATORS = {
    "QZS (tanh)": {"spring_model": 1},
    "linear (c_lin = 31173 N/m)": {"spring_model": 3, "c_lin": 31173.0},
}


def main():
    impact, shock = {}, {}
    for label, sv in ISOLATORS.items():
        res = H.simulate(sv, stop_time=STOP_TIME, output_interval=OUTPUT_INTERVAL)
        impact[label] = (res, H.paper_quantities(res, sv))
        sig, res_s = run_shock(sv, stop_time=STOP_TIME)
        shock[label] = (sig, res_s, shock_metrics(sig, res_s))

    headers = ["isolator", "x_max, m", "x_2 (first x_min), m", "peak |F_base|, N",
               "peak |a_body|, m/s2", "dissipated share to x_2"]
    rows_i = []
    for label, (res, q) in impact.items():
        rows_i.append([label, q["x_max"], q["x_2"], float(np.max(np.abs(res["F_base"]))),
                       float(res["a_body_peak"][-1]), q["share"]])
    headers_s = ["isolator", "x_max, m", "x_min, m", "peak |F_base|, N",
                 "peak |a_body|, m/s2", "transmissibility"]
    rows_s = []
    for label, (_, _, k) in shock.items():
        rows_s.append([label, k["x_max"], k["x_min"], k["peak_F_base"], k["peak_a_body"],
                       k["transmissibility"]])

    figs = []
    colors = dict(zip(ISOLATORS, ["tab:blue", "tab:red"]))
    fig, ax = H.new_figure("2000 J impact: QZS vs linear isolator, displacement",
                           "time t [s]", "displacement x [m] (+ down)")
    for label, (res, q) in impact.items():
        ax.plot(res["time"], res["x"], color=colors[label],
                label=f"{label}: x_max = {q['x_max']:.3f} m")
    ax.axhline(0.70, color="grey", ls="--", lw=1, label="paper x_max = 0.70 m (QZS)")
    ax.invert_yaxis()
    ax.legend(loc="lower right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_impact_x.png").name,
                 "x(t) after the 2000 J impact (axis inverted)."))

    fig, ax = H.new_figure("2000 J impact: force passed to the base",
                           "time t [s]", "F_base [N] (+ down, on the base)")
    for label, (res, q) in impact.items():
        ax.plot(res["time"], res["F_base"], color=colors[label],
                label=f"{label}: peak {np.max(np.abs(res['F_base'])):.0f} N")
    ax.axhline(H.DEFAULTS["m"] * H.DEFAULTS["g"], color="black", ls=":", lw=1,
               label="m*g (static load)")
    ax.legend(loc="upper right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_impact_force.png").name,
                 "F_base(t) = R + friction (+ damper) after the 2000 J impact."))

    fig, ax = H.new_figure("Half-sine shock (20 g, 11 ms): body acceleration",
                           "time t [s]", "absolute acceleration, inertial frame [m/s2] (+ down)")
    first = next(iter(shock.values()))
    t = first[1]["time"]
    zoom = t <= 0.3
    a_in = H.zoh_input_at(first[0], t, OUTPUT_INTERVAL)
    ax.step(t[zoom], a_in[zoom], where="post", color="grey", lw=1,
            label=f"a_base (input), peak {AMPLITUDE:.1f} m/s2")
    for label, (_, res_s, k) in shock.items():
        ax.plot(res_s["time"][zoom], res_s["a_body"][zoom], color=colors[label],
                label=f"{label}: peak |a_body| = {k['peak_a_body']:.1f} m/s2")
    ax.set_ylim(-AMPLITUDE * 1.05, 60)
    ax.legend(loc="lower right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_shock_accel.png").name,
                 f"Body acceleration under the {DURATION * 1000:.0f} ms half-sine, first 0.3 s."))

    fig, ax = H.new_figure("Half-sine shock: relative displacement",
                           "time t [s]", "displacement x [m] (+ down)")
    for label, (_, res_s, k) in shock.items():
        ax.plot(res_s["time"], res_s["x"], color=colors[label],
                label=f"{label}: x_max = {k['x_max']:.4f} m")
    ax.invert_yaxis()
    ax.legend(loc="upper right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_shock_x.png").name,
                 "x(t) under the half-sine shock (axis inverted)."))

    sections = [
        ("", "Same mass, friction (variable, default) and static load; the linear "
             "isolator has c_lin = 31173 N/m = m*g/x0. fmpy Co-Simulation, output "
             f"interval {OUTPUT_INTERVAL} s, stop time {STOP_TIME} s."),
        ("2000 J impact", H.markdown_table(headers, rows_i)),
        (f"Half-sine base shock, 20 g, {DURATION * 1000:.0f} ms",
         H.markdown_table(headers_s, rows_s)),
    ]
    csv_rows = ([["impact"] + r for r in rows_i] + [["shock"] + r for r in rows_s])
    H.write_report(NAME, "QZS vs linear isolator", sections,
                   ["excitation", "isolator", "x_max", "x_2_or_x_min", "peak_F_base",
                    "peak_a_body", "share_or_transmissibility"], csv_rows, figs,
                   runs=[(f"{label}, impact", res) for label, (res, _) in impact.items()]
                   + [(f"{label}, shock", res_s) for label, (_, res_s, _) in shock.items()])
    return dict(impact={k: v[1] for k, v in impact.items()},
                shock={k: v[2] for k, v in shock.items()})


if __name__ == "__main__":
    H.run_script(main)
