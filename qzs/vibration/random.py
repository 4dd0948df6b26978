"""The isolator on a randomly vibrating floor: ISO 2631-1 values on the base and body.

The base acceleration is synthesised from a PSD (a file, or a band-limited flat one;
signals.synthesize, seeded) at signals.DEFAULT_RATE, or read from a measured record
(signals.read_signal, its own sampling rate); the FMU gets it with interpolated inputs
(simulate.simulate_signal), the body at rest in equilibrium at the start. The whole
record is evaluated, start included (metrics.summary).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from . import metrics, signals, simulate, weighting

SAMPLED = ["a_body", "x", "stuck"]
RECORDS = ["x_max", "x_min", "stop_contacts", "in_valid_range"]
# Top of the band ISO 2631-1 evaluates for health and comfort (0.5 to 80 Hz, 2.4): a
# record sampled below twice this cannot hold all of it (said as an InputWarning; Wk
# itself is applied at any rate, weighting.weigh resamples up before filtering).
ISO_BAND_TOP = 80.0
KEYS = ["a_w_base", "a_w_body", "SEAT", "VDV_base", "VDV_body", "crest_factor_body", "rms_base", "rms_body",
        "x_max", "x_min", "stuck_share", "stop_contacts", "in_valid_range", "duration", "seed"]


def base_signal(duration, seed, psd=None, signal=None, flat=None, fs=signals.DEFAULT_RATE):
    """(t, a_base, what) of the chosen source: psd FILE, signal FILE or flat (FMIN, FMAX, RMS);
    checks the record is at least signals.MIN_PERIODS periods of its lowest frequency
    (for a measured record: of Wk's lower band limit, 0.4 Hz)."""
    if sum(x is not None for x in (psd, signal, flat)) != 1:
        raise ValueError("give exactly one of psd, signal, flat")
    if not (math.isfinite(duration) and duration > 0):
        raise signals.InputError(f"--duration must be > 0 s, got {duration:g}")
    if signal is not None:
        t, a = signals.read_signal(signal)
        if duration > t[-1] * (1 + 1e-9):
            raise signals.InputError(f"{signal}: --duration {duration:g} s exceeds the record's length "
                                     f"{t[-1]:g} s")
        signals.check_record_length(duration, weighting.F1, f"{signal}: --duration")
        keep = t <= duration * (1 + 1e-12) + 1e-12
        t, a = t[keep], a[keep]
        rate = (len(t) - 1) / t[-1]
        if rate / 2.0 < ISO_BAND_TOP:
            warnings.warn(f"{signal}: sampled at {rate:g} Hz, the record holds nothing above "
                          f"{rate / 2:g} Hz; ISO 2631-1 evaluates 0.5 to {ISO_BAND_TOP:g} Hz, so a_w, VDV "
                          f"and SEAT cover only 0.5 to {rate / 2:g} Hz of it", signals.InputWarning, stacklevel=2)
        return t, a, str(signal)
    if psd is not None:
        freq, level = signals.read_psd(psd)
        what = str(psd)
    else:
        freq, level = signals.flat_psd(*flat)
        what = "--flat"
    signals.check_record_length(duration, signals.lowest_frequency(freq, level), f"{what}: --duration")
    t, a = signals.synthesize(freq, level, duration, fs, seed)
    return t, a, what


def evaluate(t, a_base, run):
    """random.json's values from the base record and the run's sampled outputs."""
    fs = (len(t) - 1) / (t[-1] - t[0])
    values = metrics.summary(a_base, run["a_body"], fs)
    values.update(x_max=float(run["x_max"][-1]), x_min=float(run["x_min"][-1]),
                  stuck_share=float(np.mean(run["stuck"])), stop_contacts=int(run["stop_contacts"][-1]),
                  in_valid_range=bool(run["in_valid_range"][-1]))
    return values


def run(fmu_path, parameters, duration, seed, psd=None, signal=None, flat=None, backend="auto",
        tolerance=simulate.DEFAULT_TOLERANCE):
    """(values of random.json, t, a_base, sampled outputs) of one random run."""
    t, a, _ = base_signal(duration, seed, psd, signal, flat)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    out = simulate.simulate_signal(fmu_path, parameters, dt, a, SAMPLED + RECORDS, backend, tolerance)
    values = evaluate(t, a, out)
    values.update(duration=float(t[-1] - t[0]), seed=None if signal is not None else int(seed))
    return {k: values[k] for k in KEYS}, t, a, out


def welch_settings(n, fs):
    """nperseg of the PSD plot: about 10 s (0.1 Hz resolution), at most an eighth of the
    record, a power of two; Hann window, half overlap (scipy's defaults)."""
    target = min(10.0 * fs, n / 8.0)
    return int(2 ** max(4, math.floor(math.log2(max(target, 16)))))
