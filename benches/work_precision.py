"""Work-precision, FMU integrator against scipy, on the same problem (the 2 s impact,
both QZS spring models). Reads what examples/work_precision.rs wrote (the FMU's
integrator, DOPRI5 at tolerances >= 1e-8 and DOP853 below, at each tolerance and the reference at 1e-13) and adds, at the same
tolerances (same rtol, same absolute scales), scipy's solve_ivp:

- DOP853, restarted at every event (stops and friction kinks), one smooth
  right-hand side per segment, as the FMU integrates (bench_scipy.careful_run);
- RK45 (the same Dormand-Prince 5(4) pair as the FMU's), restarted likewise;
- DOP853 restarted at the stops only, the kinks left inside the right-hand side
  (what a plain script does, compare_scipy.py).

Errors against the same reference: max |x(t) - x_ref(t)| on the 1 ms grid, and of
x_max, x_min. The RHS evaluations at equal error come from log-log interpolation of
each method's curve. The reference itself is checked against scipy's DOP853 at
1e-13 (an independent solution).

Writes into target/report/bench/: wp_scipy.csv, work_precision.md,
work_precision.json, wp_error_vs_rhs.png, wp_error_vs_time.png.
Run: python benches/work_precision.py [--smoke]  (after the Rust example).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scipy as bs  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MODELS = {
    "tanh": {},
    "geometric": dict(spring_model=2, x0=0.05),
}
METHODS = [
    ("DOP853", "DOP853", True),
    ("RK45", "RK45", True),
    ("DOP853 stops only", "DOP853", False),
]
ERROR_LEVELS = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11]


def read_rust():
    rows = list(csv.DictReader(open(bs.BENCH_DIR / "wp_rust.csv")))
    out = {}
    for r in rows:
        out.setdefault(r["model"], []).append(dict(
            tol=float(r["tolerance"]), err_grid=float(r["err_x_grid_m"]),
            err_max=float(r["err_x_max_m"]), err_min=float(r["err_x_min_m"]),
            nfev=int(r["rhs_evaluations"]), time=float(r["time_per_run_s"])))
    return out


def read_reference(model):
    path = bs.BENCH_DIR / f"wp_reference_{model}.csv"
    header = path.open().readline()
    x_max = float(header.split("x_max = ")[1].split(",")[0])
    x_min = float(header.split("x_min = ")[1].split(",")[0])
    data = np.loadtxt(path, delimiter=",", skiprows=2)
    return dict(x=data[:, 1], x_max=x_max, x_min=x_min)


def equal_error_nfev(points, level, key="nfev"):
    """`key` (RHS evaluations or time) at error `level`, interpolated in log-log
    between the two runs whose errors bracket it; None outside the measured range."""
    pts = sorted(((p["err_grid"], p[key]) for p in points if p["err_grid"] > 0), reverse=True)
    for (e0, n0), (e1, n1) in zip(pts, pts[1:]):
        if e0 >= level >= e1:
            if e0 == e1:
                return min(n0, n1)
            w = (math.log(e0) - math.log(level)) / (math.log(e0) - math.log(e1))
            return math.exp(math.log(n0) + w * (math.log(n1) - math.log(n0)))
    return None


def main():
    smoke = "--smoke" in sys.argv
    rust = read_rust()
    tolerances = sorted({p["tol"] for pts in rust.values() for p in pts}, reverse=True)
    budget = 0.0 if smoke else 0.3
    results = {m: {"FMU": rust[m]} for m in MODELS}
    csv_rows = []
    reference_check = {}
    for model, overrides in MODELS.items():
        p = bs.parameters(**overrides)
        bs.check_formulas(p)
        ref = read_reference(model)
        independent = bs.careful_run(p, "DOP853", 1e-13)
        reference_check[model] = dict(
            x_grid=float(np.max(np.abs(independent["x"] - ref["x"]))),
            x_max=abs(independent["x_max"] - ref["x_max"]),
            x_min=abs(independent["x_min"] - ref["x_min"]))
        for label, method, kinks in METHODS:
            pts = []
            for tol in tolerances:
                med, _, _, r = bs.time_call(
                    lambda: bs.careful_run(p, method, tol, restart_at_kinks=kinks),
                    min_runs=1, budget=budget, max_runs=50)
                pt = dict(tol=tol, err_grid=float(np.max(np.abs(r["x"] - ref["x"]))),
                          err_max=abs(r["x_max"] - ref["x_max"]), err_min=abs(r["x_min"] - ref["x_min"]),
                          nfev=r["nfev"], time=med)
                pts.append(pt)
                csv_rows.append([model, label, f"{tol:.3e}", f"{pt['err_grid']:.3e}", f"{pt['err_max']:.3e}",
                                 f"{pt['err_min']:.3e}", pt["nfev"], f"{med:.6e}"])
                print(f"{model:9s} {label:18s} tol {tol:.1e}: err x(t) {pt['err_grid']:.2e} m, "
                      f"{pt['nfev']} RHS, {med * 1e3:.2f} ms", flush=True)
            results[model][label] = pts

    with open(bs.bench_dir() / "wp_scipy.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["model", "method", "tolerance", "err_x_grid_m", "err_x_max_m", "err_x_min_m",
                    "rhs_evaluations", "time_per_run_s"])
        w.writerows(csv_rows)

    # Equal-error table: RHS evaluations (and time) each method needs for an error level.
    equal = {}
    for model in MODELS:
        equal[model] = {}
        for level in ERROR_LEVELS:
            row = {label: equal_error_nfev(pts, level) for label, pts in results[model].items()}
            times = {label: equal_error_nfev(pts, level, "time") for label, pts in results[model].items()}
            if row["FMU"] is None:
                continue
            equal[model][f"{level:.0e}"] = dict(nfev=row, time=times)

    labels = ["FMU"] + [m[0] for m in METHODS]
    md = ["Error: the largest |x(t) - x_ref(t)| on the 1 ms grid, x_ref the 1e-13 reference.\n"]
    for model in MODELS:
        md.append(f"\n### {model}\n\nRHS evaluations needed for a given error (log-log interpolation "
                  "between measured tolerances; - outside the measured range), and the FMU's ratio "
                  "to scipy's (below 1: the FMU needs fewer):\n\n")
        rows = []
        for level, d in equal[model].items():
            n = d["nfev"]
            ours = n["FMU"]
            ratio = lambda lb: f"{ours / n[lb]:.2f}" if n[lb] else "-"  # noqa: E731
            rows.append([level] + [f"{n[lb]:.0f}" if n[lb] is not None else "-" for lb in labels]
                        + [ratio("DOP853"), ratio("RK45")])
        md.append(bs.markdown_table(["error, m"] + labels + ["FMU / DOP853", "FMU / RK45"], rows))
        md.append("\nPer tolerance (error of x(t) / x_max / x_min in m; RHS evaluations; time per run):\n\n")
        rows = []
        for i, tol in enumerate(tolerances):
            row = [f"{tol:.1e}"]
            for lb in labels:
                pt = next((q for q in results[model][lb] if q["tol"] == tol), None)
                row.append(f"{pt['err_grid']:.1e} / {pt['err_max']:.1e} / {pt['err_min']:.1e}; "
                           f"{pt['nfev']}; {pt['time'] * 1e6:,.0f} us" if pt else "-")
            rows.append(row)
        md.append(bs.markdown_table(["tolerance"] + labels, rows))
        rc = reference_check[model]
        md.append(f"\nReference check: the Rust reference (1e-13) and scipy DOP853 at 1e-13 differ by "
                  f"{rc['x_grid']:.1e} m in x(t), {rc['x_max']:.1e} m in x_max, {rc['x_min']:.1e} m in x_min.\n")
    (bs.bench_dir() / "work_precision.md").write_text("".join(md))
    bs.write_json("work_precision.json", dict(smoke=smoke, tolerances=tolerances, results=results,
                                              equal_error=equal, reference_check=reference_check,
                                              python=bs.python_for_report()))

    styles = {"FMU": ("k", "o"), "DOP853": ("tab:blue", "s"), "RK45": ("tab:orange", "^"),
              "DOP853 stops only": ("tab:green", "v")}
    for key, xlabel, name in [("nfev", "RHS evaluations per run", "wp_error_vs_rhs.png"),
                              ("time", "time per run, s", "wp_error_vs_time.png")]:
        fig, axes = plt.subplots(1, 2, figsize=(12, 5))
        for ax, model in zip(axes, MODELS):
            for lb in labels:
                pts = results[model][lb]
                color, marker = styles[lb]
                ax.loglog([q[key] for q in pts], [max(q["err_grid"], 1e-16) for q in pts],
                          marker=marker, color=color, label=lb)
            ax.set_title(f"{model} spring: 2 s impact, 1 ms output")
            ax.set_xlabel(xlabel + (" (FMU: Rust, scipy: Python)" if key == "time" else ""))
            ax.set_ylabel("max |x(t) - x_ref(t)|, m")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend()
        fig.tight_layout()
        fig.savefig(bs.bench_dir() / name, dpi=110)
        plt.close(fig)
    print((bs.bench_dir() / "work_precision.md").read_text())


if __name__ == "__main__":
    main()
