"""Writes BENCHMARKS.md from what scripts/bench measured: criterion's estimates
(target/criterion/*/new/), and the JSON/Markdown files of the examples in
target/report/bench/ (solver_stats, fmu_c_api_alloc, valgrind_alloc, compare_scipy,
work_precision, wp_energies.csv, callgrind, sweep, sweep_design, perf_native_loop, machine).

Run: python benches/bench_report.py [--smoke] [--out PATH]
(--smoke labels the figures as smoke-mode figures; scripts/bench --smoke writes
them to target/report/bench/BENCHMARKS.smoke.md, not to the committed file.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scipy as bs  # noqa: E402

CRITERION = bs.REPO_ROOT / "target" / "criterion"

# criterion id -> (short name, what it measures)
BENCHES = [
    ("fmu_c_api/default run 2 s, 1 ms steps, GetReal x4, tol 1e-8", "C API: default run",
     "instantiate, setup, init, 2000 fmi2DoStep of 1 ms + fmi2GetReal of 4 outputs each, terminate, free"),
    ("fmu_c_api/fmi3 default run 2 s, 1 ms steps, GetFloat64 x4, tol 1e-8", "C API: FMI 3.0 default run",
     "the same through fmi3InstantiateCoSimulation .. fmi3DoStep + fmi3GetFloat64 .. fmi3FreeInstance"),
    ("fmu_c_api/one fmi2DoStep at 10 us steps", "C API: fmi2DoStep at 10 us",
     "mean over a whole 2 s impact (200 000 calls, events included), logging off"),
    ("fmu_c_api/one fmi2DoStep + GetReal x4 at 10 us steps", "C API: fmi2DoStep + GetReal x4 at 10 us",
     "as above, reading x, v, F_base, a_body after each step"),
    ("default run 2 s, 1 ms communication steps", "Rust: default run, 1 ms loop",
     "Simulation::advance_to every 1 ms + outputs()"),
    ("default run 2 s, 1 ms steps, restart at each step", "Rust: default run, restart at each 1 ms",
     "a naive FMU: integrate exactly to each communication point and restart there"),
    ("default run 2 s in one advance_to (solver only)", "Rust: solver only, 2 s",
     "one advance_to(2.0): steps, events, no output loop"),
    ("advance_to at 10 us communication steps", "Rust: advance_to at 10 us",
     "mean over a whole 2 s impact (200 000 calls)"),
    ("one Dopri5 step on the isolator right-hand side", "Rust: one DOPRI5 step",
     "6 RHS evaluations, error control, dense-output coefficients"),
    ("one RHS evaluation (tanh spring, friction ramp)", "Rust: one RHS evaluation", "R(x) (one exp), f(x)"),
    ("one RHS evaluation, chained (latency)", "Rust: one RHS evaluation, chained",
     "the same, each evaluation's x from the last one's acceleration (as stages are): its latency"),
]


def criterion_estimates():
    out = {}
    if not CRITERION.exists():
        return out
    for bench in CRITERION.glob("*/new/benchmark.json"):
        meta = json.loads(bench.read_text())
        est = json.loads((bench.parent / "estimates.json").read_text())
        key = "slope" if est.get("slope") else "mean"
        e = est[key]
        out[meta["full_id"]] = dict(ns=e["point_estimate"], lo=e["confidence_interval"]["lower_bound"],
                                    hi=e["confidence_interval"]["upper_bound"])
    return out


def fmt_time(ns):
    if ns is None:
        return "n/a"
    if ns < 1e3:
        return f"{ns:.1f} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.1f} us"
    return f"{ns / 1e6:.2f} ms"


def met(ok):
    return "**met**" if ok else "**missed**"


def peers_section(peers):
    """The C peers at equal accuracy (benches/bench_peers.py, benches/peers/)."""
    P = peers["peers"]
    L = ["\n## Peers at equal accuracy: SUNDIALS CVODE and fixed-step RK4 (`benches/peers/`, "
         "`benches/bench_peers.py`)\n\n"]
    L.append(
        "The default experiment (2000 J impact, tanh spring, variable friction with stick-slip, 0..2 s, x at "
        "every 1 ms communication point) written in C from `src/model/` (`benches/peers/qzs_model.h`: the "
        "same three states, friction modes, frozen friction pieces and events) and integrated the way other "
        "FMUs do it:\n\n"
        "- **SUNDIALS CVODE** (`cvode_peer.c`, Debian libsundials-dev"
        + (f", SUNDIALS {P['cvode_bdf']['sundials']}" if "cvode_bdf" in P else "") +
        ") as a Modelica tool's co-simulation FMU integrates: zero-crossing functions for the stop v = 0, "
        "the kinks x = 0 and x = x_star and, while stuck, the breakaway margin; CVODE's root finding "
        "locates them, the event is applied (v = 0 and stick or turn back; the next friction piece) and "
        "CVodeReInit restarts; the 1 ms communication points are CVode calls in CV_NORMAL mode (it "
        "steps past them and interpolates). BDF with Newton and a dense linear solver (what Modelica "
        "tools use; difference-quotient Jacobian, its RHS evaluations counted) and Adams with fixed-point "
        "iteration (CVODE's non-stiff option); the FMU's absolute tolerances (tol x [1e-3 m, 1e-2 m/s, "
        "1e-3 J]); tolerances 1e-4..1e-12 in half decades.\n"
        "- **Fixed-step RK4** (`rk4_peer.c`) in the FMI Reference FMUs' style: a fixed solver step, the "
        "event indicators checked for a sign change after each step (the Reference FMUs' `doFixedStep`, "
        "there with forward Euler). *Located*: the crossing found inside the step by regula falsi "
        "(Illinois) on re-stepped RK4, the rest of the step integrated in the new mode; x at the "
        "communication points by cubic Hermite interpolation when the step does not divide 1 ms. "
        "*Step end*: the event handled at the end of the step where it is seen, unlocated, as "
        "`doFixedStep` does.\n\n"
        "Error against the tight scipy reference of the side-by-side section (DOP853 at rtol 1e-13, "
        "restarted at every stop and kink): the largest |x - x_ref| on the 1 ms grid / the errors of "
        "x_max / x_min / x(2 s). Equal accuracy: the peer's cheapest measured setting whose grid error is "
        "at most the FMU default run's. Times: each C program's median over repeated runs, a run from "
        "creation to free (context, solver memory, the 2000 communication steps); the FMU's native "
        "C-API loop measured again in the same step. The C code is built with `cc -O3` and calls "
        "libm's `tanh` (generated C code would); the FMU evaluates tanh through one `exp`. The machine "
        "is shared with other work: the times are noisy (a few tens of per cent between runs), the "
        "counts of RHS evaluations and steps are not.\n\n")
    L.append((bs.BENCH_DIR / "peers.md").read_text())
    fmu = peers["fmu"]
    parts = []
    for key, name in (("cvode_bdf", "CVODE BDF"), ("cvode_adams", "CVODE Adams"),
                      ("rk4_located", "RK4 (events located)")):
        p = P.get(key)
        if p and p.get("ratio_to_fmu"):
            b = p["equal_accuracy"]
            what = f"tol {b['tol']:.1e}" if "tol" in b else f"h = {b['h'] * 1e3:.3g} ms"
            parts.append(f"{name} {p['ratio_to_fmu']:.1f}x ({what}, {b['rhs']} RHS evaluations)")
    if parts:
        L.append(f"\nAt equal accuracy the peers take, relative to the FMU's native loop "
                 f"({fmu['per_run_s_median'] * 1e6:.0f} us): " + "; ".join(parts) + ".")
    if "cvode_bdf" in P:
        loosest = max(P["cvode_bdf"]["rows"], key=lambda r: r["tol"])
        L.append(f" CVODE's cost is mostly per step and per communication point, not in the model: at "
                 f"its loosest tolerance ({loosest['tol']:.0e}) BDF takes {loosest['per_run_s_median'] * 1e6:.0f} "
                 f"us for {loosest['rhs']} RHS evaluations and {loosest['steps']} steps.")
    se = P.get("rk4_step_end")
    if se and not se.get("equal_accuracy"):
        best = min(se["rows"], key=lambda r: r["error"]["x_grid"])
        L.append(f" Unlocated events (the Reference FMUs' way) leave an O(h) error at every stop: "
                 f"{best['error']['x_grid']:.1e} m on the grid even at h = {best['h'] * 1e3:.3g} ms, "
                 f"so that RK4 never reaches the FMU's accuracy.")
    L.append("\n")
    return "".join(L)


def dask_section(d, native=None):
    """The Dask sweep tool's throughput and the Monte Carlo (benches/bench_dask.py)."""
    us = lambda v: f"{v:,.1f}"  # noqa: E731
    per_s = lambda v: f"{v:,.0f}"  # noqa: E731
    tols = d["tolerances"]
    first = next(iter(tols.values()))
    L = ["\n## Sweeps on Dask (`benches/bench_dask.py`: `qzs/sweep.py`, `qzs/batch.py`)\n\n"]
    L.append(
        f"The sweep tool (README, \"Sweeps on Dask\") on the native sweep's {d['scenarios']} scenarios, at "
        f"tolerances {' and '.join(tols)}, measured side by side in one run, in 2 interleaved rounds: the "
        "native C-API sweep (`examples/sweep.rs`, one instance per thread, the median of its own 3 back-to-back "
        f"sweeps after a warm-up), then the same table on a LocalCluster of 2 worker processes (1 thread each), "
        f"{d['repeats']} back-to-back sweeps on 1 worker (every task pinned to one of them) and {d['repeats']} on "
        "2, each figure their median; the table gives the medians over the rounds. (On this VM a sweep that "
        "starts after an idle or busy moment runs slower at first: 2 workers measured ~15k scenarios/s after "
        "3 s idle against ~24k back to back.) *Native backend* (the default): each Dask task is "
        "one partition of the table (about 4 per worker), run by one call of the batch runner "
        "(`batch/`, through `qzs/batch.py`): one instance per call, and per scenario fmi2Reset, the "
        "fmi2SetReal of v_start, b0 and x_star, setup, initialization, one fmi2DoStep of 2 s and the outputs "
        "read back, the FMU's and the batch library's bytes scattered to the workers once (the warm-up does it), the "
        "result table gathered. *fmpy backend* (the baseline): the same calls through fmpy, row by row, "
        "one FMU2Slave per worker, in batches of at most 500; *fmpy direct loop*: that loop in one Python "
        f"process, no Dask; fmpy's figures are medians of {d['repeats']} sweeps. All after a warm-up that loads the FMU on every "
        f"worker (starting the cluster took {d['cluster_startup_s']:.1f} s, not counted). *Per core vs "
        "native*: the Dask sweep's scenarios/s over the native sweep's on as many cores (1 worker against 1 "
        "thread, 2 against 2). Shared machine: noisy.\n\n")
    rows = []
    for tol, t in tols.items():
        nat = t.get("native")
        if nat:
            rows.append(["native C-API sweep (`examples/sweep.rs`), 1 thread", tol,
                         us(nat["us_per_scenario_1_thread"]), per_s(nat["scenarios_per_s_1_thread"]), "-"])
            rows.append([f"native C-API sweep, {nat['threads']} threads", tol,
                         us(1e6 * nat["wall_s"] / nat["scenarios"]), per_s(nat["scenarios_per_s"]), "-"])
        for key, name, ratio in (("dask_native_1", "**Dask, native backend, 1 worker**", "per_core_ratio_1"),
                                 ("dask_native_2", "**Dask, native backend, 2 workers**", "per_core_ratio_2"),
                                 ("dask_native_2_x4", "Dask, native backend, 2 workers, the table 4 times over "
                                                      "(4 x 10000 scenarios)", "per_core_ratio_2_x4"),
                                 ("direct_fmpy", "fmpy direct loop, 1 process (baseline)", None),
                                 ("dask_fmpy_1", "Dask, fmpy backend, 1 worker", None),
                                 ("dask_fmpy_2", "Dask, fmpy backend, 2 workers", None)):
            if key not in t:
                continue
            r = t[key]
            rel = (f"**{100 * t[ratio]:.0f} %**" if ratio and ratio in t else
                   f"{100 * r['scenarios_per_s'] / (nat['scenarios_per_s_1_thread'] if key != 'dask_fmpy_2' else nat['scenarios_per_s']):.0f} %"
                   if nat else "-")
            rows.append([name, tol, us(r["us_per_scenario"]), per_s(r["scenarios_per_s"]), rel])
    L.append(bs.markdown_table(["sweep of the same scenarios", "tolerance", "us per scenario (wall / scenarios)",
                                "scenarios/s", "per core vs native"], rows))
    eq = "; ".join(f"{tol}: {'yes' if t['dask_native_equals_fmpy'] else 'NO'}"
                   + (f" (fmpy backend: {'yes' if t['dask_fmpy_equals_fmpy'] else 'NO'})"
                      if "dask_fmpy_equals_fmpy" in t else "") for tol, t in tols.items())
    L.append(f"\nThe native backend's result table equals the direct fmpy loop's, row for row and bit for bit "
             f"(every column but the error text, empty here): {eq}; {first['ok']} of {d['scenarios']} "
             "scenarios ok. (tests/test_batch_runner.py checks the same on 10^4 random scenarios over every "
             "spring and friction model, base masses, end stops and pulses.)")
    if "direct_fmpy" in first and first.get("native"):
        nat = first["native"]
        L.append(f" The fmpy path costs {first['direct_fmpy']['us_per_scenario'] - nat['us_per_scenario_1_thread']:,.0f} "
                 f"us per scenario more than the native {nat['us_per_scenario_1_thread']:.1f} us (ctypes calls and "
                 "Python objects per scenario); the batch runner pays them once per partition.")
    L.append("\n")
    mc = d.get("montecarlo")
    if mc:
        w2, w1, tenth = mc["workers_2"], mc["workers_1"], mc["tenth"]
        L.append("\n### Monte Carlo (`qzs montecarlo`)\n\n")
        L.append(f"{mc['samples']:,} samples of the paper's design with " + ", ".join(f"`{t}`" for t in
                                                                                      mc["distributions"])
                 + f" (the README recipe's tolerances), tolerance {w2['tolerance']:g}, on the native backend: "
                 f"sampling, the sweep and the quantiles take **{w2['wall_s']:.1f} s on 2 workers**, "
                 f"{w1['wall_s']:.1f} s on 1: {mc['scaling_1_to_2']:.2f}x from the second worker "
                 f"({mc['samples'] / w2['wall_s']:,.0f} and {mc['samples'] / w1['wall_s']:,.0f} samples/s; the "
                 f"cluster is up, as above). {w2['ok']:,} runs ok, {w2['failed']} failed; "
                 f"{100 * w2['invalid_share']:.1f} % left the valid range of the tanh fit (the paper's rebound "
                 "does, README \"Variables\").\n\n")
        L.append(f"Convergence of the quantiles: {tenth['samples']:,} samples (another seed, independent) against "
                 f"the {w2['samples']:,}, each with its distribution-free 95 % interval (order statistics).\n\n")
        rows = []
        for name in sorted(w2["metrics"], key=lambda k: ["a_body_peak", "x_max", "F_base_peak"].index(k)
                           if k in ("a_body_peak", "x_max", "F_base_peak") else 9):
            m = w2["metrics"][name]
            for qname, q in sorted(m["quantiles"].items(), key=lambda kv: float(kv[0][1:])):
                small = tenth["metrics"][name]["quantiles"][qname]
                diff = (small["value"] - q["value"]) / q["value"] if q["value"] else float("nan")
                inside = small["ci95"][0] <= q["value"] <= small["ci95"][1]
                rows.append([f"{name} ({m['unit']})", qname,
                             f"{small['value']:.5g} ({small['ci95'][0]:.5g} .. {small['ci95'][1]:.5g})",
                             f"{q['value']:.5g} ({q['ci95'][0]:.5g} .. {q['ci95'][1]:.5g})",
                             f"{100 * diff:+.3f} %", "yes" if inside else "no"])
        L.append(bs.markdown_table(["output", "quantile", f"{tenth['samples']:,} samples (95 % interval)",
                                    f"{w2['samples']:,} samples (95 % interval)", "difference",
                                    f"{w2['samples']:,} inside the {tenth['samples']:,}'s interval"], rows))
        L.append(f"\nShare out of the valid range: {100 * tenth['invalid_share']:.2f} % ({tenth['samples']:,}) "
                 f"against {100 * w2['invalid_share']:.2f} % ({w2['samples']:,}).\n")
    return "".join(L)


