"""Transmissibility of the isolator under harmonic base acceleration.

a_base = A sin(2 pi f t), the body starting at rest in its static equilibrium; for each
frequency the FMU runs with SAMPLES_PER_PERIOD samples per period (input piecewise
linear between them) until the response is periodic:

- the run is cut into blocks of whole periods, each block at least BLOCK_SECONDS long
  (one period when the period is longer);
- per block: rms(a_body), max |a_body|, max x and min x, over its samples;
- steady when two consecutive blocks agree to STEADY_TOLERANCE: the r.m.s. and the peak
  relative to themselves, the extremes of x relative to the block's x amplitude;
- the values reported are those of the second block of the first agreeing pair; a run
  that reaches MAX_SECONDS (or MIN_BLOCKS blocks when the period is long) without two
  agreeing blocks reports its last block with steady = false. An undamped frictionless
  isolator never qualifies: its free vibration at the natural frequency beats with the
  forcing, so consecutive blocks differ.

With ``sweep`` ("up", "down", "both") the frequencies are stepped: each starts from the
state the previous one ended in (one FMU instance, the sine restarting at phase 0 at the
boundary), to show the jumps of a nonlinear response. The records that count since the
start (stop contacts, validity) are taken over each frequency's own time.

T_rms = rms(a_body) / rms(a_base) over the reported block, both from the same sample
points (a body held by friction has T_rms = 1 exactly); T_peak = max |a_body| / A over
the samples (at 200 per period a sampled maximum of a sine is low by at most
1 - cos(pi / 200) = 1.2e-4); stuck_share the share of the block's samples at which the
body is stuck; x_amplitude = (max x - min x) / 2. The piecewise-linear input carries the
sine's fundamental with the factor (sin(pi/N) / (pi/N))^2 = 1 - 8e-5 at N = 200
(interpolation between the samples), which is the accuracy of T against an exact sine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import simulate

SAMPLES_PER_PERIOD = 200
BLOCK_SECONDS = 1.0
STEADY_TOLERANCE = 1e-4
MAX_SECONDS = 60.0
MIN_BLOCKS = 40  # long periods: at least this many one-period blocks before giving up

COLUMNS = ["frequency_hz", "amplitude", "direction", "T_rms", "T_peak", "stuck_share", "x_amplitude",
           "in_valid_range", "stop_contacts", "steady"]
SAMPLED = ["a_body", "x", "stuck"]
RECORDS = ["stop_contacts", "in_valid_range", "t_left_valid_range"]


@dataclass
class Plan:
    """Sampling of one frequency: samples per block, blocks at most, step."""
    frequency: float
    periods_per_block: int
    max_blocks: int
    dt: float

    @property
    def block_samples(self):
        return self.periods_per_block * SAMPLES_PER_PERIOD


def plan(frequency):
    periods = max(1, math.ceil(frequency * BLOCK_SECONDS - 1e-9))
    block_time = periods / frequency
    blocks = max(MIN_BLOCKS, math.ceil(MAX_SECONDS / block_time - 1e-9))
    if blocks * block_time > max(MAX_SECONDS, MIN_BLOCKS / frequency) * (1 + 1e-9):
        blocks -= 1
    return Plan(frequency, periods, max(2, blocks), 1.0 / (frequency * SAMPLES_PER_PERIOD))


def base_samples(amplitude, p: Plan, blocks):
    """a_base at the block_samples * blocks + 1 sample points from phase 0."""
    n = p.block_samples * blocks
    return amplitude * np.sin(2.0 * np.pi * np.arange(n + 1) / SAMPLES_PER_PERIOD)


def base_rms(a):
    """r.m.s. of a block's base samples (the starting point excluded: whole periods)."""
    return math.sqrt(float(np.mean(a[1:] * a[1:])))


def block_stats(a_body, x, stuck):
    """(rms, peak, x_max, x_min, stuck_share) of one block's samples."""
    return (float(np.sqrt(np.mean(a_body * a_body))), float(np.max(np.abs(a_body))), float(np.max(x)),
            float(np.min(x)), float(np.mean(stuck)))


def agree(previous, current, tolerance=STEADY_TOLERANCE):
    """Two blocks' statistics agree: the steady-state criterion."""
    rms0, peak0, xmax0, xmin0, _ = previous
    rms1, peak1, xmax1, xmin1, _ = current
    x_scale = max((xmax1 - xmin1) / 2.0, 1e-12)
    return (abs(rms1 - rms0) <= tolerance * rms1 and abs(peak1 - peak0) <= tolerance * peak1
            and abs(xmax1 - xmax0) <= tolerance * x_scale and abs(xmin1 - xmin0) <= tolerance * x_scale)


