"""Timing of an input signal through the isolator: the batch runner's run_signal
(one call, native) against a Python loop of fmpy's FMU2Slave making the same calls
(setReal, getReal, getBoolean, setRealInputDerivatives, doStep per sample).

    .venv/bin/python benches/bench_signal.py [--seconds 600] [--fmpy-seconds 20] [--repeat 11]
        [--designs 100] [--design-seconds 60] [--markdown PATH]

The signal is a seeded Gaussian white floor acceleration at 1 kHz (5 m/s2 RMS), the
traces a_body, x and stuck recorded at every sample; each friction model of the FMU
(0 none, 1 constant, 2 variable) with its default parameters, starting at rest in the
static equilibrium, at the FMU's default tolerance. Times are seconds of the call alone (perf_counter for the wall clock and
process_time for this process's CPU time, around run_signal, or around the fmpy loop
after instantiation), the median of --repeat runs; on a shared machine the CPU time
is the figure to compare (the wall clock counts the waits for a core); the FMU is extracted and the library loaded before the clock starts. The fmpy
loop runs a --fmpy-seconds stretch of the same signal (its cost is linear in the
length), reported per 600 s of signal as well. Last, a design study: --designs rows
under one --design-seconds signal, on one thread and on two. --markdown writes the
section "Input signals through the batch runner" of BENCHMARKS.md (scripts/bench
passes target/report/bench/signal.md, which benches/bench_report.py includes).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from qzs import batch as qb  # noqa: E402
from qzs import fmu as H  # noqa: E402


def fmpy_loop(fmu, md, unzip, params, signal, dt):
    from fmpy.fmi2 import FMU2Slave

    v = {x.name: x for x in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate()
    a_vr = [v["a_base"].valueReference]
    reals = [v["a_body"].valueReference, v["x"].valueReference]
    bools = [v["stuck"].valueReference]
    n = len(signal)
    out = np.empty((3, n))
    t0, c0 = time.perf_counter(), time.process_time()
    for name, value in params.items():
        kind = v[name].type
        if kind == "Real":
            slave.setReal([v[name].valueReference], [float(value)])
        elif kind == "Integer":
            slave.setInteger([v[name].valueReference], [int(value)])
        else:
            slave.setBoolean([v[name].valueReference], [bool(value)])
    slave.setReal(a_vr, [float(signal[0])])
    slave.setupExperiment(startTime=0.0, stopTime=(n - 1) * dt)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    one = [1]
    for k in range(n):
        if k > 0:
            slave.setReal(a_vr, [float(signal[k])])
        out[0:2, k] = slave.getReal(reals)
        out[2, k] = slave.getBoolean(bools)[0]
        if k + 1 < n:
            slave.setRealInputDerivatives(a_vr, one, [(signal[k + 1] - signal[k]) / dt])
            slave.doStep(k * dt, (k + 1) * dt - k * dt)
    elapsed = (time.perf_counter() - t0, time.process_time() - c0)
    slave.terminate()
    slave.freeInstance()
    return elapsed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--fmpy-seconds", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=11,
                    help="native runs per friction model (the median, and the range, are reported)")
    ap.add_argument("--designs", type=int, default=100, help="rows of the design study (0: none)")
    ap.add_argument("--design-seconds", type=float, default=60.0)
    ap.add_argument("--fmu", default=None)
    ap.add_argument("--markdown", default=None, help="write the BENCHMARKS.md section here")
    args = ap.parse_args()
    import fmpy

    fmu = args.fmu or str(H.require_fmu())
    runner = qb.BatchRunner(fmu)
    md = fmpy.read_model_description(fmu)
    unzip = fmpy.extract(fmu)
    dt = 1e-3
    n = int(round(args.seconds / dt)) + 1
    signal = 5.0 * np.random.default_rng(2631).standard_normal(n)
    n_fmpy = int(round(args.fmpy_seconds / dt)) + 1
    print(f"{args.seconds:g} s of a 1 kHz signal ({n} samples), traces a_body, x, stuck; median of {args.repeat}")
    rows = []
    for fm in (0, 1, 2):
        params = dict(friction_model=fm, start_in_equilibrium=True, v_start=0.0)
        wall, cpu = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            run = runner.run_signal(pd.DataFrame([params]), signal, dt)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            assert run.ok.all(), run.errors
        stuck = run.traces["stuck"][0]
        native, native_cpu = statistics.median(wall), statistics.median(cpu)
        line = (f"friction_model={fm}: native {native:.3f} s wall, {native_cpu:.3f} s CPU "
                f"({native_cpu / (n - 1) * 1e9:.0f} ns CPU per sample; stuck {stuck.mean():.3f} of the time, "
                f"{np.count_nonzero(np.diff(stuck))} stick/slip switches)")
        row = [str(fm), f"{native:.2f}", f"{native_cpu:.2f}", f"{min(cpu):.2f}-{max(cpu):.2f}",
               f"{native_cpu / (n - 1) * 1e9:,.0f}",
               f"{stuck.mean():.3f}", f"{np.count_nonzero(np.diff(stuck)):,}"]
        if args.fmpy_seconds > 0:
            runs = [fmpy_loop(fmu, md, unzip, params, signal[:n_fmpy], dt) for _ in range(max(1, args.repeat // 2))]
            fw, fc = statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)
            scale = (n - 1) / (n_fmpy - 1)
            line += (f"; fmpy loop {fw:.2f} s wall, {fc:.2f} s CPU for {args.fmpy_seconds:g} s, i.e. "
                     f"{fc * scale:.1f} s CPU per {args.seconds:g} s ({fc * scale / native_cpu:.0f}x)")
            row += [f"{fc / (n_fmpy - 1) * 1e9:,.0f}", f"{fc * scale:.1f}", f"{fc * scale / native_cpu:.0f}x"]
        rows.append(row)
        print(line, flush=True)
    study = design_study(runner, args.designs, args.design_seconds, dt) if args.designs > 0 else None
    if args.markdown:
        Path(args.markdown).write_text(markdown(args, rows, study))


def markdown(args, rows, study):
    """The BENCHMARKS.md section of this run."""
    import os

    head = ["friction_model", "native wall s", "native CPU s", "native CPU s, all runs", "ns CPU / sample",
            "stuck share", "stick/slip switches"]
    if args.fmpy_seconds > 0:
        head += ["fmpy ns CPU / sample", f"fmpy CPU s per {args.seconds:g} s", "fmpy / native"]
    L = ["\n## Input signals through the batch runner (`benches/bench_signal.py`)\n\n",
         f"{args.seconds:g} s of a seeded Gaussian white floor acceleration sampled at 1 kHz (5 m/s2 RMS) "
         "through `qzs.batch.BatchRunner.run_signal` (one call of the batch library: per sample fmi2SetReal of "
         "a_base, fmi2GetReal of a_body and x, fmi2GetBoolean of stuck, fmi2SetRealInputDerivatives of the slope "
         "to the next sample, one fmi2DoStep of 1 ms), the paper's isolator with each friction model, at rest in "
         "the static equilibrium at the start, the FMU's default tolerance; beside it a Python loop of fmpy's "
         f"FMU2Slave making the same calls over the first {args.fmpy_seconds:g} s of the signal (its cost grows "
         "linearly with the length; scaled to the whole signal). Seconds of the call alone (the FMU extracted "
         f"and the library loaded before), the median of {args.repeat} runs (and the range over them): wall clock "
         "(`perf_counter`) and this process's CPU time (`process_time`); on a shared machine the CPU time is the "
         "figure to compare, and its range shows how much the machine's speed varied between runs. "
         f"Load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}.\n\n",
         "| " + " | ".join(head) + " |\n", "|" + "---|" * len(head) + "\n"]
    L += ["| " + " | ".join(r) + " |\n" for r in rows]
    if study:
        L.append(f"\nA design study: {study['designs']} designs (variable friction, b0 and x_star drawn) under one "
                 f"{study['seconds']:g} s signal at 1 kHz (1 m/s2 RMS): one call on one thread {study['w1']:.2f} s "
                 f"wall, {study['c1']:.2f} s CPU; two calls of half the rows on two threads {study['w2']:.2f} s wall, "
                 f"{study['c2']:.2f} s CPU (the same traces bit for bit: {study['same']}).\n")
    names = {"0": "no friction", "1": "constant friction", "2": "variable friction"}
    if rows and args.seconds == 600:
        # The target holds for the isolator whatever its friction (constant friction
        # included, with its stick-slip events): each model is judged on its own.
        verdicts = [f"{names.get(r[0], r[0])} {float(r[2]):.2f} s, **{'met' if float(r[2]) < 0.5 else 'missed'}**"
                    for r in rows]
        L.append("\n**Targets.** 600 s of a 1 kHz random input in under 0.5 s of CPU time on one core, for "
                 "each friction model: " + ", ".join(verdicts))
        if study and study["designs"] == 100 and study["seconds"] == 60:
            L.append(f"; a Pareto study of 100 designs with a 60 s record each in under 20 s on 2 cores: "
                     f"{study['c2']:.1f} s of CPU time over both threads, i.e. about {study['c2'] / 2:.1f} s on "
                     f"two free cores, **{'met' if study['c2'] / 2 < 20 else 'missed'}** (the wall clock above "
                     "counts the waits of a shared machine)")
        L.append(".\n")
    L.append(PROFILE)
    return "".join(L)


# An instruction profile of the signal path (not re-measured by this script; taken
# with callgrind on the FMU of the last change to the signal path).
PROFILE = """
**Where the time goes.** `valgrind --tool=callgrind .venv/bin/python` on 2 s of the same
kind of signal (at rest in the equilibrium at the start, 2000 samples, the FMU's release
binary built with `cargo build --release --lib`), instructions per sample in
`qzs_batch_run` (instantiation left out), on main's FMU of 2026-12-25: 6,369 without
friction (friction_model 0), 4,627 with constant friction (1), 7,013 with variable
friction (2); before this FMU 10,030, 6,680 and 11,660 (and before the pending inputs'
view 19,320, 15,740 and 20,280). Without friction: `fmi2DoStep` 4,350, of which the
integrator's step 2,920 (6 evaluations of the forces with their `exp`, the stages'
arithmetic and DOPRI5's dense output coefficients, the events' and extremes'
sampling), taking the new inputs and restarting 370, the hold at the step's end 490;
`fmi2SetReal` 855 (with the one evaluation of the forces that checks the new value,
which the outputs, the restart and its right limit then use), `fmi2SetRealInputDerivatives`
645, `fmi2GetReal` 140, `fmi2GetBoolean` 130, the batch runner's own loop 140. Eight
evaluations of the forces per sample in all (before: 21): the step's 6, its end point,
and the check of the sample's value.

