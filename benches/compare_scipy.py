"""Side by side, in one run: the default experiment (2000 J impact, 2 s, 1 ms output,
tolerance 1e-8) as an engineer would write it in Python with scipy, and the FMU
called from a native loop and from fmpy.

1. scipy: the equations written out plainly, solve_ivp(method="DOP853") with an
   event function for the stops (v = 0), restarted at each stop with the friction
   direction flipped (or held for good when static friction holds the body), the
   output on the 1 ms grid through t_eval; rtol 1e-8 and the FMU's absolute
   tolerances (1e-11 m, 1e-10 m/s). The friction law's kinks at x = 0 and x_star are
   left to the step-size control, as one would.
2. The FMU from a native loop: target/release/examples/fmu_native_loop (a Rust
   program that loads the release QzsIsolator.so and drives its C API: 2000
   fmi2DoStep of 1 ms and fmi2GetReal of four outputs after each), run as a
   subprocess; it prints its own time per run.
3. The FMU from fmpy.simulate_fmu: on the .fmu file (validation, extraction, loading
   included: what `simulate_fmu('QzsIsolator.fmu')` costs) and on a pre-extracted
   directory without validation (the loop alone).

The results must agree to the tolerance or the comparison is void. "To the
tolerance" here: x on the 1 ms grid, x_max and x_min of each solution (FMU and
scipy script) within 10*rtol*max|x| of an independent tight reference (careful
DOP853 at rtol 1e-13, restarted at stops and kinks; bench_scipy.careful_run), the
global error of a tolerance-1e-8 solution over the run's ~10 events; so the two
agree with each other within twice that. All the differences are reported, also in
units of rtol*max|x|.

Writes target/report/bench/compare_scipy.json and compare_scipy.md.
Run: python benches/compare_scipy.py [--smoke]   (after ./build-fmu and
cargo build --release --example fmu_native_loop; scripts/bench does both).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scipy as bs  # noqa: E402

RTOL = 1e-8


# --- 1. What an engineer writes --------------------------------------------------

def engineer_scipy(rtol=RTOL):
    m, g = 142.85, 9.82                      # kg, m/s2
    h, k, d, a, x0 = 53500.0, 6.5, 1.74, 50302.12, 0.045
    b0, x_star = 3366.69, 0.35               # friction: ramp 0..x_star, then b0/2
    v0 = math.sqrt(2 * 2000.0 / m)           # 2000 J impact

    def R(x):                                # spring force, N, up
        return h * math.tanh(k * (x + x0) + d) - a

    def f(x):                                # friction level, N
        return 0.5 * b0 * min(max(x / x_star, 0.0), 1.0)

    def rhs(t, y, s):                        # s = +1 sliding down, -1 sliding up
        x, v = y
        return [v, g - (R(x) + s * f(x)) / m]

    def stop(t, y, s):
        return y[1]
    stop.terminal = True

    t_out = np.linspace(0.0, 2.0, 2001)
    xs, t, y, s = [], 0.0, [0.0, v0], 1
    x_stops, nfev = [0.0], 0
    while t < 2.0:
        stop.direction = -s                  # v falls through 0 going down, rises going up
        sol = solve_ivp(rhs, (t, 2.0), y, method="DOP853", rtol=rtol,
                        atol=[rtol * 1e-3, rtol * 1e-2], args=(s,), events=stop,
                        t_eval=t_out[len(xs):])
        nfev += sol.nfev
        xs.extend(sol.y[0])
        if sol.status != 1:
            break
        t, y = sol.t_events[0][0], [sol.y_events[0][0][0], 0.0]
        x_stops.append(y[0])
        net = m * g - R(y[0])                # force pushing the body at rest
        if abs(net) <= f(y[0]):              # static friction holds it
            xs.extend([y[0]] * (len(t_out) - len(xs)))
            break
        s = 1 if net > 0 else -1
    xs = np.array(xs)
    return dict(x=xs, x_max=max(max(x_stops), xs[-1]), x_min=min(min(x_stops), xs[-1]), nfev=nfev)


# --- 2. The FMU from a native loop --------------------------------------------------

def native_loop(runs=None):
    exe = Path(os.environ.get("QZS_NATIVE_LOOP",
                              bs.REPO_ROOT / "target" / "release" / "examples" / "fmu_native_loop"))
    if not exe.exists():
        sys.exit(f"{exe} is missing: cargo build --release --example fmu_native_loop")
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "native.csv"
        cmd = [str(exe), "--csv", str(csv)] + (["--runs", str(runs)] if runs else [])
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        summary = json.loads(out.strip().splitlines()[-1])
        data = np.genfromtxt(csv, delimiter=",", names=True)
    summary["x"] = data["x"]
    return summary


# --- 3. The FMU from fmpy ------------------------------------------------------------

def fmpy_runs(smoke):
    import fmpy
    fmu = bs.REPO_ROOT / "target" / "fmu" / "QzsIsolator.fmu"
    kwargs = dict(stop_time=2.0, output_interval=1e-3, relative_tolerance=RTOL,
                  output=["x", "x_max", "x_min"])
    full = bs.time_call(lambda: fmpy.simulate_fmu(str(fmu), **kwargs),
                        min_runs=2 if smoke else 5, budget=0.0 if smoke else 1.0)
    unzipdir = fmpy.extract(str(fmu))
    md = fmpy.read_model_description(unzipdir)
    loop = bs.time_call(lambda: fmpy.simulate_fmu(unzipdir, model_description=md, validate=False,
                                                  **kwargs),
                        min_runs=2 if smoke else 5, budget=0.0 if smoke else 1.0)
    res = loop[3]
    return full, loop, dict(x=np.asarray(res["x"]), x_max=float(res["x_max"][-1]),
                            x_min=float(res["x_min"][-1]), n=len(res))


def main():
    smoke = "--smoke" in sys.argv
    grid = bs.time_grid()

    s_med, s_min, s_runs, sci = bs.time_call(engineer_scipy, min_runs=3 if smoke else 7,
                                             budget=0.0 if smoke else 2.0)
    nat = native_loop(runs=50 if smoke else None)
    fm_full, fm_loop, fm = fmpy_runs(smoke)
    ref = bs.careful_run(bs.parameters(), "DOP853", 1e-13)

    assert len(sci["x"]) == len(grid) == len(nat["x"]), (len(sci["x"]), len(nat["x"]))
    scale = float(np.max(np.abs(ref["x"])))
    bound = 10 * RTOL * scale

    def diffs(a, b):
        return dict(x_grid=float(np.max(np.abs(a["x"] - b["x"]))),
                    x_max=abs(a["x_max"] - b["x_max"]), x_min=abs(a["x_min"] - b["x_min"]))

    nat_r = dict(x=nat["x"], x_max=nat["x_max"], x_min=nat["x_min"])
    agree = diffs(nat_r, sci)
    fmpy_vs_native = float(np.max(np.abs(fm["x"][:len(grid)] - nat["x"]))) if fm["n"] >= len(grid) else math.nan
    errors = dict(fmu=diffs(nat_r, ref), scipy=diffs(sci, ref))
    # Both solutions accurate to the tolerance (within the bound of the independent
    # reference), hence within twice the bound of each other.
    agreed = (all(v <= bound for e in errors.values() for v in e.values())
              and all(v <= 2 * bound for v in agree.values()))

    native_s = nat["per_run_s_median"]
    result = dict(
        rtol=RTOL, smoke=smoke, agreement_bound_m=bound, agreed=agreed, rtol_times_scale_m=RTOL * scale,
        fmu_vs_scipy=agree, error_vs_reference=errors, fmpy_vs_native_x_grid=fmpy_vs_native,
        reference=dict(method="DOP853 careful, rtol 1e-13", nfev=ref["nfev"], x_max=ref["x_max"],
                       x_min=ref["x_min"]),
        scipy=dict(per_run_s_median=s_med, per_run_s_min=s_min, runs=s_runs, nfev=sci["nfev"],
                   x_max=sci["x_max"], x_min=sci["x_min"]),
        native=dict(per_run_s_median=native_s, per_run_s_min=nat["per_run_s_min"],
                    runs=nat["runs"], x_max=nat["x_max"], x_min=nat["x_min"]),
        fmpy_file=dict(per_run_s_median=fm_full[0], per_run_s_min=fm_full[1], runs=fm_full[2]),
        fmpy_extracted=dict(per_run_s_median=fm_loop[0], per_run_s_min=fm_loop[1], runs=fm_loop[2]),
        ratio_scipy_over_native=s_med / native_s,
        ratio_fmpy_file_over_native=fm_full[0] / native_s,
        ratio_scipy_over_fmpy_extracted=s_med / fm_loop[0],
        python=bs.python_for_report(),
    )
    bs.write_json("compare_scipy.json", result)

    us = lambda s: f"{s * 1e6:,.0f} us" if s < 0.01 else f"{s * 1e3:,.2f} ms"  # noqa: E731
    rows = [
        ["scipy DOP853, stop events, t_eval (engineer's script)", us(s_med), f"{sci['nfev']}",
         f"{s_med / native_s:,.0f}"],
        ["FMU, native C-API loop (fmu_native_loop)", us(native_s), "-", "1"],
        ["FMU, fmpy.simulate_fmu on the .fmu", us(fm_full[0]), "-", f"{fm_full[0] / native_s:,.0f}"],
        ["FMU, fmpy.simulate_fmu, extracted, no validation", us(fm_loop[0]), "-",
         f"{fm_loop[0] / native_s:,.0f}"],
    ]
    md = bs.markdown_table(["default experiment, tolerance 1e-8", "time per run (median)",
                            "RHS evaluations", "x native loop"], rows)
    md += "\n" + bs.markdown_table(
        ["agreement", "x on the 1 ms grid, m", "x_max, m", "x_min, m"],
        [["FMU vs scipy script", f"{agree['x_grid']:.2e}", f"{agree['x_max']:.2e}", f"{agree['x_min']:.2e}"],
         ["FMU vs reference (1e-13)", f"{errors['fmu']['x_grid']:.2e}", f"{errors['fmu']['x_max']:.2e}",
          f"{errors['fmu']['x_min']:.2e}"],
         ["scipy script vs reference", f"{errors['scipy']['x_grid']:.2e}", f"{errors['scipy']['x_max']:.2e}",
          f"{errors['scipy']['x_min']:.2e}"]])
    unit = RTOL * scale
    md += (f"\nIn units of rtol*max|x| = {unit:.1e} m, x on the grid: FMU vs scipy "
           f"{agree['x_grid'] / unit:.1f}, FMU vs reference {errors['fmu']['x_grid'] / unit:.1f}, "
           f"scipy vs reference {errors['scipy']['x_grid'] / unit:.1f}. Criterion: each within 10 of "
           f"the reference (so within 20 of each other): "
           f"{'met, the comparison holds' if agreed else 'NOT met, the comparison is void'}. "
           f"fmpy's x equals the native loop's to {fmpy_vs_native:.1e} m (the same binary).\n")
    (bs.bench_dir() / "compare_scipy.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