def conditions(r):
    """How loaded the machine was while bench_run_cli ran, in words: above a load of one
    process per core beside the benchmark's own two, the wall-clock rates are what a
    busy machine gave, and the CPU-time ratio is the one to read."""
    loads = ", ".join(f"{x:.1f}" for x in r["load_average_1min"])
    if max(r["load_average_1min"]) <= r["cores"] + 0.5:
        return (f"Conditions: a quiet {r['cores']}-core machine (1-minute load average {loads} at the "
                "rounds' starts, the benchmark's own processes). The CPU time of each side (the batch "
                "runner's process; the command and its worker processes) is beside the wall clock.\n\n")
    return (f"Conditions: {r['cores']} cores shared with other work (1-minute load average {loads} at "
            "the rounds' starts): the wall-clock rates are what the processes got of a busy machine. "
            "The CPU time of each side (the batch runner's process; the command and its worker "
            "processes) is what a row costs whatever the load, so the per-CPU-second ratio is the "
            "per-core ratio of an otherwise idle machine.\n\n")


def run_cli_section(r):
    """`qzs run` end to end from the command line (benches/bench_run_cli.py)."""
    n1, n2 = r["sizes"]
    L = [f"\n## `qzs run` end to end, from the command line (`benches/bench_run_cli.py`)\n\n"
         f"What a user types: `.venv/bin/qzs run SCENARIOS.csv --workers 2 --tolerance {r['tolerance']:g} "
         "--format csv|parquet`, a CSV of 2 s impact scenarios (the native sweep's grid, repeated), timed "
         "in a subprocess from its start to its exit (Python's start, reading the table, the cluster, the "
         "runs, the result file written piece by piece as the partitions finish, with pyarrow's writers), "
         "against `BatchRunner.run` on the same table in one process, one core. The marginal rate between "
         f"{n1:,} and {n2:,} rows leaves out what does not grow with the table (starting Python and the "
         f"cluster). {r['rounds']} interleaved rounds, medians. Every file's rows are BatchRunner.run's, bit "
         "for bit: " + ("yes, every one" if all(r["bit_for_bit"].values()) else
                        "NO: " + ", ".join(k for k, v in r["bit_for_bit"].items() if not v)) + ".\n\n"
         + conditions(r)]
    rows = []
    for k, label in (("native", "BatchRunner.run, 1 process"), ("csv", "qzs run, 2 workers, CSV"),
                     ("parquet", "qzs run, 2 workers, Parquet")):
        wall, cpu = r["wall_s"][k], r.get("cpu_s", {}).get(k, {})
        per_core = "1" if k == "native" else f"{r['per_core_vs_native'][k]:.2f}"
        per_cpu = "1" if k == "native" else (f"{r['per_cpu_s_vs_native'][k]:.2f}" if "per_cpu_s_vs_native" in r
                                             else "-")
        rows.append([label, f"{wall[str(n1)]:.1f}", f"{wall[str(n2)]:.1f}",
                     f"{r['marginal_scenarios_per_s'][k]:,.0f}", per_core,
                     f"{cpu.get(str(n1), float('nan')):.1f}", f"{cpu.get(str(n2), float('nan')):.1f}",
                     f"{r.get('marginal_scenarios_per_cpu_s', {}).get(k, float('nan')):,.0f}", per_cpu])
    L.append(bs.markdown_table(["", f"wall {n1:,}, s", f"wall {n2:,}, s", "marginal, scenarios/s",
                                "per core vs native", f"CPU {n1:,}, s", f"CPU {n2:,}, s",
                                "marginal, scenarios per CPU-s", "per CPU-s vs native"], rows))
    spread = {k: max((max(t) - min(t)) / min(t) for t in v.values()) for k, v in r["all_wall_s"].items()}
    L.append("\nThe target is 0.7 of native per core for the command a user types. Each marginal figure is "
             "the difference of two medians of a few rounds, and the rounds of one "
             "measurement differ by up to " + ", ".join(f"{100 * x:.0f} % ({k})" for k, x in spread.items())
             + " in wall time (every round's times are in target/report/bench/run_cli.json): the wall-clock "
             "ratios are that uncertain; the CPU-time ones less, since the others' load shows less in "
             "them.\n")
    return "".join(L) + "\n"


