"""Scenario sweeps of the QzsIsolator FMU on Dask distributed (examples/qzs_sweep.py).

  sweep_dask.py run SCENARIOS OUT [options]   a scenario table (CSV/Parquet) in, results out
  sweep_dask.py design [options]              the friction design study (below)
  sweep_dask.py bench [--smoke]               throughput on 1 and 2 local workers vs the
                                              direct fmpy loop and the native C-API sweep

Options: --fmu PATH (default target/fmu/QzsIsolator.fmu or $QZS_FMU); --scheduler ADDR
(a running Dask scheduler, e.g. tcp://host:8786; default: a LocalCluster); --workers N
(LocalCluster workers, default 2); --threads (LocalCluster with threads in one process
instead of worker processes); --batch-size N; --tolerance TOL; --stop-time S;
--progress / --no-progress (the tqdm bar; default: when stderr is a terminal).

The design study: impact energies 500..4000 J (v_start = sqrt(2 E / m)) against a grid
of friction designs (b0, x_star); the design with the least peak force on the base,
max |F_base| over the run and over all energies, subject to x_max <= 0.8 m at every
energy. Prints the optimum (and each energy's own optimum), writes
target/report/sweep_design_study.csv, .md and the design map
target/report/sweep_design_study.png. When the FMU has no F_base_max/F_base_min
outputs it uses the bound m (g + a_body_peak) instead, and says so.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import qzs_sweep as qs  # noqa: E402

REPORT_DIR = qs.REPO_ROOT / "target" / "report"
MASS, G = 142.85, 9.82
X_MAX_LIMIT = 0.8  # m


def sweep_kwargs(args):
    return dict(scheduler=args.scheduler, n_workers=args.workers, processes=not args.threads,
                batch_size=args.batch_size, tolerance=args.tolerance, stop_time=args.stop_time,
                progress=False if args.no_progress else (True if args.progress else None))


# ---------------------------------------------------------------------------
# run
# ---------------------------------------------------------------------------

def cmd_run(args):
    scenarios = qs.read_table(args.scenarios)
    stats = {}
    res = qs.run_sweep(scenarios, args.fmu, stats=stats, **sweep_kwargs(args))
    qs.write_table(res, args.out)
    errors = int((res["status"] != "ok").sum())
    print(f"{len(res)} scenarios, {errors} failed, {stats['wall_s']:.2f} s "
          f"({len(res) / stats['wall_s']:,.0f} scenarios/s on {stats['threads']} worker threads) -> {args.out}")


# ---------------------------------------------------------------------------
# design study
# ---------------------------------------------------------------------------

PAPER_DESIGN = dict(b0=3366.69, x_star=0.35)
ENERGIES = np.arange(500.0, 4000.1, 500.0)


def design_table(b0s, x_stars, paper=False):
    """Every design (b0, x_star) at every energy; with the paper's design if asked."""
    import pandas as pd

    designs = [(b0, xs) for b0 in b0s for xs in x_stars]
    if paper:
        designs.append((PAPER_DESIGN["b0"], PAPER_DESIGN["x_star"]))
    rows = [dict(b0=float(b0), x_star=float(xs), v_start=float(qs.impact_velocity(e, MASS)), energy_J=e)
            for b0, xs in designs for e in ENERGIES]
    return pd.DataFrame(rows)


def peak_base_force(res):
    """max |F_base| over the run, or the bound m (g + a_body_peak) without F_base_max."""
    if "F_base_max" in res and "F_base_min" in res:
        return np.maximum(res["F_base_max"].abs(), res["F_base_min"].abs()), "max |F_base|"
    return MASS * (G + res["a_body_peak"]), "m (g + a_body_peak), an upper bound of max |F_base|"


def sweep_designs(table, args, client):
    res = qs.run_sweep(table.drop(columns=["energy_J"]), args.fmu, client=client, batch_size=args.batch_size,
                       tolerance=args.tolerance, stop_time=args.stop_time,
                       progress=False if args.no_progress else (True if args.progress else None))
    res["energy_J"] = table["energy_J"].values
    res["peak_F_base_N"], label = peak_base_force(res)
    return res, label


def per_design(res):
    return res.groupby(["b0", "x_star"]).agg(
        worst_peak_F_base_N=("peak_F_base_N", "max"), worst_x_max_m=("x_max", "max"),
        failed=("status", lambda s: int((s != "ok").sum()))).reset_index()


def best_design(designs):
    feasible = designs[(designs["worst_x_max_m"] <= X_MAX_LIMIT) & (designs["failed"] == 0)]
    return (None if feasible.empty else feasible.loc[feasible["worst_peak_F_base_N"].idxmin()]), feasible


