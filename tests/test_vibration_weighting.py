"""ISO 2631-1 weighting Wk and the ISO 2631-1 values (a_w, VDV, crest factor, SEAT).

No FMU needed. Sources of the expected numbers:
- ISO 2631-1:1997 Table 3, weighting factors Wk at the nominal one-third-octave centre
  frequencies 0.5-80 Hz (printed to three decimals), as reproduced in public measuring
  software and instrument manuals, e.g. the Larson Davis HVM200 Reference Manual, whose
  Table 3.1 also lists the ISO 8041 parameters of Wk (f1 0.4, f2 100, f3 = f4 12.5,
  Q4 0.63, f5 2.37, Q5 0.91, f6 3.35, Q6 0.91 Hz/1);
- the analogue definition of ISO 2631-1 Annex A, written out again below, independently
  of qzs.vibration.weighting;
- closed forms: the r.m.s. of a sum of sines, sqrt(sum (|Wk(f_i)| A_i)^2 / 2); the VDV of
  a sine, Wk A (3 T / 8)^(1/4); its crest factor sqrt(2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from qzs.vibration import metrics, weighting

# ISO 2631-1:1997 Table 3, Wk (factor x 1000 in the standard)
TABLE_F = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50,
           63, 80]
TABLE_WK = [0.418, 0.459, 0.477, 0.482, 0.484, 0.494, 0.531, 0.631, 0.804, 0.967, 1.039, 1.054, 1.036, 0.988,
            0.902, 0.768, 0.636, 0.513, 0.405, 0.314, 0.246, 0.186, 0.132]


def iso_2631_wk(f):
    """|Wk(f)| from ISO 2631-1 Annex A, term by term (p = i 2 pi f)."""
    p = 2j * math.pi * np.asarray(f, dtype=float)
    w = lambda hz: 2 * math.pi * hz  # noqa: E731
    hh = 1 / (1 + math.sqrt(2) * w(0.4) / p + (w(0.4) / p) ** 2)
    hl = 1 / (1 + math.sqrt(2) * p / w(100) + (p / w(100)) ** 2)
    ht = (1 + p / w(12.5)) / (1 + p / (0.63 * w(12.5)) + (p / w(12.5)) ** 2)
    hs = ((1 + p / (0.91 * w(2.37)) + (p / w(2.37)) ** 2) / (1 + p / (0.91 * w(3.35)) + (p / w(3.35)) ** 2)
          * (w(2.37) / w(3.35)) ** 2)
    return np.abs(hh * hl * ht * hs)


def test_wk_definition_matches_the_iso_2631_table():
    # Table 3 is printed to three decimals at the nominal frequencies: within 0.001.
    assert np.max(np.abs(iso_2631_wk(TABLE_F) - TABLE_WK)) <= 1e-3


def test_analogue_wk_is_the_iso_2631_definition():
    f = np.geomspace(0.05, 400, 300)
    # the same formula in two spellings: to rounding
    np.testing.assert_allclose(np.abs(weighting.analogue_response(f)), iso_2631_wk(f), rtol=1e-12)
    np.testing.assert_allclose(np.abs(weighting.analogue_response(TABLE_F)), TABLE_WK, atol=1e-3)


@pytest.mark.parametrize("fs", [2400.0, 5000.0])
def test_digital_wk_follows_the_analogue_one_below_80_hz(fs):
    # Bilinear transform with prewarping: exact at the corners; the frequency warping at
    # f <= 80 Hz, fs >= 2.4 kHz stays below 0.3 % (tan(pi f / fs) against pi f / fs).
    _, h = signal.sosfreqz(weighting.sos(fs), worN=np.array(TABLE_F), fs=fs)
    np.testing.assert_allclose(np.abs(h), iso_2631_wk(TABLE_F), rtol=3e-3)


def test_wk_refuses_a_rate_without_room_for_the_100_hz_band_limit():
    with pytest.raises(ValueError, match="200 Hz"):
        weighting.sos(150.0)


@pytest.mark.parametrize("fs", [100.0, 128.0, 200.0])
def test_a_w_of_a_record_sampled_below_the_band_limit_is_the_frequency_domain_value(fs):
    # weigh() resamples such a record up (resample_poly) before the filter: tones up to
    # 0.8 of the Nyquist frequency and 80 Hz keep |Wk(f)| A / sqrt(2), within 0.3 % (the
    # 2.4 kHz filter's warping, documented, and resample_poly's passband ripple); measured
    # within 0.19 %. The first 20 s (the 0.4 Hz high-pass's start-up) are left out.
    t = np.arange(int(60 * fs)) / fs
    for f in (1.0, 3.0, 10.0, min(0.4 * fs, 80.0)):
        weighted = metrics.weighted(np.sin(2 * np.pi * f * t), fs)[int(20 * fs):]
        assert metrics.rms(weighted) == pytest.approx(iso_2631_wk([f])[0] / math.sqrt(2), rel=3e-3)


def tones(freqs, amps, fs, duration, phase_seed=3):
    t = np.arange(int(round(duration * fs)) + 1) / fs
    rng = np.random.default_rng(phase_seed)
    a = sum(A * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f, A in zip(freqs, amps))
    return t, a


def test_a_w_and_seat_of_a_multi_tone_signal_are_the_frequency_domain_values():
    fs, duration = 1000.0, 200.0
    freqs = [0.8, 2.0, 4.0, 6.3, 12.5, 31.5, 63.0]
    base_amps = [0.3, 0.5, 0.4, 0.2, 0.3, 0.2, 0.1]
    body_amps = [0.3, 2.0, 0.1, 0.05, 0.02, 0.01, 0.005]
    _, base = tones(freqs, base_amps, fs, duration)
    _, body = tones(freqs, body_amps, fs, duration, phase_seed=5)
    wk = iso_2631_wk(freqs)
    expect_base = math.sqrt(np.sum((wk * base_amps) ** 2) / 2)
    expect_body = math.sqrt(np.sum((wk * body_amps) ** 2) / 2)
    # The filter starts from rest: its start-up transient (the 0.4 Hz high-pass, a few
    # seconds) weighs a few seconds out of 200 s: within 0.5 %.
    assert metrics.a_w(base, fs) == pytest.approx(expect_base, rel=5e-3)
    assert metrics.a_w(body, fs) == pytest.approx(expect_body, rel=5e-3)
    assert metrics.seat(body, base, fs) == pytest.approx(expect_body / expect_base, rel=5e-3)
    values = metrics.summary(base, body, fs)
    assert values["SEAT"] == pytest.approx(expect_body / expect_base, rel=5e-3)
    assert values["rms_base"] == pytest.approx(math.sqrt(np.sum(np.square(base_amps)) / 2), rel=1e-3)


def test_vdv_and_crest_factor_of_a_sine():
    fs, duration, f, amp = 1000.0, 100.0, 5.0, 1.5
    _, a = tones([f], [amp], fs, duration)
    wk = float(iso_2631_wk([f])[0])
    # VDV = (int (Wk A sin)^4 dt)^(1/4) = Wk A (3 T / 8)^(1/4); start-up transient: 0.5 %
    assert metrics.vdv(a, fs) == pytest.approx(wk * amp * (3 * duration / 8) ** 0.25, rel=5e-3)


def test_crest_factor_of_a_faded_in_sine():
    # A sine faded in over 10 s (raised cosine): the weighted signal's envelope is
    # Wk A e(t), slowly varying, so its peak is Wk A and its r.m.s. Wk A sqrt(mean(e^2) / 2):
    # crest factor 1 / sqrt(mean(e^2) / 2), within 1 % (the filter's lag on the envelope).
    fs, duration, f = 1000.0, 100.0, 5.0
    t = np.arange(int(duration * fs) + 1) / fs
    env = np.where(t < 10.0, 0.5 - 0.5 * np.cos(np.pi * t / 10.0), 1.0)
    a = 1.5 * env * np.sin(2 * np.pi * f * t)
    assert metrics.crest_factor(a, fs) == pytest.approx(1 / math.sqrt(np.mean(env ** 2) / 2), rel=1e-2)
    # the formula itself on a pure sine over whole periods: sqrt(2)
    assert metrics.crest_of_weighted(np.sin(2 * np.pi * np.arange(1000) / 100)) == pytest.approx(math.sqrt(2),
                                                                                              rel=1e-9)