def energies_section(path):
    """The step controller across impact energies and both spring models (FMU only)."""
    import csv
    rows = list(csv.DictReader(path.open()))
    if not rows:
        return "", None
    acc = sum(int(r["accepted_steps"]) for r in rows)
    rej = sum(int(r["rejected_steps"]) for r in rows)
    tols = sorted({float(r["tolerance"]) for r in rows}, reverse=True)
    out = ["\n## Step control across impact energies (`examples/work_precision.rs`)\n\n",
           "The FMU's integrator (DOPRI5 above tolerance 1e-8, DOP853 at and below) on the 2 s impact "
           "at five impact energies (v_start = sqrt(2 E / m)), for both spring models (geometric: "
           "x0 = 0.05 m), against each scenario's own run at tolerance 1e-13. Both steppers use a PI "
           "controller (Gustafsson/Hairer, beta = 0.04) limited by Gustafsson's predictive controller "
           "(as in Hairer's RADAU5), cap the step after a restart at an event by the last accepted "
           "step, and let the very first step grow by up to 1e4 (CVODE's ETAMX1). Each cell: max "
           "error of x on the 1 ms grid; RHS evaluations; accepted / rejected steps.\n\n",
           f"Over all {len(rows)} runs: {acc} accepted and {rej} rejected steps "
           f"(**{100 * rej / max(acc, 1):.1f} % rejected**).\n"]
    for model in dict.fromkeys(r["model"] for r in rows):
        out.append(f"\n### {model}\n\n")
        table = []
        for energy in dict.fromkeys(r["energy_j"] for r in rows if r["model"] == model):
            cells = {float(r["tolerance"]): r for r in rows
                     if r["model"] == model and r["energy_j"] == energy}
            line = [f"{float(energy):.0f} J"]
            for t in tols:
                r = cells.get(t)
                line.append("-" if r is None else
                            f"{float(r['err_x_grid_m']):.1e}; {r['rhs_evaluations']}; "
                            f"{r['accepted_steps']} / {r['rejected_steps']}")
            table.append(line)
        out.append(bs.markdown_table(["energy"] + [f"tol {t:.0e}" for t in tols], table))
    return "".join(out), (acc, rej)


