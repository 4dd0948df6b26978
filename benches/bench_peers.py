"""Peers of the FMU on the default experiment (2000 J impact, tanh spring, variable
friction with stick-slip, 0..2 s, x on the 1 ms grid), at equal accuracy:

- SUNDIALS CVODE (benches/peers/cvode_peer.c): root finding for the same events,
  CVodeReInit at each, 1 ms communication points in CV_NORMAL mode, as a Modelica
  tool's co-simulation FMU integrates; BDF + Newton + dense (Modelica tools' choice)
  and Adams + fixed point (CVODE's non-stiff option), at half-decade tolerances;
- fixed-step RK4 in the FMI Reference FMUs' style (benches/peers/rk4_peer.c): events by
  sign change after each step, located inside the step (regula falsi on re-stepped
  RK4), over a range of step sizes; and the Reference FMUs' own way, the event handled
  at the end of the step where it is seen (not located);
- the FMU itself from the native C-API loop (examples/fmu_native_loop.rs), measured in
  the same run.

Error: against the tight scipy reference (bench_scipy.careful_run, DOP853 at rtol
1e-13, restarted at every stop and kink): the largest |x - x_ref| on the 1 ms grid,
and the errors of x_max, x_min and x(2 s). Equal accuracy: a peer's cheapest measured
setting whose grid error is at most the FMU default run's (tolerance 1e-8).

The C programs time themselves (median over repeated runs, each run from creation to
free); scripts/bench builds them (cc -O3; CVODE from libsundials-dev) into
target/peers/ and runs this script. Writes target/report/bench/peers.json and peers.md.

Run: python benches/bench_peers.py [--smoke]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scipy as bs  # noqa: E402
from compare_scipy import native_loop  # noqa: E402

PEERS_DIR = Path(os.environ.get("QZS_PEERS_DIR", bs.REPO_ROOT / "target" / "peers"))
FMU_TOL = 1e-8

FULL = dict(
    cvode_tols=[10.0 ** (-e / 2) for e in range(8, 25)],  # 1e-4 .. 1e-12, half decades
    rk4_h=[5e-4, 8e-4, 1e-3, 1.1e-3, 1.2e-3, 1.3e-3, 1.4e-3, 1.5e-3, 1.6e-3, 1.8e-3, 2e-3, 2.5e-3, 3e-3],
    rk4_step_end_h=[1e-3, 1e-4, 1e-5],
    budget=0.25, min_runs=5, native_runs=None)
SMOKE = dict(cvode_tols=[1e-6, 10.0 ** -10.5], rk4_h=[1e-3, 1.4e-3], rk4_step_end_h=[1e-3],
             budget=0.0, min_runs=3, native_runs=20)


def peer(exe, args, budget, min_runs):
    path = PEERS_DIR / exe
    if not path.exists():
        sys.exit(f"{path} is missing: scripts/bench builds it (or set QZS_PEERS_DIR)")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "peer.json"
        subprocess.run([str(path), *args, "--budget", str(budget), "--min-runs", str(min_runs),
                        "--json", str(out)], check=True)
        return json.loads(out.read_text())


def errors(x, x_max, x_min, ref):
    x = np.asarray(x, dtype=float)
    return dict(x_grid=float(np.max(np.abs(x - ref["x"]))), x_max=abs(x_max - ref["x_max"]),
                x_min=abs(x_min - ref["x_min"]), x_end=abs(float(x[-1]) - float(ref["x"][-1])))


def equal_accuracy(rows, bound):
    """The cheapest row whose grid error is at most `bound` (None if none is)."""
    ok = [r for r in rows if r["error"]["x_grid"] <= bound]
    return min(ok, key=lambda r: r["per_run_s_median"]) if ok else None


def fmt_us(s):
    return f"{s * 1e6:,.0f} us" if s >= 1e-4 else f"{s * 1e6:.1f} us"


def fmt_err(e):
    return f"{e['x_grid']:.1e} / {e['x_max']:.1e} / {e['x_min']:.1e} / {e['x_end']:.1e}"


def main():
    smoke = "--smoke" in sys.argv
    cfg = SMOKE if smoke else FULL
    ref = bs.careful_run(bs.parameters(), "DOP853", 1e-13)

    nat = native_loop(runs=cfg["native_runs"])
    fmu_err = errors(nat["x"], nat["x_max"], nat["x_min"], ref)
    stats = (bs.read_json("solver_stats.json") or {}).get("default_one_call", {})
    fmu = dict(per_run_s_median=nat["per_run_s_median"], per_run_s_min=nat["per_run_s_min"],
               runs=nat["runs"], error=fmu_err, rhs=stats.get("rhs_evaluations"),
               steps=(stats["accepted_steps"] + stats["rejected_steps"]) if stats else None,
               events=stats.get("events"))
    bound = fmu_err["x_grid"]

    tols = ",".join(f"{t:.3e}" for t in cfg["cvode_tols"])
    peers = {}
    if not (PEERS_DIR / "cvode_peer").exists():
        print("bench_peers: no cvode_peer (libsundials-dev missing?): CVODE not measured", file=sys.stderr)
    for method in ("bdf", "adams") if (PEERS_DIR / "cvode_peer").exists() else ():
        d = peer("cvode_peer", ["--method", method, "--tols", tols], cfg["budget"], cfg["min_runs"])
        peers[f"cvode_{method}"] = dict(sundials=d["sundials"], rows=d["results"])
    d = peer("rk4_peer", ["--events", "located", "--h", ",".join(f"{h:.6e}" for h in cfg["rk4_h"])],
             cfg["budget"], cfg["min_runs"])
    peers["rk4_located"] = dict(rows=d["results"])
    d = peer("rk4_peer", ["--events", "step-end", "--h", ",".join(f"{h:.6e}" for h in cfg["rk4_step_end_h"])],
             0.0 if smoke else 0.1, 1 if smoke else 3)
    peers["rk4_step_end"] = dict(rows=d["results"])
    for p in peers.values():
        for r in p["rows"]:
            r["error"] = errors(r.pop("x"), r["x_max"], r["x_min"], ref)
        best = equal_accuracy(p["rows"], bound)
        p["equal_accuracy"] = best
        p["ratio_to_fmu"] = best["per_run_s_median"] / fmu["per_run_s_median"] if best else None

    result = dict(smoke=smoke, fmu_tolerance=FMU_TOL, fmu=fmu, bound_x_grid=bound,
                  reference=dict(method="scipy DOP853, restarted at stops and kinks, rtol 1e-13",
                                 nfev=ref["nfev"], x_max=ref["x_max"], x_min=ref["x_min"]),
                  peers=peers)
    bs.write_json("peers.json", result)
    md = markdown(result)
    (bs.bench_dir() / "peers.md").write_text(md)
    print(md)


LABELS = {
    "cvode_bdf": "SUNDIALS CVODE, BDF + Newton + dense, root finding",
    "cvode_adams": "SUNDIALS CVODE, Adams + fixed point, root finding",
    "rk4_located": "fixed-step RK4, events located in the step",
    "rk4_step_end": "fixed-step RK4, events at the step end (Reference FMUs' doFixedStep)",
}


def setting(key, r):
    return f"tol {r['tol']:.1e}" if key.startswith("cvode") else f"h = {r['h'] * 1e3:.3g} ms"


def markdown(res):
    fmu, peers = res["fmu"], res["peers"]
    L = []
    head = ["default experiment", "setting", "time per run (median)", "x FMU", "RHS evaluations", "steps",
            "error x grid / x_max / x_min / x(2 s), m"]
    rows = [["FMU, native C-API loop", "tol 1e-8", fmt_us(fmu["per_run_s_median"]), "1",
             fmu["rhs"] if fmu["rhs"] is not None else "-", fmu["steps"] if fmu["steps"] is not None else "-",
             fmt_err(fmu["error"])]]
    for key, p in peers.items():
        b = p["equal_accuracy"]
        if b:
            rows.append([LABELS[key], setting(key, b), fmt_us(b["per_run_s_median"]),
                         f"{p['ratio_to_fmu']:.1f}", b["rhs"], b["steps"], fmt_err(b["error"])])
        else:
            best = min(p["rows"], key=lambda r: r["error"]["x_grid"])
            rows.append([LABELS[key], f"not reached (best: {setting(key, best)})", "-", "-", "-", "-",
                         fmt_err(best["error"])])
    L.append(f"At equal accuracy: each peer's cheapest measured setting whose error of x on the 1 ms grid "
             f"is at most the FMU's ({res['bound_x_grid']:.2e} m, tolerance 1e-8):\n\n")
    L.append(bs.markdown_table(head, rows))
    for key, p in peers.items():
        L.append(f"\n{LABELS[key]}" + (f" (SUNDIALS {p['sundials']})" if "sundials" in p else "") + ":\n\n")
        L.append(bs.markdown_table(
            ["setting", "time per run (median)", "runs", "RHS evaluations", "steps", "events",
             "error x grid / x_max / x_min / x(2 s), m"],
            [[setting(key, r), fmt_us(r["per_run_s_median"]), r["runs"], r["rhs"], r["steps"], r["events"],
              fmt_err(r["error"])] for r in p["rows"]]))
    return "".join(L)


if __name__ == "__main__":
    main()
