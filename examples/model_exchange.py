"""Co-Simulation against Model Exchange: the paper's cases 1 and 2 run through fmpy's
Co-Simulation (the FMU's own integrator), Model Exchange with CVode (fmpy's SUNDIALS
solver, with the FMU's event indicators located by CVode's root finding) and Model
Exchange with fmpy's fixed-step forward Euler (events seen at the end of the step).

Run: python examples/model_exchange.py
Writes target/report/model_exchange.{md,csv} and model_exchange_x.png.
"""

from __future__ import annotations

import time

import fmpy
import numpy as np

from qzs import fmu as H

NAME = "model_exchange"
STOP_TIME = 2.0
OUTPUT_INTERVAL = 1e-3
CASES = [("case 2 (defaults)", {}), ("case 1", H.CASE1_START_VALUES)]
RUNS = [
    ("CS", dict(fmi_type="CoSimulation")),
    ("ME CVode 1e-8", dict(fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8)),
    # fmpy's Euler steps at the output interval, so it gets its own, finer one.
    ("ME Euler 1e-4", dict(fmi_type="ModelExchange", solver="Euler", step_size=1e-4,
                           output_interval=1e-4)),
]
OUTPUTS = ["x", "v", "x_max", "x_min", "E_dissipated", "a_body_max", "F_base_max", "stuck"]


def run(start_values, options):
    t0 = time.perf_counter()
    options = {"output_interval": OUTPUT_INTERVAL, **options}
    res = fmpy.simulate_fmu(str(H.require_fmu()), start_values=start_values, stop_time=STOP_TIME,
                            output=OUTPUTS, **options)
    return res, time.perf_counter() - t0


def main():
    rows, csv_rows, traces = [], [], {}
    for case, sv in CASES:
        base = None
        for label, options in RUNS:
            res, seconds = run(sv, options)
            traces[(case, label)] = res
            last = {k: float(res[k][-1]) for k in OUTPUTS}
            if base is None:
                base = last
            dx = max(abs(last["x_max"] - base["x_max"]), abs(last["x_min"] - base["x_min"]))
            de = abs(last["E_dissipated"] - base["E_dissipated"])
            rows.append([case, label, last["x_max"], last["x_min"], last["E_dissipated"],
                         last["F_base_max"], bool(last["stuck"]), dx, de, 1e3 * seconds])
            csv_rows.append([case, label, last["x_max"], last["x_min"], last["E_dissipated"],
                             last["F_base_max"], int(last["stuck"]), dx, de, seconds])
    headers = ["case", "run", "x_max [m]", "x_min [m]", "E_dissipated [J]", "F_base_max [N]",
               "stuck at 2 s", "|dx| vs CS [m]", "|dE| vs CS [J]", "wall [ms]"]
    table = H.markdown_table(headers, rows)

    figs = []
    fig, ax = H.new_figure("Case 2: x(t) from Co-Simulation and Model Exchange",
                           "time t [s]", "displacement x [m] (+ down)")
    for label, _ in RUNS:
        res = traces[(CASES[0][0], label)]
        ax.plot(res["time"], res["x"], label=label, lw=1.0)
    ax.legend(loc="upper right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_x.png").name,
                 "x(t) of the default impact: CS, ME with CVode and ME with Euler overlap."))
    fig, ax = H.new_figure("Case 2: Model Exchange minus Co-Simulation",
                           "time t [s]", "x_ME - x_CS [m]")
    cs = traces[(CASES[0][0], "CS")]
    for label, _ in RUNS[1:]:
        res = traces[(CASES[0][0], label)]
        # ME results carry extra points at events: compare on the CS grid.
        x_me = np.interp(cs["time"], res["time"], res["x"])
        ax.semilogy(cs["time"], np.abs(x_me - cs["x"]) + 1e-16, label=label, lw=1.0)
    ax.legend(loc="lower right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_dx.png").name,
                 "|x_ME - x_CS| on the 1 ms grid: CVode at rtol 1e-8 stays near its "
                 "tolerance; forward Euler shows its first-order error."))

    sections = [
        ("", "The same FMU, both interfaces, through fmpy: Co-Simulation (the FMU's own "
             "DOP853 at tolerance 1e-8), Model Exchange with CVode at relative tolerance "
             "1e-8 (events located by CVode's root finding on the FMU's indicators), and "
             "Model Exchange with fmpy's forward Euler at 1e-4 s (events handled at the "
             f"end of the step; fmpy's Euler steps at the output interval, so its output "
             f"interval is 1e-4 s). Output interval {OUTPUT_INTERVAL} s, stop time "
             f"{STOP_TIME} s. Wall times include fmpy's archive handling."),
        ("Results", table),
    ]
    H.write_report(NAME, "Co-Simulation against Model Exchange", sections,
                   ["case", "run", "x_max", "x_min", "E_dissipated", "F_base_max", "stuck",
                    "dx_vs_cs", "dE_vs_cs", "wall_s"], csv_rows, figs)
    return dict(table=table, rows=rows)


if __name__ == "__main__":
    H.run_script(main)
