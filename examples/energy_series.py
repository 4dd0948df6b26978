"""Impact energy series (paper, end of case 2): 1000, 2000 and 4000 J, defaults otherwise.

The paper claims the final upward coordinate x_2 and F(x_2) change only slightly with
the impact energy. This script shows what the model gives.

Run: python examples/energy_series.py
Writes target/report/energy_series.{md,csv} and energy_series_*.png.
"""

from __future__ import annotations

import numpy as np

from qzs import fmu as H

NAME = "energy_series"
ENERGIES = (1000.0, 2000.0, 4000.0)
STOP_TIME = 3.0
OUTPUT_INTERVAL = 1e-4


def run_energy(energy, output_interval=OUTPUT_INTERVAL, stop_time=STOP_TIME):
    sv = {"v_start": H.impact_velocity(energy)}
    res = H.simulate(sv, stop_time=stop_time, output_interval=output_interval)
    return sv, res, H.paper_quantities(res, sv)


def main():
    p = H.full_parameters()
    m, g = p["m"], p["g"]
    runs = {e: run_energy(e) for e in ENERGIES}

    headers = ["impact energy, J", "v_start, m/s", "x_max, m", "t(x_max), s", "x_2, m",
               "t(x_2), s", "F(x_2) = R(x_2) - m*g, N", "dissipated share",
               "peak |a_body|, m/s2"]
    rows = []
    for e, (sv, res, q) in runs.items():
        rows.append([e, sv["v_start"], q["x_max"], q["t_x_max"], q["x_2"], q["t_x_2"],
                     q["F_x2"], q["share"], float(res["a_body_peak"][-1])])
    table = H.markdown_table(headers, rows)

    x2 = np.array([runs[e][2]["x_2"] for e in ENERGIES])
    f2 = np.array([runs[e][2]["F_x2"] for e in ENERGIES])
    xm = np.array([runs[e][2]["x_max"] for e in ENERGIES])
    summary = (
        f"Over a factor 4 in impact energy (1000 to 4000 J) x_max grows from {xm[0]:.3f} m "
        f"to {xm[-1]:.3f} m ({xm[-1] / xm[0]:.2f} times), while x_2 moves from "
        f"{x2[0]:.4f} to {x2[-1]:.4f} m ({x2[-1] / x2[0]:.2f} times, spread "
        f"{1000 * (x2.max() - x2.min()):.1f} mm) and F(x_2) from {f2[0]:.0f} to "
        f"{f2[-1]:.0f} N ({f2[-1] / f2[0]:.2f} times). So x_2 and F(x_2) do depend on "
        "the energy, but far less than the lower stop does; that is the sense in which "
        "the model supports the paper's 'change only slightly'. x_2 < 0 (the body "
        "comes back above the neutral position) in "
        + ("all three cases." if np.all(x2 < 0) else "NOT all cases."))

    figs = []
    fig, ax = H.new_figure("Impact energy series (variable friction): displacement",
                           "time t [s]", "displacement x [m] (+ down)")
    for e, (sv, res, q) in runs.items():
        line, = ax.plot(res["time"], res["x"], label=f"{e:.0f} J (v_start = {sv['v_start']:.3f} m/s)")
        ax.plot([q["t_x_2"]], [q["x_2"]], "o", color=line.get_color(),
                label=f"{e:.0f} J: x_2 = {q['x_2']:.4f} m")
    ax.axhline(0.70, color="grey", ls="--", lw=1, label="paper x_max = 0.70 m (2000 J)")
    ax.axhline(-0.11, color="grey", ls=":", lw=1, label="paper x_2 = -0.11 m (2000 J)")
    ax.set_ylim(max(q["x_max"] for _, _, q in runs.values()) + 0.08, -0.2)  # inverted
    ax.legend(loc="lower right", fontsize=7)
    figs.append((H.save_figure(fig, f"{NAME}_x.png").name,
                 "x(t) from the FMU for the three impact energies (axis inverted); dots: "
                 "first upper stop x_2; grey: the paper's 2000 J values."))

    fig, ax = H.new_figure("Impact energy series: force-displacement, first oscillation",
                           "displacement x [m] (+ down)", "F_spring + F_friction - m*g [N] (+ up)")
    for e, (sv, res, q) in runs.items():
        first = res["time"] <= q["t_x_2"]
        line, = ax.plot(res["x"][first],
                        (res["F_spring"] + res["F_friction"] - m * g)[first], label=f"{e:.0f} J")
        ax.plot([q["x_2"]], [q["F_x2"]], "o", color=line.get_color(),
                label=f"{e:.0f} J: F(x_2) = {q['F_x2']:.0f} N")
    ax.plot([-0.11], [-5450], "kx", ms=10, mew=2, label="paper 2000 J: (-0.11 m, -5450 N)")
    ax.legend(loc="lower right", fontsize=7)
    figs.append((H.save_figure(fig, f"{NAME}_hysteresis.png").name,
                 "Hysteresis loops of the first oscillation (FMU outputs); dots: "
                 "F(x_2) = R(x_2) - m*g at the upper stop."))

    sections = [
        ("", "FMU defaults (variable friction), v_start = sqrt(2*E/m); fmpy "
             f"Co-Simulation, output interval {OUTPUT_INTERVAL} s, stop time {STOP_TIME} s."),
        ("Results", table),
        ("Does x_2 change only slightly?", summary),
    ]
    H.write_report(NAME, "Impact energy series: 1000, 2000, 4000 J", sections,
                   ["energy_J", "v_start", "x_max", "t_x_max", "x_2", "t_x_2", "F_x2",
                    "share", "a_body_peak"], rows, figs,
                   runs=[(f"{e:.0f} J", runs[e][1]) for e in ENERGIES])
    return dict(runs={e: r[2] for e, r in runs.items()}, table=table, summary=summary)


if __name__ == "__main__":
    H.run_script(main)
