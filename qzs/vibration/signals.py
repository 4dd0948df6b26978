"""Base acceleration signals for vibration runs: PSD files, measured records, synthesis.

- ``read_psd(path)``: a CSV ``frequency_hz, psd`` (one-sided acceleration PSD of a_base,
  (m/s2)^2/Hz), checked row by row;
- ``read_signal(path)``: a CSV ``time, a_base`` (a measured floor acceleration), checked
  for finite values, increasing and uniform sampling, not zero everywhere;
- ``flat_psd(fmin, fmax, rms)``: the band-limited flat PSD of that r.m.s.;
- ``synthesize(frequency, psd, duration, fs, seed)``: a stationary Gaussian a_base(t)
  with that PSD, by random phases: a sum of cosines on the frequency grid 1/duration,
  each with the power of the PSD integrated over its bin (the PSD taken piecewise linear
  between its points, zero outside them) and a phase drawn uniformly from the seeded
  generator. The record's mean square is then exactly the integral of the PSD (Parseval)
  and its amplitude distribution tends to a Gaussian with the number of components.

Every problem of an input file is an ``InputError`` naming the file, the line (1-based,
as an editor counts) and the problem.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..sweep import not_utf8

# Sampling rate of synthesised records (Hz): ten points per period at 100 Hz, the upper
# band limit of Wk.
DEFAULT_RATE = 1000.0
# Records shorter than this many periods of their lowest frequency are refused.
MIN_PERIODS = 10
# Samples of a synthesised record at most: 1e8 (27.8 h at 1 kHz, three times an 8 h
# working day's VDV exposure) keeps the record, its spectrum and the run's traces within
# about 10 GB; beyond, a clear error instead of numpy's failed allocation.
MAX_SAMPLES = 100_000_000
# A measured record's time steps may differ from their median by this share (rounding of
# the printed times), no more.
SAMPLING_TOLERANCE = 1e-3


class InputError(ValueError):
    """A bad input file or value: the message names the file, line and problem."""


class InputWarning(UserWarning):
    """An input that is used, with a limitation the results carry (the message says
    which); the command line prints it as a warning."""


def _rows(path, columns):
    """(line number, [float, float]) of a two-column CSV with the header `columns`."""
    path = Path(path)
    try:
        # utf-8-sig: the byte-order mark Excel's "CSV UTF-8" writes is not part of the header
        text = path.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"{not_utf8(path)}; save the file as UTF-8 or plain ASCII CSV") from None
    rows = []
    header_seen = False
    for number, fields in enumerate(csv.reader(text.splitlines()), start=1):
        fields = [f.strip() for f in fields]
        if not fields or all(f == "" for f in fields) or fields[0].startswith("#"):
            continue
        if not header_seen:
            header_seen = True
            try:
                [float(f) for f in fields]
            except ValueError:
                if [f.lower() for f in fields] != list(columns):
                    raise InputError(f"{path}:{number}: the header must be "
                                     f"'{', '.join(columns)}', found '{', '.join(fields)}'") from None
                continue
        if len(fields) != len(columns):
            raise InputError(f"{path}:{number}: {len(fields)} fields, expected {len(columns)} "
                             f"({', '.join(columns)})")
        values = []
        for name, field in zip(columns, fields):
            try:
                value = float(field)
            except ValueError:
                raise InputError(f"{path}:{number}: {name} '{field}' is not a number") from None
            if not math.isfinite(value):
                raise InputError(f"{path}:{number}: {name} is {field}, not a finite number")
            values.append(value)
        rows.append((number, values))
    if len(rows) < 2:
        raise InputError(f"{path}: {len(rows)} data row{'s' if len(rows) != 1 else ''}, at least two needed")
    return rows


def read_psd(path):
    """(frequency_hz, psd) arrays of a PSD CSV, checked: finite values, frequencies >= 0
    and strictly increasing, psd >= 0 and not all zero, at least two rows."""
    rows = _rows(path, ("frequency_hz", "psd"))
    previous = None
    for number, (f, s) in rows:
        if f < 0:
            raise InputError(f"{path}:{number}: negative frequency {f:g} Hz")
        if s < 0:
            raise InputError(f"{path}:{number}: negative psd {s:g} (m/s2)^2/Hz")
        if previous is not None and f <= previous:
            raise InputError(f"{path}:{number}: frequency {f:g} Hz does not increase "
                             f"(the row before has {previous:g} Hz)")
        previous = f
    freq = np.array([r[1][0] for r in rows])
    psd = np.array([r[1][1] for r in rows])
    if not np.any(psd > 0):
        raise InputError(f"{path}: the psd is zero everywhere")
    return freq, psd


def read_signal(path):
    """(time, a_base) arrays of a measured record, checked: finite values, time strictly
    increasing and uniformly sampled (steps within SAMPLING_TOLERANCE of their median), at
    least two rows, a_base not zero everywhere. Time is shifted to start at 0."""
    rows = _rows(path, ("time", "a_base"))
    t = np.array([r[1][0] for r in rows])
    a = np.array([r[1][1] for r in rows])
    steps = np.diff(t)
    for i in np.flatnonzero(steps <= 0)[:1]:
        raise InputError(f"{path}:{rows[i + 1][0]}: time {t[i + 1]:g} s does not increase "
                         f"(the row before has {t[i]:g} s)")
    dt = float(np.median(steps))
    off = np.flatnonzero(np.abs(steps - dt) > SAMPLING_TOLERANCE * dt)
    if len(off):
        i = off[0]
        raise InputError(f"{path}:{rows[i + 1][0]}: not uniformly sampled: the step to "
                         f"{t[i + 1]:g} s is {steps[i]:g} s, the record's median step {dt:g} s; "
                         f"resample the record to a uniform step first")
    if not np.any(a != 0):
        raise InputError(f"{path}: a_base is zero everywhere (a still floor has no SEAT)")
    return t - t[0], a


def check_record_length(duration, lowest_frequency, what):
    """Refuse a record shorter than MIN_PERIODS periods of its lowest frequency."""
    need = MIN_PERIODS / lowest_frequency
    if duration < need * (1 - 1e-9):
        raise InputError(f"{what}: {duration:g} s is shorter than {MIN_PERIODS} periods of the "
                         f"lowest frequency {lowest_frequency:g} Hz ({need:g} s)")


def flat_psd(fmin, fmax, rms):
    """The one-sided PSD, flat from fmin to fmax Hz, whose integral is rms^2."""
    if not (math.isfinite(fmin) and math.isfinite(fmax) and 0 < fmin < fmax):
        raise InputError(f"--flat: need 0 < FMIN < FMAX, got {fmin:g} {fmax:g}")
    if not (math.isfinite(rms) and rms > 0):
        raise InputError(f"--flat: RMS must be finite and > 0, got {rms:g} (a still floor has no SEAT)")
    level = rms * rms / (fmax - fmin)
    return np.array([fmin, fmax]), np.array([level, level])


def lowest_frequency(freq, psd):
    """The lowest frequency the PSD reaches: its first point next to a nonzero value, or
    the point after it where that is 0 Hz. A PSD ramping up from 0 Hz, or nonzero there (a
    measured spectrum's DC row), reaches down to its first positive frequency, its
    resolution: the synthesis has no mean, so 0 Hz itself asks for no record length."""
    first = max(0, int(np.flatnonzero(psd > 0)[0]) - 1)
    if freq[first] == 0:
        first += 1  # freq increases strictly, so freq[first] > 0 now
    return float(freq[first])


def _cumulative(freq, psd, at):
    """Integral of the piecewise-linear PSD (zero outside its points) from 0 to `at`."""
    at = np.clip(np.asarray(at, dtype=float), freq[0], freq[-1])
    segment = np.concatenate([[0.0], np.cumsum(np.diff(freq) * (psd[:-1] + psd[1:]) / 2)])
    i = np.clip(np.searchsorted(freq, at, side="right") - 1, 0, len(freq) - 2)
    u = at - freq[i]
    width = freq[i + 1] - freq[i]
    slope = (psd[i + 1] - psd[i]) / width
    return segment[i] + psd[i] * u + slope * u * u / 2


def bin_powers(freq, psd, grid_step, n_bins):
    """Power (m/s2)^2 of the PSD in the bins [k - 1/2, k + 1/2] * grid_step, k = 0..n_bins-1
    (bin 0 starts at 0)."""
    k = np.arange(n_bins + 1)
    edges = np.maximum((k - 0.5) * grid_step, 0.0)
    return np.diff(_cumulative(freq, psd, edges))


def synthesize(freq, psd, duration, fs=DEFAULT_RATE, seed=0):
    """A seeded random-phase record of a_base with the one-sided PSD (freq, psd): n + 1
    samples at t = i / fs, i = 0..n, n = round(duration * fs); the first n are one period
    of a periodic signal (the last repeats the first). Returns (t, a)."""
    freq, psd = np.asarray(freq, dtype=float), np.asarray(psd, dtype=float)
    n = int(round(duration * fs))
    if n < 2:
        raise InputError(f"--duration {duration:g} s gives fewer than two samples at {fs:g} Hz")
    if n > MAX_SAMPLES:
        raise InputError(f"--duration {duration:g} s is {n:.3g} samples at {fs:g} Hz, more than the "
                         f"{MAX_SAMPLES:.0e} a record may hold in memory (about 10 GB); evaluate shorter "
                         "records and combine them (VDV: the fourth root of the sum of their fourth powers)")
    if freq[np.flatnonzero(psd > 0)[-1]] >= fs / 2:
        raise InputError(f"the PSD reaches {freq[np.flatnonzero(psd > 0)[-1]]:g} Hz, not below the "
                         f"Nyquist frequency {fs / 2:g} Hz of the {fs:g} Hz synthesis")
    df = fs / n  # = 1 / duration
    n_freq = n // 2 + 1
    power = bin_powers(freq, psd, df, n_freq)
    power[0] = 0.0  # no mean
    if n % 2 == 0:
        power[-1] = 0.0  # no Nyquist component (its cosine has no phase freedom)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, n_freq)
    amplitude = np.sqrt(2.0 * power)
    spectrum = (n / 2.0) * amplitude * np.exp(1j * phase)
    a = np.fft.irfft(spectrum, n)
    a = np.append(a, a[0])
    return np.arange(n + 1) / fs, a