def cmd_design(args):
    import pandas as pd
    from distributed import Client

    b0s = np.linspace(1000.0, 12000.0, 12 if args.quick else 23)
    x_stars = np.linspace(0.025, 0.60, 6 if args.quick else 24)
    started = time.perf_counter()
    if args.scheduler:
        client, cluster = Client(args.scheduler), None
    else:
        cluster = qs.local_cluster(args.workers, 1, not args.threads)
        client = Client(cluster)
    try:
        # 1. The coarse grid, and the paper's design.
        coarse, label = sweep_designs(design_table(b0s, x_stars, paper=True), args, client)
        is_paper = (coarse["b0"] == PAPER_DESIGN["b0"]) & (coarse["x_star"] == PAPER_DESIGN["x_star"])
        paper_rows, coarse = coarse[is_paper], coarse[~is_paper]
        grid_designs = per_design(coarse)
        best, _ = best_design(grid_designs)
        # 2. A finer grid around the coarse optimum (one coarse step either way).
        fine = coarse[:0]
        if best is not None:
            db, dx = b0s[1] - b0s[0], x_stars[1] - x_stars[0]
            fb = np.linspace(max(0.0, best["b0"] - db), best["b0"] + db, 11)
            fx = np.linspace(max(0.005, best["x_star"] - dx), best["x_star"] + dx, 11)
            fine, _ = sweep_designs(design_table(fb, fx), args, client)
        threads = sum(client.nthreads().values())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - started
    res = pd.concat([coarse, fine, paper_rows], ignore_index=True)
    failed = res[res["status"] != "ok"]
    if len(failed):
        print(f"warning: {len(failed)} scenarios failed, e.g. {failed['error'].iloc[0]}")
    REPORT_DIR.mkdir(parents=True, exist_ok=True)
    qs.write_table(res, REPORT_DIR / "sweep_design_study.csv")

    swept = pd.concat([coarse, fine], ignore_index=True)
    designs = per_design(swept)
    best, feasible = best_design(designs)
    lines = ["# Friction design study (examples/sweep_dask.py design)\n\n",
             f"{len(res)} scenarios ({wall:.1f} s with the cluster's start, {threads} Dask worker threads): "
             f"impact energies {ENERGIES.min():.0f}..{ENERGIES.max():.0f} J into {MASS} kg; a grid of "
             f"b0 {b0s.min():.0f}..{b0s.max():.0f} N x x_star {x_stars.min():.3f}..{x_stars.max():.3f} m, "
             f"then a finer one around its optimum ({len(fine)} scenarios); the paper's design "
             f"(b0 = {PAPER_DESIGN['b0']} N, x_star = {PAPER_DESIGN['x_star']} m) for comparison. Peak force "
             f"on the base: {label}. Constraint: x_max <= {X_MAX_LIMIT} m at every energy.\n\n"]
    if best is None:
        lines.append("No design of the grid meets the constraint at every energy.\n\n")
    else:
        lines.append(
            f"**Optimum over all energies: b0 = {best['b0']:.0f} N, x_star = {best['x_star']:.3f} m**: "
            f"peak force on the base {best['worst_peak_F_base_N'] / 1e3:.2f} kN (worst energy), "
            f"x_max {best['worst_x_max_m']:.3f} m at the worst energy. The paper's design: "
            f"{paper_rows['peak_F_base_N'].max() / 1e3:.2f} kN, x_max {paper_rows['x_max'].max():.3f} m"
            f"{' (violates the constraint)' if paper_rows['x_max'].max() > X_MAX_LIMIT else ''}. "
            f"{len(feasible)} of {len(designs)} designs swept are feasible.")
        edges = [f"{name} = {best[name]:g} is the smallest swept" if best[name] == swept[name].min() else
                 f"{name} = {best[name]:g} is the largest swept"
                 for name in ("b0", "x_star") if best[name] in (swept[name].min(), swept[name].max())]
        if edges:
            lines.append(f" The optimum lies on the edge of what was swept ({'; '.join(edges)}).")
        lines.append("\n\n")
    lines.append(f"Each energy's own optimum (least peak force with x_max <= {X_MAX_LIMIT} m at that energy), "
                 "and the optimum over all energies at each energy:\n\n")
    lines.append("| energy, J | b0, N | x_star, m | peak force, kN | x_max, m | optimum over all energies: "
                 "peak force, kN | x_max, m |\n|---|---|---|---|---|---|---|\n")
    for e, grp in swept.groupby("energy_J"):
        ok = grp[(grp["x_max"] <= X_MAX_LIMIT) & (grp["status"] == "ok")]
        at_best = grp[(grp["b0"] == best["b0"]) & (grp["x_star"] == best["x_star"])] if best is not None else grp[:0]
        cells = [f"{e:.0f}"]
        if ok.empty:
            cells += ["-"] * 4
        else:
            r = ok.loc[ok["peak_F_base_N"].idxmin()]
            cells += [f"{r['b0']:.0f}", f"{r['x_star']:.3f}", f"{r['peak_F_base_N'] / 1e3:.2f}", f"{r['x_max']:.3f}"]
        if len(at_best):
            r = at_best.iloc[0]
            cells += [f"{r['peak_F_base_N'] / 1e3:.2f}", f"{r['x_max']:.3f}"]
        else:
            cells += ["-", "-"]
        lines.append("| " + " | ".join(cells) + " |\n")
    text = "".join(lines)
    (REPORT_DIR / "sweep_design_study.md").write_text(text)
    plot_design(paper_rows, swept, grid_designs, best, label, REPORT_DIR / "sweep_design_study.png")
    print(text)
    print(f"wrote {REPORT_DIR / 'sweep_design_study.csv'}, .md and .png")


