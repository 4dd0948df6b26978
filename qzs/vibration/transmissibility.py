"""Transmissibility of the isolator under harmonic base acceleration.

a_base = A sin(2 pi f t), the body starting at rest in its static equilibrium; for each
frequency the FMU runs with SAMPLES_PER_PERIOD samples per period (input piecewise
linear between them) until the response is periodic:

- the run is cut into blocks of whole periods, each block at least BLOCK_SECONDS long
  (one period when the period is longer);
- a block is steady when the response repeats itself period by period through it:
  every sample of a_body and x differs from the sample one forcing period earlier by at
  most STEADY_TOLERANCE times the block's peak |a_body| and its x amplitude
  (max x - min x) / 2 (the first period of a block is compared with the last one of the
  block before);
- the values reported are those of the first steady block; a run that reaches
  MAX_SECONDS (or MIN_BLOCKS blocks when the period is long) without one reports its
  last block with steady = false. Comparing the motion one period apart, not block
  statistics, also catches a free vibration whose period happens to divide the block:
  an undamped frictionless isolator never qualifies (its free vibration at the natural
  frequency does not repeat with the forcing period). A lightly damped transient that
  decays by e^(-2 pi zeta f_n / f) per period passes when its period-to-period change is
  below the tolerance, so at resonance what remains of it can be up to about
  1 / (2 pi zeta) times the tolerance (5e-4 at zeta = 0.03).

With ``sweep`` ("up", "down", "both") the frequencies are stepped: each starts from the
state the previous one ended in (one FMU instance, the sine restarting at phase 0 at the
boundary), to show the jumps of a nonlinear response. Stop contacts are counted over each
frequency's own time; in_valid_range is the FMU's record since the sweep's start (once
the motion has left the valid range, every later frequency of that sweep says false).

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


def periodic(a_body, x, tolerance=STEADY_TOLERANCE):
    """The steady-state criterion on a block's samples with one forcing period before
    them (len = N + block samples): each sample within tolerance of the one a period
    earlier (a_body against the peak |a_body|, x against the x amplitude)."""
    n = SAMPLES_PER_PERIOD
    a_block, x_block = a_body[n:], x[n:]
    a_scale = max(float(np.max(np.abs(a_block))), 1e-300)
    x_scale = max((float(np.max(x_block)) - float(np.min(x_block))) / 2.0, 1e-12)
    return (float(np.max(np.abs(a_body[n:] - a_body[:-n]))) <= tolerance * a_scale
            and float(np.max(np.abs(x[n:] - x[:-n]))) <= tolerance * x_scale)


def first_steady(samples, p: Plan, n_blocks):
    """Index of the first steady block (or None) and the per-block statistics, from the
    sampled outputs {a_body, x, stuck} of n_blocks blocks (without the starting point)."""
    stats = []
    for b in range(n_blocks):
        s = slice(b * p.block_samples, (b + 1) * p.block_samples)
        stats.append(block_stats(samples["a_body"][s], samples["x"][s], samples["stuck"][s]))
        if b >= 1:
            w = slice(b * p.block_samples - SAMPLES_PER_PERIOD, (b + 1) * p.block_samples)
            if periodic(samples["a_body"][w], samples["x"][w]):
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
    before = session.read(RECORDS)
    a = base_samples(amplitude, p, 1)
    stats, steady_block, tail = [], None, None
    for b in range(p.max_blocks):
        out = session.advance(a, p.dt)
        block = {n: out[:, i] for i, n in enumerate(session.outputs)}
        stats.append(block_stats(block["a_body"], block["x"], block["stuck"]))
        if tail is not None and periodic(np.concatenate([tail["a_body"], block["a_body"]]),
                                         np.concatenate([tail["x"], block["x"]])):
            steady_block = b
            break
        tail = {n: v[-SAMPLES_PER_PERIOD:] for n, v in block.items()}
    after = session.read(RECORDS)
    records = dict(stop_contacts=after["stop_contacts"] - before["stop_contacts"],
                   in_valid_range=bool(after["in_valid_range"]))
    block = steady_block if steady_block is not None else len(stats) - 1
    return point(frequency, amplitude, direction, stats, block, steady_block is not None, a, records)


def _run_from_rest_batch(fmu_path, parameters, frequency, amplitudes, tolerance):
    """One frequency from rest at every amplitude, through the batch runner: each row runs
    the longest record (max_blocks blocks) and the first steady block is found on its
    samples by the same criterion as the stepped run's."""
    p = plan(frequency)
    signal = np.vstack([base_samples(a, p, p.max_blocks) for a in amplitudes])
    names = SAMPLED + ["stop_contacts", "in_valid_range"]
    runner = simulate.batch_runner(fmu_path)
    import pandas as pd

    table = pd.DataFrame([simulate.start_values(parameters)] * len(amplitudes))
    for col in table.columns:
        if table[col].dtype == bool:
            table[col] = table[col].astype(float)
    run = runner.run_signal(table, signal, p.dt, outputs=tuple(names), tolerance=tolerance)
    if run.errors:
        row, text = min(run.errors.items())
        raise simulate.SimulationError(f"f = {frequency:g} Hz, A = {amplitudes[row]:g} m/s2: {text}")
    rows = []
    for i, amplitude in enumerate(amplitudes):
        samples = {n: run.traces[n][i, 1:] for n in names}  # the points after the start
        steady_block, stats = first_steady(samples, p, p.max_blocks)
        block = steady_block if steady_block is not None else len(stats) - 1
        end = (block + 1) * p.block_samples - 1
        records = dict(stop_contacts=samples["stop_contacts"][end], in_valid_range=samples["in_valid_range"][end])
        a_block = signal[i, block * p.block_samples:(block + 1) * p.block_samples + 1]
        rows.append(point(frequency, amplitude, "none", stats, block, steady_block is not None, a_block, records))
    return rows


def frequencies(fmin, fmax, n):
    if not (0 < fmin <= fmax and n >= 1) or (n == 1 and fmin != fmax):
        raise ValueError(f"--freq: need 0 < FMIN <= FMAX and N >= 1 (N = 1 only with FMIN = FMAX), "
                         f"got {fmin:g} {fmax:g} {n}")
    return np.geomspace(fmin, fmax, n)


def run(fmu_path, parameters, freqs, amplitudes, sweep=None, tolerance=simulate.DEFAULT_TOLERANCE,
        backend="auto"):
    """The transmissibility rows (dicts with COLUMNS) for every amplitude and frequency:
    each from rest (sweep None, direction "none"), or stepped up, down or both. From
    rest, the batch backend runs every amplitude of a frequency in one call (each row the
    longest record, the steady block found afterwards); stepped sweeps carry one fmpy
    instance from frequency to frequency (their sampling step changes with the
    frequency)."""
    rows = []
    for amplitude in amplitudes:
        if not (math.isfinite(amplitude) and amplitude > 0):
            raise ValueError(f"--amplitude must be > 0 m/s2, got {amplitude:g}")
    if sweep is None and simulate.resolve_backend(backend) == "batch":
        by_frequency = [_run_from_rest_batch(fmu_path, parameters, float(f), list(amplitudes), tolerance)
                        for f in freqs]
        return [by_frequency[j][i] for i in range(len(amplitudes)) for j in range(len(freqs))]
    directions = {None: [None], "up": ["up"], "down": ["down"], "both": ["up", "down"]}[sweep]
    for amplitude in amplitudes:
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
