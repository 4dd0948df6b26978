"""Throughput of the Dask sweep (qzs.sweep) against the native C-API sweep and fmpy.

Throughput of the same sweep on 1 and 2 local Dask workers, native backend at
tolerances 1e-6 and 1e-8, each beside the native C-API sweep (examples/sweep.rs, run
just before at the same tolerance), the fmpy backend and the direct fmpy loop (the
baseline), and the Monte Carlo study's wall time on 1 and 2 workers (10^6 samples and
10^5 for the quantiles' convergence; --smoke: a few thousand); writes
target/report/bench/sweep_dask.json.

Run: `.venv/bin/python benches/bench_dask.py [--smoke] [--fmu PATH]` (scripts/bench runs it).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from qzs import sweep as qs
from qzs.studies.montecarlo import mc_summary, mc_table, parse_distribution
from qzs.studies.question import PAPER_MASS, record_columns


def bench_table(smoke):
    """The native sweep's grid (examples/sweep.rs): energy x b0 x x_star, tolerance 1e-6."""
    import pandas as pd

    n_e, n_b, n_x = (10, 5, 4) if smoke else (25, 20, 20)
    rows = [dict(v_start=float(qs.impact_velocity(e, PAPER_MASS)), b0=b0, x_star=xs)
            for xs in np.linspace(0.1, 0.575, n_x) for b0 in np.linspace(1500.0, 5300.0, n_b)
            for e in np.linspace(500.0, 5000.0, n_e)]
    return pd.DataFrame(rows)


BENCH_TOLERANCES = (1e-6, 1e-8)
# The Monte Carlo of the benchmark: the paper's design with the README recipe's
# tolerances (2 % on b0, 1 mm on x_star, 3 kg on the payload, the impact energy
# uniform between 1800 and 2200 J).
BENCH_MC = ("b0=normal:3366.69:67", "x_star=normal:0.35:0.001", "m=normal:142.85:3", "energy=uniform:1800:2200")


def native_sweep(binary, tolerance, smoke):
    """Runs examples/sweep.rs's binary at `tolerance`; its JSON (scenarios/s on 1 and
    2 threads), or None without the binary."""
    import subprocess

    if binary is None or not Path(binary).exists():
        return None
    argv = [str(Path(binary).resolve()), "--tolerance", repr(tolerance)] + (["--smoke"] if smoke else [])
    text = subprocess.run(argv, check=True, capture_output=True, text=True, cwd=qs.REPO_ROOT).stdout
    return json.loads(text.strip().splitlines()[-1])


def timed_sweeps(table, fmu, client, addrs, tol, backend, repeats):
    """Median wall time of `repeats` back-to-back sweeps on 1 worker, then of as many
    on 2; the last result."""
    walls, res = {1: [], 2: []}, None
    for k in (1, 2):
        for _ in range(repeats):
            st = {}
            res = qs.run_sweep(table, fmu, client=client, tolerance=tol, progress=False, workers=addrs[:k],
                               stats=st, backend=backend)
            walls[k].append(st["wall_s"])
    return {k: statistics.median(w) for k, w in walls.items()}, res


def bench_montecarlo(fmu, client, addrs, n, seed, workers):
    """The benchmark's Monte Carlo of n samples on the first `workers` workers: wall
    time (sampling, the sweep, the quantiles; the cluster is up) and the summary."""
    plan = qs.plan_for(fmu)
    dists = [parse_distribution(t, plan) for t in BENCH_MC]
    t0 = time.perf_counter()
    table, derived = mc_table(dists, {}, n, seed, plan)
    # every output, as `qzs montecarlo` reads them (its record columns need them)
    res = qs.run_sweep(table, fmu, client=client, workers=addrs[:workers], progress=False)
    res = record_columns(qs.with_missing_columns(res, plan), plan)
    summary = mc_summary(res)
    wall = time.perf_counter() - t0
    summary.pop("sensitivity", None)
    return dict(wall_s=wall, workers=workers, seed=seed, tolerance=plan.default_tolerance, **summary)