def first_steady(samples, p: Plan, n_blocks):
    """Index of the first block that agrees with the one before it (or None), and the
    per-block statistics, from the sampled outputs {a_body, x, stuck} of n_blocks blocks
    (without the starting point)."""
    stats = []
    for b in range(n_blocks):
        s = slice(b * p.block_samples, (b + 1) * p.block_samples)
        stats.append(block_stats(samples["a_body"][s], samples["x"][s], samples["stuck"][s]))
        if b >= 1 and agree(stats[b - 1], stats[b]):
            return b, stats
    return None, stats


def point(frequency, amplitude, direction, stats, block, steady, a, records):
    rms_, peak, xmax, xmin, stuck_share = stats[block]
    return dict(frequency_hz=frequency, amplitude=amplitude, direction=direction,
                T_rms=rms_ / base_rms(a), T_peak=peak / amplitude, stuck_share=stuck_share,
                x_amplitude=(xmax - xmin) / 2.0, in_valid_range=bool(records["in_valid_range"]),
                stop_contacts=int(records["stop_contacts"]), steady=bool(steady))


def _run_frequency(session, frequency, amplitude, direction):
    """Advance `session` at one frequency until steady or the limit; returns the row."""
    p = plan(frequency)
    start_time = session.time
    before = session.read(RECORDS)
    a = base_samples(amplitude, p, 1)
    samples = {n: [] for n in SAMPLED}
    stats, steady_block = [], None
    for b in range(p.max_blocks):
        out = session.advance(a, p.dt)
        for i, n in enumerate(session.outputs):
            samples[n] = out[:, i]
        stats.append(block_stats(samples["a_body"], samples["x"], samples["stuck"]))
        if b >= 1 and agree(stats[b - 1], stats[b]):
            steady_block = b
            break
    after = session.read(RECORDS)
    left = after["t_left_valid_range"]
    records = dict(stop_contacts=after["stop_contacts"] - before["stop_contacts"],
                   in_valid_range=bool(after["in_valid_range"]) or (0 <= left < start_time))
    block = steady_block if steady_block is not None else len(stats) - 1
    return point(frequency, amplitude, direction, stats, block, steady_block is not None, a, records)


def frequencies(fmin, fmax, n):
    if not (0 < fmin <= fmax and n >= 1) or (n == 1 and fmin != fmax):
        raise ValueError(f"--freq: need 0 < FMIN <= FMAX and N >= 1 (N = 1 only with FMIN = FMAX), "
                         f"got {fmin:g} {fmax:g} {n}")
    return np.geomspace(fmin, fmax, n)


def run(fmu_path, parameters, freqs, amplitudes, sweep=None, tolerance=simulate.DEFAULT_TOLERANCE):
    """The transmissibility rows (dicts with COLUMNS) for every amplitude and frequency:
    each from rest (sweep None, direction "none"), or stepped up, down or both."""
    rows = []
    directions = {None: [None], "up": ["up"], "down": ["down"], "both": ["up", "down"]}[sweep]
    for amplitude in amplitudes:
        if not (math.isfinite(amplitude) and amplitude > 0):
            raise ValueError(f"--amplitude must be > 0 m/s2, got {amplitude:g}")
        for direction in directions:
            if direction is None:
                for f in freqs:
                    with simulate.FmpySession(fmu_path, parameters, 0.0, SAMPLED, tolerance) as s:
                        rows.append(_run_frequency(s, float(f), amplitude, "none"))
                continue
            order = list(freqs) if direction == "up" else list(freqs)[::-1]
            with simulate.FmpySession(fmu_path, parameters, 0.0, SAMPLED, tolerance) as s:
                for f in order:
                    rows.append(_run_frequency(s, float(f), amplitude, direction))
    return rows


def linear_reference(parameters, freqs):
    """|T| of the linear isolator with the same static deflection m g / x0 and the same
    viscous damper c_v (no friction): |(k + i c w) / (k - m w^2 + i c w)|."""
    m, g, x0, c = (float(parameters[n]) for n in ("m", "g", "x0", "c_v"))
    k = m * g / x0
    w = 2.0 * np.pi * np.asarray(freqs, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs((k + 1j * c * w) / (k - m * w * w + 1j * c * w)), k
