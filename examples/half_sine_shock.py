"""Half-sine base shock: body at rest at the neutral position, base pushed up into it.

a_base(t) = -A*sin(pi*t/T) for 0 <= t <= T, 0 afterwards, A = 20 g = 196.4 m/s2,
T = 11 ms. a_base is the base's absolute acceleration in the inertial frame, positive
DOWN (a base at rest has 0, a base in free fall +g), so a shock that drives the base
upward into the body is negative. In the body's frame this is an inertial force +m*A
downward: the isolator is compressed (x grows).

The signal is passed to fmpy as input (structured array time, a_base) on the 1e-4 s
communication grid. The FMU declares canInterpolateInputs="true" (and
maxOutputDerivativeOrder="1"), but fmpy sends input derivatives only with
simulate_fmu(..., set_input_derivatives=True), which this script does not use (in
fmpy 0.3.32 that option sends lagged slopes and fails for an FMU with two inputs: see
examples/input_interpolation.py). So fmpy sets the value at each communication point
and the FMU holds it over the step: a zero-order hold of the samples.

Run: python examples/half_sine_shock.py
Writes target/report/half_sine_shock.{md,csv} and half_sine_shock_*.png.
"""

from __future__ import annotations

import numpy as np

from qzs import fmu as H

NAME = "half_sine_shock"
G = H.DEFAULTS["g"]
AMPLITUDE = 20.0 * G  # 196.4 m/s2
DURATION = 0.011  # s
STOP_TIME = 1.5
OUTPUT_INTERVAL = 1e-4


def run_shock(start_values=None, stop_time=STOP_TIME, output_interval=OUTPUT_INTERVAL):
    sv = {"v_start": 0.0, "x_start": 0.0}
    sv.update(start_values or {})
    sig = H.half_sine_input(AMPLITUDE, DURATION, stop_time, dt=output_interval)
    res = H.simulate(sv, stop_time=stop_time, output_interval=output_interval, input=sig)
    return sig, res


def shock_metrics(sig, res, dt=OUTPUT_INTERVAL):
    a_in = H.zoh_input_at(sig, res["time"], dt)
    peak_in = float(np.max(np.abs(a_in)))
    peak_body = float(res["a_body_peak"][-1])
    return dict(
        peak_a_base=peak_in,
        peak_a_body=peak_body,
        peak_a_body_sampled=float(np.max(np.abs(res["a_body"]))),
        transmissibility=peak_body / peak_in,
        x_max=float(res["x_max"][-1]),
        x_min=float(res["x_min"][-1]),
        peak_F_base=float(np.max(np.abs(res["F_base"]))),
        delta_v_base=float(np.sum(a_in[:-1]) * dt),
        x_end=float(res["x"][-1]),
        stuck_end=bool(res["stuck"][-1]),
        E_end=float(res["E_dissipated"][-1]),
    )


def main():
    sig, res = run_shock()
    k = shock_metrics(sig, res)
    t = res["time"]
    a_in = H.zoh_input_at(sig, t, OUTPUT_INTERVAL)

    rows = [
        ["peak |a_base| applied (zero-order hold), m/s2", k["peak_a_base"]],
        ["peak |a_body| (FMU a_body_peak output), m/s2", k["peak_a_body"]],
        ["peak |a_body| over the samples, m/s2", k["peak_a_body_sampled"]],
        ["shock transmissibility peak|a_body| / peak|a_base|", k["transmissibility"]],
        ["base velocity change (integral of a_base), m/s", k["delta_v_base"]],
        ["x_max (FMU output), m", k["x_max"]],
        ["x_min (FMU output), m", k["x_min"]],
        ["peak |F_base|, N", k["peak_F_base"]],
        [f"x at t = {STOP_TIME} s, m", k["x_end"]],
        [f"stuck at t = {STOP_TIME} s", k["stuck_end"]],
        ["energy dissipated by friction, J", k["E_end"]],
    ]
    table = H.markdown_table(["quantity", "value"], rows)

    figs = []
    fig, ax = H.new_figure("Half-sine base shock (20 g, 11 ms): accelerations",
                           "time t [s]", "absolute acceleration, inertial frame [m/s2] (+ down)")
    zoom = t <= 0.12
    ax.step(t[zoom], a_in[zoom], where="post", label="a_base (input, as held by fmpy)")
    ax.plot(t[zoom], res["a_body"][zoom], label="a_body (FMU output)")
    ax.axhline(-AMPLITUDE, color="grey", ls=":", lw=1, label=f"-A = {-AMPLITUDE:.1f} m/s2")
    ax.axhline(k["peak_a_body"], color="tab:orange", ls="--", lw=1,
               label=f"peak |a_body| = {k['peak_a_body']:.2f} m/s2")
    ax.axhline(-k["peak_a_body"], color="tab:orange", ls="--", lw=1)
    ax.legend(loc="lower right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_accel.png").name,
                 "Base and body absolute accelerations over the first 0.12 s."))

    fig, ax = H.new_figure("Half-sine base shock: body acceleration, whole run",
                           "time t [s]", "a_body [m/s2] (+ down)")
    ax.plot(t, res["a_body"], label="a_body (FMU output)")
    ax.legend(loc="upper right", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_accel_full.png").name,
                 "Body acceleration over the whole run (friction stick-slip shows as jumps)."))

    fig, ax = H.new_figure("Half-sine base shock: relative displacement",
                           "time t [s]", "displacement x [m] (+ down, relative to base)")
    ax.plot(t, res["x"], label="x(t) (FMU)")
    ax.axhline(k["x_max"], color="tab:red", ls="--", lw=1, label=f"x_max = {k['x_max']:.4f} m")
    ax.axhline(k["x_min"], color="tab:green", ls="--", lw=1, label=f"x_min = {k['x_min']:.4f} m")
    stuck = res["stuck"].astype(bool)
    if stuck.any():
        ax.plot(t[stuck], res["x"][stuck], ".", ms=1.5, color="black", label="stuck")
    ax.invert_yaxis()
    ax.legend(loc="best", fontsize=8)
    figs.append((H.save_figure(fig, f"{NAME}_x.png").name,
                 "Relative displacement x(t) (axis inverted); "
                 + ("black dots: samples where the FMU reports the body stuck."
                    if stuck.any() else
                    f"the body never sticks within {STOP_TIME} s (f = 0 for x <= 0).")))

    sections = [
        ("", f"FMU defaults (tanh spring, variable friction) with v_start = 0, x_start = 0. "
             f"Base shock a_base(t) = -A*sin(pi*t/T), A = 20 g = {AMPLITUDE:.1f} m/s2, "
             f"T = {DURATION * 1000:.0f} ms (negative: the base accelerates upward into the "
             "body; SPEC: + down). fmpy Co-Simulation, input on the "
             f"{OUTPUT_INTERVAL} s communication grid (zero-order hold), stop time "
             f"{STOP_TIME} s."),
        ("Results", table),
    ]
    csv_rows = [[r[0], r[1]] for r in rows]
    H.write_report(NAME, "Half-sine base shock, 20 g / 11 ms", sections,
                   ["quantity", "value"], csv_rows, figs, runs=[("20 g / 11 ms shock", res)])
    return dict(metrics=k, table=table)


if __name__ == "__main__":
    H.run_script(main)