def callgrind_section(cg):
    rows = [[name, f"{cg[key]:,.0f}", what] for key, name, what in [
        ("c_api", "C API: default run", "as the criterion benchmark: instantiate .. free, 2000 "
         "fmi2DoStep + fmi2GetReal of 4 outputs"),
        ("rust_loop", "Rust: default run, 1 ms loop", "Simulation::advance_to every 1 ms + outputs()"),
        ("rust_solver", "Rust: solver only, 2 s", "one advance_to(2.0)")] if key in cg]
    return ("\n## Instruction counts (callgrind)\n\n"
            "Instructions per run (`valgrind --tool=callgrind` on `examples/fmu_native_loop.rs`, "
            "the difference of 5 runs and 1 run, / 4): unlike the times, they do not depend on the "
            "load of the machine.\n\n"
            + bs.markdown_table(["run", "instructions", "what"], rows))


def main():
    smoke = "--smoke" in sys.argv
    out = Path(sys.argv[sys.argv.index("--out") + 1]) if "--out" in sys.argv else bs.REPO_ROOT / "BENCHMARKS.md"
    est = criterion_estimates()
    ns = lambda bid: est.get(bid, {}).get("ns")  # noqa: E731
    machine = bs.read_json("machine.json") or {}
    stats = bs.read_json("solver_stats.json") or {}
    alloc = bs.read_json("fmu_c_api_alloc.json")
    valgrind = bs.read_json("valgrind_alloc.json")
    cmp = bs.read_json("compare_scipy.json")
    wp = bs.read_json("work_precision.json")
    sweep = bs.read_json("sweep.json")
    peers = bs.read_json("peers.json")
    dask = bs.read_json("sweep_dask.json")
    design = (bs.BENCH_DIR / "sweep_design.md")
    perf = (bs.BENCH_DIR / "perf_native_loop.txt")
    cg = bs.read_json("callgrind.json")
    wp_energies = bs.BENCH_DIR / "wp_energies.csv"
    energies_md, energies_counts = (energies_section(wp_energies) if wp_energies.exists()
                                    else ("", None))

    L = []
    w = L.append
    w("# Benchmarks\n\n")
    w("Cost per step and time to accuracy of the QzsIsolator FMU, side by side with what users would "
      "use instead (scipy's `solve_ivp`, fmpy, and in C: SUNDIALS CVODE as a Modelica tool's FMU "
      "integrates, a fixed-step RK4 FMU), and the throughput of sweeps (native, and on Dask through the "
      "batch runner and through fmpy) and of a Monte Carlo study. "
      "Written by `scripts/bench` "
      "(`benches/bench_report.py`); re-run it to refresh every figure below.\n")
    if smoke:
        w("\n> **Smoke run** (`scripts/bench --smoke`): a few iterations only, the benchmark drivers "
          "built in the dev profile (unoptimised; the FMU library is the release one); the figures "
          "are not representative, the work-precision uses 3 tolerances, the sweep 200 scenarios.\n")
    w("\n## Machine\n\n")
    w(bs.markdown_table(["", ""], [
        ["CPU", machine.get("cpu", "?")], ["cores (nproc)", machine.get("nproc", "?")],
        ["rustc", machine.get("rustc", "?")], ["Python", cmp["python"] if cmp else "?"],
        ["date", machine.get("date", "?")], ["load during the run", machine.get("load", "?")]]))
    w("\nTimings on a shared 2-core machine are noisy when other processes run: criterion's "
      "figures below are its point estimates (slope of time against iterations); the example "
      "binaries report medians.\n")

    # --- targets ----------------------------------------------------------------
    one = stats.get("default_one_call", {})
    t_solver = ns("default run 2 s in one advance_to (solver only)")
    t_capi = ns("fmu_c_api/default run 2 s, 1 ms steps, GetReal x4, tol 1e-8")
    t_rust_loop = ns("default run 2 s, 1 ms communication steps")
    t_step10 = ns("fmu_c_api/one fmi2DoStep at 10 us steps")
    rows = []
    if cmp:
        ratio = cmp["ratio_scipy_over_native"]
        rows.append(["default experiment >= 1000x faster than scipy (DOP853, same tolerance), results agreeing",
                     f"{ratio:,.0f}x (scipy {cmp['scipy']['per_run_s_median'] * 1e3:.2f} ms, FMU native loop "
                     f"{cmp['native']['per_run_s_median'] * 1e6:.0f} us); results "
                     f"{'agree' if cmp['agreed'] else 'DO NOT agree'}",
                     met(ratio >= 1000 and cmp["agreed"])])
    if t_capi is not None:
        native = f", native loop median {cmp['native']['per_run_s_median'] * 1e6:.0f} us" if cmp else ""
        cg_txt = f"; {cg['c_api']:,.0f} instructions per run (callgrind)" if cg and "c_api" in cg else ""
        rows.append(["default C-API run (2000 fmi2DoStep of 1 ms + fmi2GetReal of 4 outputs) within 1.5x "
                     "of its floor: about 55 us on a quiet machine",
                     f"{fmt_time(t_capi)} (criterion){native}{cg_txt}", met(t_capi <= 55e3)])
    if t_solver is not None:
        cg_txt = (f"; {cg['rust_solver']:,.0f} instructions (callgrind)"
                  if cg and "rust_solver" in cg else "")
        rows.append(["solver-only default run (one advance_to(2.0)) <= 15 us",
                     f"{fmt_time(t_solver)}{cg_txt}", met(t_solver <= 15e3)])
    if one:
        share = one["rejected_steps"] / max(one["accepted_steps"], 1)
        txt = (f"default run: {one['rejected_steps']} rejected / {one['accepted_steps']} accepted "
               f"({100 * share:.1f} %)")
        ok = share < 0.1
        if energies_counts:
            acc, rej = energies_counts
            txt += f"; 2 spring models x 5 energies x 7 tolerances: {rej} / {acc} ({100 * rej / acc:.1f} %)"
            ok = ok and rej < 0.1 * acc
        rows.append(["rejected steps < 10 % of accepted, controller not tuned to one problem", txt, met(ok)])
    alloc_ok = alloc is not None and alloc["allocations"] == 0
    vg_ok = valgrind is None or valgrind.get("extra_allocs_per_step", 1) == 0
    if t_step10 is not None:
        vg = (f"; valgrind on the release .so: {valgrind['allocs_small']} allocations for "
              f"{valgrind['steps_small']} calls, {valgrind['allocs_large']} for {valgrind['steps_large']} "
              "(both past the run's one warning, whose copy the host's logger mallocs)"
              if valgrind else "")
        rows.append(["< 200 ns per fmi2DoStep at 10 us steps, no allocation in fmi2DoStep",
                     f"{fmt_time(t_step10)}; allocations in {alloc['do_step_calls'] if alloc else '?'} calls "
                     f"(in-process, counting allocator): {alloc['allocations'] if alloc else '?'}{vg}",
                     met(t_step10 < 200 and alloc_ok and vg_ok)])
    if sweep:
        rows.append(["sweep >= 20 000 scenarios/s on 2 cores, tolerance 1e-6",
                     f"{sweep['scenarios_per_s']:,.0f} scenarios/s ({sweep['scenarios']} scenarios, "
                     f"{sweep['threads']} threads; 1 thread: {sweep['scenarios_per_s_1_thread']:,.0f}/s)",
                     met(sweep["scenarios_per_s"] >= 20000)])
    if dask and "tolerances" in dask:
        ratios = [(tol, k, t[f"per_core_ratio_{k}"]) for tol, t in dask["tolerances"].items() for k in (1, 2)
                  if f"per_core_ratio_{k}" in t]
        longer = [(tol, t["per_core_ratio_2_x4"]) for tol, t in dask["tolerances"].items() if "per_core_ratio_2_x4" in t]
        if ratios:
            rows.append(["Dask path (native backend): per-core throughput >= 70 % of the native C-API sweep's, "
                         "on 1 and 2 workers, at tolerance 1e-6 and 1e-8 (10000 scenarios)",
                         "; ".join(f"{tol}, {k} worker{'s' if k > 1 else ''}: {100 * r:.0f} %"
                                   for tol, k, r in ratios)
                         + (" (4 x 10000 scenarios on 2 workers: " + ", ".join(f"{tol} {100 * r:.0f} %" for tol, r in longer)
                            + ")" if longer else ""),
                         met(all(r >= 0.7 for _, _, r in ratios))])
        mc = dask.get("montecarlo")
        if mc and mc["samples"] >= 1_000_000:
            rows.append(["10^6-sample Monte Carlo on this 2-core machine in under 60 s",
                         f"{mc['workers_2']['wall_s']:.1f} s on 2 workers, {mc['workers_1']['wall_s']:.1f} s on 1 "
                         f"({mc['scaling_1_to_2']:.2f}x)", met(mc["workers_2"]["wall_s"] < 60)])
    wp_lines = []
    if wp:
        for model, levels in wp["equal_error"].items():
            r_rk = [d["nfev"]["FMU"] / d["nfev"]["RK45"] for d in levels.values() if d["nfev"]["RK45"]]
            r_dp = {lv: d["nfev"]["FMU"] / d["nfev"]["DOP853"] for lv, d in levels.items()
                    if d["nfev"]["DOP853"]}
            dp_ok = [lv for lv, r in r_dp.items() if r <= 1.0]
            dp_bad = [lv for lv, r in r_dp.items() if r > 1.0]
            wp_lines.append((model, r_rk, r_dp, dp_ok, dp_bad))
            rk_ok = all(r <= 1.0 for r in r_rk)
            txt = (f"{model}: FMU/RK45 {min(r_rk):.2f}..{max(r_rk):.2f}; FMU/DOP853 "
                   f"{min(r_dp.values()):.2f}..{max(r_dp.values()):.2f} "
                   f"(<= 1 at errors {', '.join(dp_ok) or 'none'} m)")
            rows.append([f"work-precision, {model} spring: no more RHS evaluations than scipy at equal error",
                         txt, f"vs RK45 {met(rk_ok)}" + ("" if rk_ok else f" (by up to {100 * (max(r_rk) - 1):.0f} %)")
                         + f", vs DOP853 {met(not dp_bad)}"])
    w("\n## Targets\n\n")
    w(bs.markdown_table(["target", "measured", ""], rows))
    w("\nFMU/RK45 and FMU/DOP853 are the ratios of RHS evaluations at equal error (max error of x on "
      "the 1 ms grid), over the error levels of the work-precision table; below 1 the FMU needs fewer.\n")

    # --- cost per step -------------------------------------------------------------
    w("\n## Cost per step (criterion, `cargo bench --bench simulation --bench fmu_c_api`)\n\n")
    rows = [[name, fmt_time(ns(bid)),
             f"{fmt_time(est[bid]['lo'])} .. {fmt_time(est[bid]['hi'])}" if bid in est else "", what]
            for bid, name, what in BENCHES]
    w(bs.markdown_table(["benchmark", "time", "95 % interval", "what"], rows))
    if one:
        loop = stats.get("default_1ms_loop", {})
        loop_txt = (f"; the 1 ms loop {loop['rhs_evaluations']}, as it reads the dense output inside "
                    f"nearly every step" if loop else "")
        w(f"\nSolver counters of the default run (tolerance 1e-8; the steps are the same whatever the "
          f"communication step: the integrator steps on its own grid): {one['accepted_steps']} accepted + "
          f"{one['rejected_steps']} rejected steps, {one['events']} events, {one['rhs_evaluations']} RHS "
          f"evaluations in one advance_to(2.0) (**{one['rhs_per_simulated_s']:.0f} per simulated "
          f"second**){loop_txt}. DOP853's 7th-order dense output costs 3 evaluations per step and is "
          f"completed only for a step whose inside is read (a communication point, an event, an "
          f"extreme of a_body); the results are the same to the last bit.")
        if t_solver:
            w(f" Time per accepted step, events and restarts included: **{fmt_time(t_solver / one['accepted_steps'])}** "
              f"(solver-only run / accepted steps); per RHS evaluation, all overhead included: "
              f"{fmt_time(t_solver / one['rhs_evaluations'])}.")
        w("\n")
    if t_capi and t_solver:
        w(f"\nPer 1 ms communication step of the C-API run, beyond the solver: "
          f"{fmt_time((t_capi - t_solver) / 2000)} (fmi2DoStep with its checks + fmi2GetReal of 4 outputs); "
          f"the Rust-level loop spends {fmt_time((t_rust_loop - t_solver) / 2000) if t_rust_loop else 'n/a'} "
          f"(advance_to + outputs()).\n")

    if cg:
        w(callgrind_section(cg))

    # --- side by side ----------------------------------------------------------------
    if cmp:
        w("\n## Side by side: the default experiment (`benches/compare_scipy.py`)\n\n")
        w("The same equations written as an engineer would in Python: `solve_ivp(method='DOP853')`, an "
          "event function for the stops, restarted at each stop (flip the friction direction or hold "
          "the body), output on the 1 ms grid through `t_eval`, rtol 1e-8 and the FMU's absolute "
          "tolerances; against the FMU from a native loop (`examples/fmu_native_loop.rs`, its own "
          "timing, run as a subprocess) and from `fmpy.simulate_fmu`.\n\n")
        w((bs.BENCH_DIR / "compare_scipy.md").read_text())
        w(f"\nRatios: scipy / FMU native loop **{cmp['ratio_scipy_over_native']:,.0f}x**; "
          f"fmpy.simulate_fmu on the .fmu / native loop {cmp['ratio_fmpy_file_over_native']:,.0f}x; "
          f"scipy / fmpy on the extracted FMU {cmp['ratio_scipy_over_fmpy_extracted']:.2f}x. "
          f"The FMU needs {one.get('rhs_evaluations', '?')} RHS evaluations where the script needs "
          f"{cmp['scipy']['nfev']}, and is {cmp['error_vs_reference']['scipy']['x_grid'] / max(cmp['error_vs_reference']['fmu']['x_grid'], 1e-300):.1f}x "
          f"more accurate on the grid at the same tolerance.\n")

    # --- peers ---------------------------------------------------------------------
    if peers:
        w(peers_section(peers))

    # --- work-precision ----------------------------------------------------------
    if wp:
        w("\n## Work-precision (`examples/work_precision.rs` + `benches/work_precision.py`)\n\n")
        w("The 2 s impact, tanh spring (defaults) and geometric spring (x0 = 0.05 m, ends stuck), "
          f"{len(wp['tolerances'])} tolerances from {max(wp['tolerances']):.0e} to {min(wp['tolerances']):.0e}; "
          "error against a reference run "
          "of the FMU's integrator at 1e-13 (checked against scipy DOP853 at 1e-13 below). The FMU "
          "integrates with DOPRI5 above tolerance 1e-8 and DOP853 at and below, and restarts only at events; scipy's DOP853 and RK45 are restarted at the same events (stops and "
          "friction kinks) with the same segment-wise right-hand side; 'DOP853 stops only' is the plain "
          "script's way (kinks inside the right-hand side). Times: the FMU's Rust loop vs Python.\n\n")
        w((bs.BENCH_DIR / "work_precision.md").read_text())
        w("\nPlots (not committed; `scripts/bench` writes them): "
          "[`target/report/bench/wp_error_vs_rhs.png`](target/report/bench/wp_error_vs_rhs.png), "
          "max error of x(t) against RHS evaluations per run, log-log, one panel per spring model, a "
          "line per method; "
          "[`target/report/bench/wp_error_vs_time.png`](target/report/bench/wp_error_vs_time.png), the "
          "same against the time per run (the FMU's lines sit two decades left of scipy's: Rust vs "
          "Python, not the method).\n")

    w(energies_md)

    # --- sweep ---------------------------------------------------------------------
    if sweep:
        w("\n## Sweep throughput (`examples/sweep.rs`)\n\n")
        w(f"{sweep['scenarios']} impact scenarios (energy 500..5000 J x b0 1500..5300 N x x_star "
          f"0.1..0.575 m), each fmi2Reset, 3 fmi2SetReal, setup (tolerance {sweep['tolerance']:.0e}), "
          f"initialize, one fmi2DoStep of {sweep['duration_s']} s and the running extremes read back, "
          f"through the C API of the release library, one instance per thread: **"
          f"{sweep['scenarios_per_s']:,.0f} scenarios/s** on {sweep['threads']} threads "
          f"({sweep['wall_s'] * 1e3:.0f} ms wall), {sweep['scenarios_per_s_1_thread']:,.0f}/s on 1 "
          f"({sweep['us_per_scenario_1_thread']:.1f} us per scenario). Results: "
          "`target/report/bench/sweep.csv`.\n\n")
        w("Design chart (not committed): "
          "[`target/report/bench/sweep_design.png`](target/report/bench/sweep_design.png): for x_star "
          "nearest 0.35 m and six b0 values, the lower stop x_max (stroke), the final rebound x_min "
          "and the peak dynamic force on the base m*a_body_peak against the impact energy. More "
          "friction shortens the stroke and the rebound. With little friction the body rebounds "
          "past x ~ -0.1 m, where the tanh fit's force falls steeply (R(-0.24 m) ~ -27 kN), so the "
          "force peak comes from the rebound and grows with the energy. Once b0/2 exceeds the "
          "spring's plateau net force h - a - m*g = 1795 N (b0 > ~3590 N) the body stays stuck at "
          "the lower stop after any impact that passes x_star (x_min = 0, the start; force peak "
          "from the stroke, ~3.5-4.5 kN).\n\n")
        if design.exists():
            w(design.read_text())

    # --- sweeps on Dask ------------------------------------------------------------------
    if dask:
        w(dask_section(dask, sweep))
    run_cli = bs.read_json("run_cli.json")
    if run_cli:
        w(run_cli_section(run_cli))

    # --- limits ------------------------------------------------------------------------
    signal_md = bs.BENCH_DIR / "signal.md"
    if signal_md.exists():
        w(signal_md.read_text())
    w("\n## What limits the missed targets\n\n")
    if dask and "tolerances" in dask:
        missed = [(tol, k, t) for tol, t in dask["tolerances"].items() for k in (1, 2)
                  if t.get(f"per_core_ratio_{k}", 1.0) < 0.7]
        if missed:
            parts = []
            for tol, k, t in missed:
                nat = t["native"]
                nat_us = nat["us_per_scenario_1_thread"] if k == 1 else 1e6 * nat["wall_s"] / nat["scenarios"]
                parts.append(f"{tol} on {k} worker{'s' if k > 1 else ''}: {t[f'dask_native_{k}']['us_per_scenario']:.1f} "
                             f"us per scenario of wall time against the native sweep's {nat_us:.1f} "
                             f"({100 * t[f'per_core_ratio_{k}']:.0f} %)")
            longer = [f"{tol} {100 * t['per_core_ratio_2_x4']:.0f} %" for tol, t in dask["tolerances"].items()
                      if "per_core_ratio_2_x4" in t]
            mc = dask.get("montecarlo")
            w("**Dask path per core.** " + "; ".join(parts) + ". The batch runner's own loop costs the same "
              "as the native sweep's (both are the FMU's C API in a Rust loop: run in-process on 2 threads it "
              "matched the native sweep's 2-thread rate), so what is missing is per sweep, and weighs most where "
              f"the sweep is shortest: {dask['scenarios']} scenarios on 2 workers are a sweep of a few tenths of "
              "a second, of which submitting the tasks, the first and last tasks' ramp (one worker idles while "
              "the other finishes), assembling the table, Dask's own processes (the scheduler and the client "
              "share the two cores with the workers) and a slow start after an idle moment take a fixed part"
              + (" (in smoke mode, 200 rows: nothing is amortised)" if smoke else "")
              + ". The same table 4 times over reaches " + (", ".join(longer) if longer else "more")
              + " of the native 2-thread rate"
              + (f", and the {mc['samples']:,}-sample Monte Carlo, one long sweep, gains "
                 f"{mc['scaling_1_to_2']:.2f}x from its second worker" if mc else "")
              + ". On a shared machine the figures also carry whatever else ran meanwhile.\n\n")
    if cmp and t_solver and t_capi:
        s = cmp["scipy"]["per_run_s_median"]
        nat = cmp["native"]["per_run_s_median"]
        w(f"**1000x over scipy, 55 us, 15 us.** The scipy script takes {s * 1e3:.2f} ms for "
          f"{cmp['scipy']['nfev']} RHS evaluations ({s / cmp['scipy']['nfev'] * 1e6:.1f} us each, solver "
          f"overhead included): 1000x would need {s * 1e6 / 1000:.1f} us per FMU run, and the native loop "
          f"took {nat * 1e6:.0f} us in the same step. The solver alone (no output loop) takes "
          f"{fmt_time(t_solver)} for {one.get('rhs_evaluations', '?')} RHS evaluations, so even a free C "
          f"API would give at most {s / (t_solver * 1e-9):,.0f}x; the C-API run spends "
          f"{fmt_time((t_capi - t_solver) / 2000)} per communication step beyond the solver.")
        # The floor estimated for the C-API run (35-40 us, from an instruction profile)
        # against this scipy time: the largest ratio any FMU at that floor could show.
        w(f" At the floor estimated for the C-API run from an instruction profile (35-40 us), the "
          f"ratio would be {s / 40e-6:,.0f}x-{s / 35e-6:,.0f}x against this scipy time: 1000x would need "
          "the scipy script to take 35-40 ms (earlier runs measured 90-330x at about 130 us, so 12-43 "
          "ms: it varies that much with the machine's load), and the 1000x and 55 us goals cannot "
          "both be met against this run's figure.")
        lat = ns("one RHS evaluation, chained (latency)")
        thr = ns("one RHS evaluation (tanh spring, friction ramp)")
        if cg and {"c_api", "rust_solver"} <= cg.keys():
            per_step = (cg["c_api"] - cg["rust_solver"]) / 2000
            n_rhs = max(one.get("rhs_evaluations", 1), 1)
            w(f" In instructions: {cg['rust_solver']:,.0f} for the solver, {cg['rust_solver'] / n_rhs:.0f} per "
              "RHS evaluation with everything around it (the evaluation itself, R(x) through one libm "
              "`exp` of about 55 instructions and the friction law, is about 100 of them; the rest is "
              "DOP853's stage and error arithmetic, the step-size controller's three `pow`, the event "
              "and extremum sampling and the restarts at events), and "
              f"{per_step:,.0f} per communication step beyond the solver (the FMI wrappers' checks, the "
              "dense output at the target, one evaluation of the forces with its `exp` for a_body and "
              "F_base).")
            w(f" The solver-only run executes {cg['rust_solver'] / t_solver:.1f} instructions per ns, "
              "yet it is bound by its chain of dependent work more than by their number: skipping the "
              "dense outputs nobody reads (about 100 RHS evaluations and a fifth of its instructions) "
              "made it only a few per cent faster, as those stages ran beside the critical path. That "
              "path is each step's 12 stages one after another (each stage point needs the last "
              "stage's acceleration")
            if lat and thr:
                attempts = one.get("accepted_steps", 0) + one.get("rejected_steps", 0)
                w(f"; a chained RHS evaluation takes {fmt_time(lat)} against {fmt_time(thr)} when "
                  f"evaluations overlap, and {attempts} step attempts of 12 such stages are "
                  f"{fmt_time(12 * attempts * lat)} of the run")
            w("), then the error estimate and the controller's `pow`, which the next step's size, "
              "and so all its stages, wait for. 15 us would need that path about halved: with the "
              "results kept bit-identical (so every accuracy table unchanged) there is no such cut "
              "left; a faster `exp` or controller changes the last bits of every result, and a method "
              "with fewer stages per step (Runge-Kutta-Nystrom for x'' = f(x), where the damper is "
              "off) would be a new integrator.")
        w(f" Against the goals: the solver-only run is {t_solver / 15e3:.1f}x the 15 us goal and the "
          f"C-API run {t_capi / 55e3:.1f}x the 55 us goal (criterion) or {nat * 1e6 / 55:.1f}x (native "
          "loop median).")
        if perf.exists() and not smoke:
            w(" `perf record` of the native loop (self time, top symbols):\n\n```\n" + perf.read_text().rstrip()
              + "\n```\n")
        w("\n")
    if wp_lines:
        for model, r_rk, r_dp, dp_ok, dp_bad in wp_lines:
            if max(r_rk) > 1.0:
                w(f"\n**Work-precision vs RK45, {model}:** FMU/RK45 = {min(r_rk):.2f}..{max(r_rk):.2f} over "
                  "the error levels. RK45 is the same Dormand-Prince 5(4) pair with the same 4th-order "
                  "dense output, so equal cost is what to expect; the ratio scatters both ways with "
                  "where the step sequences fall relative to the events and the output grid (the "
                  "error of either method is not monotone in the tolerance, see the per-tolerance "
                  "table), and the equal-error interpolation between half-decade tolerances adds to "
                  "it. The FMU is ahead at most levels and behind by at most "
                  f"{100 * (max(r_rk) - 1):.0f} %; the differences in the codes (the FMU's PI "
                  "step-size controller against scipy's I controller, and the FMU keeping the last "
                  "step size at a restart where scipy re-selects one) give neither a consistent "
                  "advantage in these runs.\n")
            if dp_bad:
                w(f"\n**Work-precision vs DOP853, {model}:** the FMU needs up to {max(r_dp.values()):.1f}x "
                  f"the RHS evaluations of DOP853 at errors {', '.join(dp_bad)} m (fewer or equal at "
                  f"{', '.join(dp_ok) or 'none'}). DOP853 is an 8th-order method (7th-order dense output): "
                  "its step count grows like tol^(-1/8), DOPRI5's like tol^(-1/5). The FMU switches to "
                  "DOP853 below tolerance 1e-8; where it still needs more, that is the crossover "
                  "region and the scatter of the step-size sequences."
                  + (f" At an error of 1e-8 m (what the default tolerance 1e-8 gives) the ratio is "
                     f"{r_dp['1e-08']:.2f}." if "1e-08" in r_dp else "") + "\n")
    w("\n## Reproduce\n\n```\nscripts/bench          # everything, rewrites BENCHMARKS.md (about 6 min)\n"
      "scripts/bench --smoke  # a few iterations of everything (< 2 min; CI), writes\n"
      "                       # target/report/bench/BENCHMARKS.smoke.md\n```\n\n"
      "Benchmark code: `benches/fmu_c_api.rs`, `benches/simulation.rs`, `examples/fmu_native_loop.rs`, "
      "`examples/work_precision.rs`, `examples/sweep.rs` (with `examples/support/fmi_api.rs`), "
      "`benches/compare_scipy.py`, `benches/work_precision.py`, `benches/sweep_plot.py`, "
      "`benches/peers/` (the C peers) with `benches/bench_peers.py`, `benches/bench_dask.py` "
      "(with `qzs/sweep.py`, `qzs/batch.py` and the batch runner `batch/`), "
      "`benches/bench_scipy.py`, `benches/bench_report.py`.\n")
    out.write_text("".join(L))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