What changed, in the order it saved: (1) a step with interpolated inputs ends at the
communication point, where the master's slope ends: before, it ran past it with the
slope that ended there, the state at the point came from DOP853's dense output (3 more
evaluations), the rest of the step was dropped at the hold, and some steps were
rejected as their proposals overshot; (2) a segment that one step covers up to such a
limit is taken by DOPRI5, 6 evaluations to DOP853's 12 (`solver::Integrator::step_until`;
held inputs, the paper's runs, keep the tolerance's method and their results bit for
bit); (3) one evaluation of the forces per point where several were made: the check of
a value is the restart that will take it, prepared once (`Simulation::prepare_restart`)
and kept for its derivative, the outputs and the restart itself; the hold is not checked; the left limit at a step's end already noted is not evaluated
again; a restart is prepared before anything changes, so nothing is copied to undo it,
and the pending view is read in place.
Steps (1) and (2) change interpolated runs in their last digits and make them converge
with the tolerance: 10 s of this signal without friction at 1e-8 against 1e-12, a_body
within 8.5e-10 m/s2 (before 2.6e-6; tests/interpolation.rs). A sine through 1, 10 and
50 ms communication steps (`fmi2SetRealInputDerivatives`, 10 s) needs 56 %, 21 % and
9 % fewer evaluations than before at 1e-8, with errors in x at its end 5 to 90 times
smaller (against the run at 1e-10), with and without friction.
"""


def design_study(runner, n_designs, seconds, dt):
    """n_designs rows (b0 and x_star varied, variable friction) under one shared
    signal of `seconds`, as two run_signal calls of half the rows on two threads (the
    library releases the GIL: ctypes), and as one call on one thread."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(5)
    n = int(round(seconds / dt)) + 1
    signal = 1.0 * rng.standard_normal(n)
    table = pd.DataFrame(dict(friction_model=2, start_in_equilibrium=True, v_start=0.0,
                              b0=rng.uniform(1500.0, 5000.0, n_designs), x_star=rng.uniform(0.1, 0.5, n_designs)))
    t0, c0 = time.perf_counter(), time.process_time()
    one = runner.run_signal(table, signal, dt)
    w1, c1 = time.perf_counter() - t0, time.process_time() - c0
    halves = [table.iloc[: n_designs // 2], table.iloc[n_designs // 2:]]
    t0, c0 = time.perf_counter(), time.process_time()
    with ThreadPoolExecutor(2) as pool:
        runs = list(pool.map(lambda t: runner.run_signal(t, signal, dt), halves))
    w2, c2 = time.perf_counter() - t0, time.process_time() - c0
    assert one.ok.all() and all(r.ok.all() for r in runs)
    same = np.array_equal(np.vstack([r.traces["a_body"] for r in runs]), one.traces["a_body"])
    print(f"design study: {n_designs} designs x {seconds:g} s at 1 kHz: one thread {w1:.2f} s wall, {c1:.2f} s CPU; "
          f"two threads {w2:.2f} s wall, {c2:.2f} s CPU (same traces: {same})", flush=True)
    return dict(designs=n_designs, seconds=seconds, w1=w1, c1=c1, w2=w2, c2=c2, same=same)


if __name__ == "__main__":
    main()