def plot_design(paper, swept, grid_designs, best, label, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    b0s = np.sort(grid_designs["b0"].unique())
    xss = np.sort(grid_designs["x_star"].unique())
    peak = grid_designs.pivot(index="x_star", columns="b0", values="worst_peak_F_base_N").loc[xss, b0s].values
    xmax = grid_designs.pivot(index="x_star", columns="b0", values="worst_x_max_m").loc[xss, b0s].values
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12.5, 5.0), gridspec_kw=dict(width_ratios=[1.25, 1]))
    masked = np.ma.masked_where(xmax > X_MAX_LIMIT, peak / 1e3)
    from matplotlib.colors import ListedColormap

    ax.pcolormesh(b0s, xss, np.ma.masked_where(xmax <= X_MAX_LIMIT, np.ones_like(xmax)), shading="nearest",
                  cmap=ListedColormap(["lightgrey"]))
    mesh = ax.pcolormesh(b0s, xss, masked, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="worst-case peak force on the base, kN")
    cs = ax.contour(b0s, xss, xmax, levels=[X_MAX_LIMIT], colors="red", linewidths=1.5)
    ax.clabel(cs, fmt=lambda v: f"x_max = {v:.1f} m", fontsize=8)
    if best is not None:
        ax.plot(best["b0"], best["x_star"], marker="*", color="white", markeredgecolor="black", markersize=16,
                label=f"optimum: b0 {best['b0']:.0f} N, x_star {best['x_star']:.3f} m")
    ax.plot(PAPER_DESIGN["b0"], PAPER_DESIGN["x_star"], marker="o", color="orange", markeredgecolor="black", label="paper's design")
    ax.set_xlabel("b0, N")
    ax.set_ylabel("x_star, m")
    ax.set_title(f"Design map, 500..4000 J (grey: x_max > {X_MAX_LIMIT} m at some energy)", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)

    paper = paper.sort_values("energy_J")
    ax2.plot(paper["energy_J"], paper["peak_F_base_N"] / 1e3, "o-", color="orange", label="paper's design: peak force")
    if best is not None:
        opt = swept[(swept["b0"] == best["b0"]) & (swept["x_star"] == best["x_star"])].sort_values("energy_J")
        ax2.plot(opt["energy_J"], opt["peak_F_base_N"] / 1e3, "*-", color="C0", label="optimum: peak force")
    ax2.set_xlabel("impact energy, J")
    ax2.set_ylabel(f"peak force on the base, kN ({label.split(',')[0]})")
    ax3 = ax2.twinx()
    ax3.plot(paper["energy_J"], paper["x_max"], "o--", color="orange", alpha=0.6, label="paper's design: x_max")
    if best is not None:
        ax3.plot(opt["energy_J"], opt["x_max"], "*--", color="C0", alpha=0.6, label="optimum: x_max")
    ax3.axhline(X_MAX_LIMIT, color="red", lw=0.8)
    ax3.set_ylabel("x_max, m (dashed)")
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = ax3.get_legend_handles_labels()
    ax2.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    ax2.set_title("Optimum vs the paper's design over the energies", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------
# bench
# ---------------------------------------------------------------------------

def bench_table(smoke):
    """The native sweep's grid (examples/sweep.rs): energy x b0 x x_star, tolerance 1e-6."""
    import pandas as pd

    n_e, n_b, n_x = (10, 5, 4) if smoke else (25, 20, 20)
    rows = [dict(v_start=float(qs.impact_velocity(e, MASS)), b0=b0, x_star=xs)
            for xs in np.linspace(0.1, 0.575, n_x) for b0 in np.linspace(1500.0, 5300.0, n_b)
            for e in np.linspace(500.0, 5000.0, n_e)]
    return pd.DataFrame(rows)


def cmd_bench(args):
    from distributed import Client

    smoke = args.smoke
    table = bench_table(smoke)
    n = len(table)
    tol = 1e-6
    repeats = 1 if smoke else 3
    fmu = Path(args.fmu or qs.default_fmu())

    # The direct loop: one instance in this process, no Dask.
    runner = qs.FmuRunner(fmu)
    qs.run_local(table.iloc[:20], runner=runner, tolerance=tol)  # warm-up
    direct_walls, local = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        local = qs.run_local(table, runner=runner, tolerance=tol)
        direct_walls.append(time.perf_counter() - t0)
    direct = statistics.median(direct_walls)

    t_start = time.perf_counter()
    cluster = qs.local_cluster(n_workers=2, threads_per_worker=1, processes=True)
    client = Client(cluster)
    client.wait_for_workers(2)
    startup = time.perf_counter() - t_start
    addrs = sorted(client.scheduler_info()["workers"])
    try:
        # Warm-up: every worker extracts and instantiates the FMU once.
        qs.run_sweep(table.iloc[:40], fmu, client=client, tolerance=tol, progress=False, batch_size=5)
        walls = {1: [], 2: []}
        same = True
        for _ in range(repeats):
            for k, workers in ((1, addrs[:1]), (2, addrs)):
                st = {}
                res = qs.run_sweep(table, fmu, client=client, tolerance=tol, progress=False, workers=workers,
                                   stats=st)
                walls[k].append(st["wall_s"])
                same &= bool(res.drop(columns=["error"]).equals(local.drop(columns=["error"])))
        ok = int((res["status"] == "ok").sum())
    finally:
        client.close()
        cluster.close()
    w1, w2 = statistics.median(walls[1]), statistics.median(walls[2])

    native = None
    sweep_json = qs.REPO_ROOT / "target" / "report" / "bench" / "sweep.json"
    if sweep_json.exists():
        native = json.loads(sweep_json.read_text())
    us = lambda s: s / n * 1e6  # noqa: E731
    out = dict(smoke=smoke, scenarios=n, tolerance=tol, repeats=repeats, ok=ok,
               cluster_startup_s=startup,
               direct=dict(wall_s=direct, us_per_scenario=us(direct), scenarios_per_s=n / direct),
               dask_1=dict(wall_s=w1, us_per_scenario=us(w1), scenarios_per_s=n / w1),
               dask_2=dict(wall_s=w2, us_per_scenario=us(w2), scenarios_per_s=n / w2),
               dask_equals_direct=same,
               native_us_per_scenario_1_thread=native.get("us_per_scenario_1_thread") if native else None,
               native_scenarios_per_s_2_threads=native.get("scenarios_per_s") if native else None,
               native_scenarios=native.get("scenarios") if native else None)
    if native:
        nat = native["us_per_scenario_1_thread"]
        out["overhead_us_per_scenario"] = dict(direct=us(direct) - nat, dask_1=us(w1) - nat)
    bench_dir = qs.REPO_ROOT / "target" / "report" / "bench"
    bench_dir.mkdir(parents=True, exist_ok=True)
    (bench_dir / "sweep_dask.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps(out, indent=1, sort_keys=True))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)

    def common(p):
        p.add_argument("--fmu", default=None)
        p.add_argument("--scheduler", default=None)
        p.add_argument("--workers", type=int, default=2)
        p.add_argument("--threads", action="store_true")
        p.add_argument("--batch-size", type=int, default=None)
        p.add_argument("--tolerance", type=float, default=None)
        p.add_argument("--stop-time", type=float, default=None)
        p.add_argument("--progress", action="store_true", help="a progress bar even when stderr is no terminal")
        p.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("run", help="scenario table in, results out")
    p.add_argument("scenarios")
    p.add_argument("out")
    common(p)
    p = sub.add_parser("design", help="the friction design study")
    p.add_argument("--quick", action="store_true", help="a coarser grid")
    common(p)
    p = sub.add_parser("bench", help="throughput on 1 and 2 local workers")
    p.add_argument("--smoke", action="store_true")
    p.add_argument("--fmu", default=None)
    args = ap.parse_args(argv)
    {"run": cmd_run, "design": cmd_design, "bench": cmd_bench}[args.cmd](args)


if __name__ == "__main__":
    main()