def cmd_bench(args):
    import os

    from distributed import Client

    smoke = args.smoke
    table = bench_table(smoke)
    n = len(table)
    repeats = 1 if smoke else 3
    fmu = Path(args.fmu or qs.default_fmu())
    binary = os.environ.get("QZS_NATIVE_SWEEP") or qs.REPO_ROOT / "target" / "release" / "examples" / "sweep"
    us = lambda s: s / n * 1e6  # noqa: E731
    rate = lambda wall: dict(wall_s=wall, us_per_scenario=us(wall), scenarios_per_s=n / wall)  # noqa: E731

    # The direct fmpy loop (the baseline): one instance in this process, no Dask.
    runner = qs.FmuRunner(fmu)
    qs.run_local(table.iloc[:20], runner=runner, tolerance=BENCH_TOLERANCES[0])  # warm-up
    direct = {}
    for tol in BENCH_TOLERANCES:
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            local = qs.run_local(table, runner=runner, tolerance=tol)
            walls.append(time.perf_counter() - t0)
        direct[tol] = (statistics.median(walls), local)

    t_start = time.perf_counter()
    cluster = qs.local_cluster(n_workers=2, threads_per_worker=1, processes=True)
    client = Client(cluster)
    client.wait_for_workers(2)
    startup = time.perf_counter() - t_start
    addrs = sorted(client.scheduler_info()["workers"])
    out = dict(smoke=smoke, scenarios=n, repeats=repeats, cluster_startup_s=startup, tolerances={})
    try:
        # Warm-up: every worker extracts the FMU and loads it, for both backends.
        for backend in qs.BACKENDS:
            qs.run_sweep(table.iloc[:40], fmu, client=client, tolerance=BENCH_TOLERANCES[0], progress=False,
                         batch_size=5, backend=backend)
        for tol in BENCH_TOLERANCES:
            # Rounds of (native sweep, Dask on 1 worker, Dask on 2), interleaved so that
            # both sides of the ratio see the same moments of a shared machine; medians
            # over the rounds (each native figure is the sweep binary's own median).
            # In each round the Dask sweeps run back to back, `repeats` on 1 worker and
            # `repeats` on 2, and give their median: on this VM a sweep that follows an
            # idle or otherwise busy moment starts slower (measured: 2 workers at ~15k
            # scenarios/s after 3 s idle, ~24k back to back), and the native sweep, too,
            # reports the median of its back-to-back sweeps after a warm-up.
            natives, d_walls = [], {1: [], 2: []}
            for _ in range(1 if smoke else 2):
                nat = native_sweep(binary, tol, smoke)
                if nat:
                    natives.append(nat)
                walls, res = timed_sweeps(table, fmu, client, addrs, tol, "native", repeats)
                for k in (1, 2):
                    d_walls[k].append(walls[k])
            nat = None
            if natives:
                nat = dict(natives[-1])
                for key in ("scenarios_per_s", "scenarios_per_s_1_thread", "wall_s", "wall_s_1_thread",
                            "us_per_scenario_1_thread"):
                    nat[key] = statistics.median(n[key] for n in natives)
            local = direct[tol][1]
            entry = dict(native=nat, direct_fmpy=rate(direct[tol][0]),
                         dask_native_1=rate(statistics.median(d_walls[1])),
                         dask_native_2=rate(statistics.median(d_walls[2])),
                         ok=int((res["status"] == "ok").sum()),
                         dask_native_equals_fmpy=bool(res.drop(columns=["error"]).equals(local.drop(columns=["error"]))))
            if not smoke:
                # The same sweep 4 times longer on 2 workers: what the per-sweep costs
                # (submitting, the first and last tasks' ramp, assembling) weigh.
                import pandas as pd

                big = pd.concat([table] * 4, ignore_index=True)
                walls = []
                for _ in range(repeats):
                    st = {}
                    qs.run_sweep(big, fmu, client=client, tolerance=tol, progress=False, workers=addrs, stats=st)
                    walls.append(st["wall_s"])
                w4 = statistics.median(walls)
                entry["dask_native_2_x4"] = dict(scenarios=len(big), wall_s=w4, us_per_scenario=w4 / len(big) * 1e6,
                                                 scenarios_per_s=len(big) / w4)
            if tol == BENCH_TOLERANCES[0]:
                f_walls, fres = timed_sweeps(table, fmu, client, addrs, tol, "fmpy", repeats)
                entry.update(dask_fmpy_1=rate(f_walls[1]), dask_fmpy_2=rate(f_walls[2]),
                             dask_fmpy_equals_fmpy=bool(fres.drop(columns=["error"]).equals(
                                 local.drop(columns=["error"]))))
            if nat:
                entry["per_core_ratio_1"] = entry["dask_native_1"]["scenarios_per_s"] / nat["scenarios_per_s_1_thread"]
                entry["per_core_ratio_2"] = entry["dask_native_2"]["scenarios_per_s"] / nat["scenarios_per_s"]
                if "dask_native_2_x4" in entry:
                    entry["per_core_ratio_2_x4"] = entry["dask_native_2_x4"]["scenarios_per_s"] / nat["scenarios_per_s"]
            out["tolerances"][f"{tol:g}"] = entry
        # The Monte Carlo: N samples on 2 workers and on 1, and N/10 (another seed)
        # for the quantiles' convergence.
        n_mc = 4000 if smoke else 1_000_000
        mc2 = bench_montecarlo(fmu, client, addrs, n_mc, 0, 2)
        mc1 = bench_montecarlo(fmu, client, addrs, n_mc, 0, 1)
        mc_small = bench_montecarlo(fmu, client, addrs, n_mc // 10, 1, 2)
        out["montecarlo"] = dict(samples=n_mc, distributions=list(BENCH_MC), workers_2=mc2, workers_1=mc1,
                                 scaling_1_to_2=mc1["wall_s"] / mc2["wall_s"], tenth=mc_small)
    finally:
        client.close()
        cluster.close()
    bench_dir = qs.REPO_ROOT / "target" / "report" / "bench"
    bench_dir.mkdir(parents=True, exist_ok=True)
    (bench_dir / "sweep_dask.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps(out, indent=1, sort_keys=True))



def main(argv=None):
    ap = argparse.ArgumentParser(prog="bench_dask.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--smoke", action="store_true",
                    help="a small grid of 200 scenarios, one repeat, a Monte Carlo of 4000 samples (default: 10000 "
                         "scenarios, 3 repeats, 10^6 samples)")
    ap.add_argument("--fmu", default=None, metavar="PATH",
                    help="the FMU (default: $QZS_FMU if set, else target/fmu/QzsIsolator.fmu)")
    return cmd_bench(ap.parse_args(argv)) or 0


if __name__ == "__main__":
    sys.exit(main())
