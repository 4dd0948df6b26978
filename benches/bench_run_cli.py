"""End to end: `qzs run` from the command line, as a user runs it, against the batch
runner on one core.

A CSV of 2 s impact scenarios (the native sweep's grid of examples/sweep.rs, energy x b0
x x_star, repeated to length), tolerance 1e-6. For N = 100,000 and 200,000 rows:
`.venv/bin/qzs run SCENARIOS --workers 2 --tolerance 1e-6 --format csv|parquet` in a
subprocess, timed from its start to its exit (Python's start, reading the table, the
cluster, the runs, writing the file); and `BatchRunner.run` on the same table in this
process, one core. The marginal rate between the two lengths, (200,000 - 100,000) /
(t(200,000) - t(100,000)), leaves out what does not grow with the table (starting
Python and the cluster). Per core: the command's marginal rate over 2 workers against
the batch runner's on one core. The rows of every file are checked bit for bit against
BatchRunner.run's table. Rounds interleave the command and the batch runner, so that
both sides see the same moments of a shared machine; the medians over the rounds are
reported. The CPU time of each side (this process's for the batch runner; the command's
and its worker processes' for `qzs run`) is recorded too: its marginal rate per
CPU-second is what a row costs whatever else the machine runs. Writes
target/report/bench/run_cli.json.

Run: `.venv/bin/python benches/bench_run_cli.py [--rounds N] [--sizes N1 N2] [--fmu PATH]`.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from qzs import batch as qb
from qzs import sweep as qs

TOLERANCE = 1e-6


def scenario_table(n):
    """n rows of the native sweep's grid (25 energies x 20 b0 x 20 x_star), repeated."""
    import pandas as pd

    grid = [dict(v_start=float(qs.impact_velocity(e, 142.85)), b0=b0, x_star=xs)
            for xs in np.linspace(0.1, 0.575, 20) for b0 in np.linspace(1500.0, 5300.0, 20)
            for e in np.linspace(500.0, 5000.0, 25)]
    reps = -(-n // len(grid))
    return pd.DataFrame(grid * reps).iloc[:n].reset_index(drop=True)


def run_command(scen_path, out_dir, fmt, fmu):
    qzs = Path(sys.executable).with_name("qzs")
    argv = [str(qzs), "run", str(scen_path), "--fmu", str(fmu), "--workers", "2", "--tolerance", repr(TOLERANCE),
            "--format", fmt, "--no-progress", "--out", str(out_dir)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    # The command's CPU time: its own and its worker processes' (children it waited for).
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def same_rows(path, reference):
    """Every column of BatchRunner.run's table, bit for bit, in the command's file."""
    got = qs.read_table(path)
    for col in reference.columns:
        a, b = got[col], reference[col]
        if col == "error":
            if not (a.fillna("").astype(str).to_numpy() == b.astype(str).to_numpy()).all():
                return False
            continue
        if a.dtype.kind == "f" or b.dtype.kind == "f":
            x = a.to_numpy(dtype=float, na_value=np.nan)
            y = b.to_numpy(dtype=float, na_value=np.nan)
            if not np.array_equal(x.view(np.int64), y.view(np.int64)):
                return False
        elif not (a.astype(str).to_numpy() == b.astype(str).to_numpy()).all():
            return False
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default: 3)")
    ap.add_argument("--sizes", type=int, nargs=2, default=(100_000, 200_000), metavar=("N1", "N2"),
                    help="the two table lengths (default: 100000 200000)")
    ap.add_argument("--fmu", default=None, help="the FMU (default: $QZS_FMU, else target/fmu/QzsIsolator.fmu)")
    args = ap.parse_args(argv)
    fmu = Path(args.fmu or qs.default_fmu()).resolve()
    n1, n2 = args.sizes
    work = Path(tempfile.mkdtemp(prefix="qzs_bench_run_"))
    tables, paths = {}, {}
    for n in (n1, n2):
        tables[n] = scenario_table(n)
        paths[n] = qs.write_table(tables[n], work / f"scenarios_{n}.csv")
    runner = qb.BatchRunner(fmu)
    runner.run(tables[n1].iloc[:200], tolerance=TOLERANCE)  # warm-up
    times = {k: {n1: [], n2: []} for k in ("native", "csv", "parquet")}
    cpu = {k: {n1: [], n2: []} for k in ("native", "csv", "parquet")}
    checked = {}
    load = []
    for _ in range(args.rounds):
        load.append(os.getloadavg()[0])
        for n in (n1, n2):
            t0, c0 = time.perf_counter(), time.process_time()
            reference = runner.run(tables[n], tolerance=TOLERANCE)
            times["native"][n].append(time.perf_counter() - t0)
            cpu["native"][n].append(time.process_time() - c0)
            for fmt in ("csv", "parquet"):
                out = work / f"out_{fmt}_{n}"
                wall, cpu_s = run_command(paths[n], out, fmt, fmu)
                times[fmt][n].append(wall)
                cpu[fmt][n].append(cpu_s)
                checked[f"{fmt}_{n}"] = checked.get(f"{fmt}_{n}", True) and same_rows(out / f"run.{fmt}",
                                                                                        reference)
    med = {k: {n: statistics.median(v[n]) for n in v} for k, v in times.items()}
    marginal = {k: (n2 - n1) / (m[n2] - m[n1]) for k, m in med.items()}
    # The same per CPU-second: on a machine shared with other work the processes get
    # what the others leave them, and CPU time is what each row costs whatever the load.
    med_cpu = {k: {n: statistics.median(v[n]) for n in v} for k, v in cpu.items()}
    marginal_cpu = {k: (n2 - n1) / (m[n2] - m[n1]) for k, m in med_cpu.items()}
    result = dict(sizes=[n1, n2], rounds=args.rounds, tolerance=TOLERANCE, workers=2, fmu=str(fmu),
                  wall_s=med, all_wall_s=times, marginal_scenarios_per_s=marginal,
                  per_core_vs_native={fmt: marginal[fmt] / 2 / marginal["native"] for fmt in ("csv", "parquet")},
                  cpu_s=med_cpu, all_cpu_s=cpu, marginal_scenarios_per_cpu_s=marginal_cpu,
                  per_cpu_s_vs_native={fmt: marginal_cpu[fmt] / marginal_cpu["native"] for fmt in ("csv", "parquet")},
                  bit_for_bit=checked, load_average_1min=load, cores=os.cpu_count())
    bench_dir = qs.REPO_ROOT / "target" / "report" / "bench"
    bench_dir.mkdir(parents=True, exist_ok=True)
    (bench_dir / "run_cli.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
    print(json.dumps(result, indent=1, default=str))
    return 0 if all(checked.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
