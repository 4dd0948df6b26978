"""Timing of an input signal through the isolator: the batch runner's run_signal
(one call, native) against a Python loop of fmpy's FMU2Slave making the same calls
(setReal, getReal, getBoolean, setRealInputDerivatives, doStep per sample).

    .venv/bin/python examples/bench_signal.py [--seconds 600] [--fmpy-seconds 30] [--repeat 3]

The signal is a seeded Gaussian white floor acceleration at 1 kHz (5 m/s2 RMS), the
traces a_body, x and stuck recorded at every sample; each friction model of the FMU
(0 none, 1 constant, 2 variable) with its default parameters and the FMU's default
tolerance. Times are wall-clock seconds of the call alone (perf_counter around
run_signal, or around the fmpy loop after instantiation), the median of --repeat
runs; the FMU is extracted and the library loaded before the clock starts. The fmpy
loop runs a --fmpy-seconds stretch of the same signal (its cost is linear in the
length), reported per 600 s of signal as well.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qzs_batch as qb  # noqa: E402
import qzs_harness as H  # noqa: E402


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
    t0 = time.perf_counter()
    for name, value in params.items():
        slave.setInteger([v[name].valueReference], [int(value)])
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
    elapsed = time.perf_counter() - t0
    slave.terminate()
    slave.freeInstance()
    return elapsed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--fmpy-seconds", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fmu", default=None)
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
    for fm in (0, 1, 2):
        params = dict(friction_model=fm)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            run = runner.run_signal(pd.DataFrame([params]), signal, dt)
            times.append(time.perf_counter() - t0)
            assert run.ok.all(), run.errors
        stuck = run.traces["stuck"][0]
        native = statistics.median(times)
        line = (f"friction_model={fm}: native {native:.3f} s ({native / (n - 1) * 1e9:.0f} ns per sample; "
                f"stuck {stuck.mean():.3f} of the time, {np.count_nonzero(np.diff(stuck))} stick/slip switches)")
        if args.fmpy_seconds > 0:
            ft = statistics.median(fmpy_loop(fmu, md, unzip, params, signal[:n_fmpy], dt)
                                   for _ in range(max(1, args.repeat // 2)))
            per = ft / (n_fmpy - 1) * (n - 1)
            line += (f"; fmpy loop {ft:.2f} s for {args.fmpy_seconds:g} s, i.e. {per:.1f} s per {args.seconds:g} s "
                     f"({per / native:.0f}x)")
        print(line, flush=True)


if __name__ == "__main__":
    main()
