"""ISO 2631-1 frequency weighting ``Wk`` (vertical whole-body vibration, seat surface).

The weighting is defined in ISO 2631-1:1997 Annex A and, with exact parameters, in
ISO 8041 as a product of four analogue transfer functions of s = i 2 pi f:

- band limiting, high-pass:  Hh = s^2 / (s^2 + w1 s / Q1 + w1^2),   f1 = 0.4 Hz, Q1 = 1/sqrt(2)
- band limiting, low-pass:   Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2),  f2 = 100 Hz, Q2 = 1/sqrt(2)
- acceleration-velocity transition:
                             Ht = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2),
                             f3 = f4 = 12.5 Hz, Q4 = 0.63
- upward step:               Hs = (1 + s / (Q5 w5) + s^2 / w5^2) / (1 + s / (Q6 w6) + s^2 / w6^2)
                                  * (w5 / w6)^2,
                             f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91

with w_i = 2 pi f_i and gain K = 1. ``sos(fs)`` gives the filter for a sampling rate as
scipy second-order sections: each section goes through the bilinear transform with its
characteristic frequency prewarped (the band limits are scipy's digital Butterworth
filters, which prewarp the same way), so the digital filter matches the analogue one at
the corner frequencies exactly and everywhere well below the Nyquist frequency.
``weigh(a, fs)`` applies it to a time history; when ``fs`` is below ``MIN_RATE`` the
signal is first resampled up by an integer factor (scipy.signal.resample_poly), filtered,
and brought back, so that the 100 Hz band limit is not distorted by the bilinear map.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

# ISO 8041 parameters of Wk (Hz, 1)
F1, Q1 = 0.4, 1.0 / math.sqrt(2.0)
F2, Q2 = 100.0, 1.0 / math.sqrt(2.0)
F3, F4, Q4 = 12.5, 12.5, 0.63
F5, Q5, F6, Q6 = 2.37, 0.91, 3.35, 0.91
GAIN = 1.0

# Below this sampling rate (Hz) the time history is resampled up before filtering:
# at 2.4 kHz the bilinear map moves no part of the 0.4-100 Hz band by more than 0.3 %.
MIN_RATE = 2400.0


def analogue_sections():
    """The four analogue sections of Wk as (numerator, denominator) polynomials in s
    (highest power first), rad/s: high-pass, low-pass, a-v transition, upward step."""
    w1, w2, w3, w4, w5, w6 = (2.0 * math.pi * f for f in (F1, F2, F3, F4, F5, F6))
    return [
        ([1.0, 0.0, 0.0], [1.0, w1 / Q1, w1 * w1]),
        ([0.0, 0.0, w2 * w2], [1.0, w2 / Q2, w2 * w2]),
        ([0.0, 1.0 / w3, 1.0], [1.0 / (w4 * w4), 1.0 / (Q4 * w4), 1.0]),
        ([(1.0 / (w5 * w5)) * (w5 / w6) ** 2, (1.0 / (Q5 * w5)) * (w5 / w6) ** 2, (w5 / w6) ** 2],
         [1.0 / (w6 * w6), 1.0 / (Q6 * w6), 1.0]),
    ]


def analogue_response(frequency_hz):
    """Complex Wk(i 2 pi f) of the analogue definition (GAIN included)."""
    s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
    h = np.full(s.shape, GAIN, dtype=complex)
    for b, a in analogue_sections():
        h *= np.polyval(b, s) / np.polyval(a, s)
    return h


def _prewarped(b, a, w_char, fs):
    """Bilinear transform of the section b/a with its frequency w_char prewarped: the
    section's s is scaled so that the digital filter's response at w_char equals the
    analogue one there."""
    warped = 2.0 * fs * math.tan(w_char / (2.0 * fs))
    scale = w_char / warped  # s_analogue = scale * s'; evaluate b(scale s')/a(scale s')
    n = len(b) - 1
    bs = [c * scale ** (n - i) for i, c in enumerate(b)]
    as_ = [c * scale ** (n - i) for i, c in enumerate(a)]
    bz, az = signal.bilinear(bs, as_, fs=fs)
    return signal.tf2sos(bz, az)


def sos(fs):
    """Wk as scipy second-order sections for the sampling rate fs (Hz); fs must exceed
    2 f2 = 200 Hz (the low-pass band limit must lie below the Nyquist frequency)."""
    fs = float(fs)
    if not fs > 2.0 * F2:
        raise ValueError(f"Wk needs a sampling rate above {2 * F2:g} Hz, got {fs:g} Hz")
    high = signal.butter(2, F1, btype="highpass", fs=fs, output="sos")
    low = signal.butter(2, F2, btype="lowpass", fs=fs, output="sos")
    sections = analogue_sections()
    transition = _prewarped(*sections[2], 2.0 * math.pi * F4, fs)
    step = _prewarped(*sections[3], 2.0 * math.pi * math.sqrt(F5 * F6), fs)
    out = np.vstack([high, low, transition, step])
    out[0, :3] *= GAIN
    return out


def upsampling_factor(fs):
    """The integer factor weigh() resamples a signal of rate fs by (1: none)."""
    return max(1, math.ceil(MIN_RATE / float(fs)))


def weigh(a, fs):
    """The Wk-weighted time history of the acceleration a sampled at fs (Hz); filter
    state zero at the start (the whole record is weighted, start included)."""
    a = np.asarray(a, dtype=float)
    factor = upsampling_factor(fs)
    if factor == 1:
        return signal.sosfilt(sos(fs), a)
    up = signal.resample_poly(a, factor, 1)
    weighted = signal.sosfilt(sos(fs * factor), up)
    return weighted[::factor][: len(a)]
