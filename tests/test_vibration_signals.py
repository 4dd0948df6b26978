"""Base signals: PSD and record files (each bad input named by file, line and problem),
and the seeded random-phase synthesis (Parseval). No FMU needed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sps

from qzs.vibration import random as vr
from qzs.vibration import signals


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD_PSD = "frequency_hz, psd\n1, 0.05\n20, 0.05\n"


@pytest.mark.parametrize("text, line, problem", [
    ("frequency_hz, psd\n1, 0.05\n5, -0.01\n20, 0.05\n", 3, "negative psd"),
    ("frequency_hz, psd\n1, 0.05\n5, nan\n20, 0.05\n", 3, "not a finite number"),
    ("frequency_hz, psd\n1, 0.05\n5, inf\n20, 0.05\n", 3, "not a finite number"),
    ("frequency_hz, psd\n1, 0.05\ninf, 0.05\n", 3, "not a finite number"),
    ("frequency_hz, psd\n1, 0.05\n5, 0.05\n5, 0.05\n", 4, "does not increase"),
    ("frequency_hz, psd\n1, 0.05\n5, 0.05\n3, 0.05\n", 4, "does not increase"),
    ("frequency_hz, psd\n1, 0.05\n5, abc\n", 3, "is not a number"),
    ("frequency_hz, psd\n1, 0.05\n5, 0.05, 7\n", 3, "3 fields"),
    ("frequency_hz, psd\n-1, 0.05\n5, 0.05\n", 2, "negative frequency"),
    ("freq, level\n1, 0.05\n5, 0.05\n", 1, "header must be"),
])
def test_bad_psd_file_is_refused_naming_file_line_and_problem(tmp_path, text, line, problem):
    path = write(tmp_path, "floor.csv", text)
    with pytest.raises(signals.InputError) as e:
        signals.read_psd(path)
    assert f"{path}:{line}:" in str(e.value)
    assert problem in str(e.value)


@pytest.mark.parametrize("text", ["frequency_hz, psd\n1, 0.05\n", "frequency_hz, psd\n"])
def test_psd_file_with_fewer_than_two_rows_is_refused(tmp_path, text):
    path = write(tmp_path, "short.csv", text)
    with pytest.raises(signals.InputError, match="at least two needed") as e:
        signals.read_psd(path)
    assert str(path) in str(e.value)


def test_psd_shorter_than_ten_periods_of_its_lowest_frequency_is_refused(tmp_path):
    path = write(tmp_path, "floor.csv", GOOD_PSD)
    # lowest frequency 1 Hz: 10 s needed
    with pytest.raises(signals.InputError, match=r"shorter than 10 periods of the lowest frequency 1 Hz"):
        vr.base_signal(9.0, 1, psd=path)
    t, a, _ = vr.base_signal(10.0, 1, psd=path)
    assert t[-1] == pytest.approx(10.0)


def test_psd_nonzero_at_0_hz_reaches_down_to_its_resolution(tmp_path):
    # A measured spectrum (a Welch estimate) starts with a DC row. The synthesis has no
    # mean, so the record needs ten periods of the first positive frequency, 0.1 Hz here:
    # 100 s (this divided by zero, a traceback, before).
    text = "frequency_hz, psd\n0, 0.02\n0.1, 0.05\n20, 0.05\n"
    path = write(tmp_path, "welch.csv", text)
    with pytest.raises(signals.InputError, match=r"lowest frequency 0.1 Hz \(100 s\)"):
        vr.base_signal(99.0, 1, psd=path)
    t, a, _ = vr.base_signal(100.0, 1, psd=path)
    assert t[-1] == pytest.approx(100.0) and np.all(np.isfinite(a))


def record(tmp_path, t, a, name="measured.csv"):
    lines = ["time, a_base"] + [f"{ti:.6f}, {ai:.6f}" for ti, ai in zip(t, a)]
    return write(tmp_path, name, "\n".join(lines) + "\n")


def test_non_uniform_record_is_refused_naming_the_line(tmp_path):
    t = np.arange(3001) * 1e-2
    t[1500:] += 0.004  # one step of 14 ms among 10 ms ones: to data row 1501, file line 1502 (header 1)
    path = record(tmp_path, t, np.sin(t))
    with pytest.raises(signals.InputError, match="not uniformly sampled") as e:
        signals.read_signal(path)
    assert f"{path}:1502:" in str(e.value)
    assert "the step to 15.004 s is 0.014 s" in str(e.value)


def test_record_with_time_going_back_or_a_nan_is_refused(tmp_path):
    path = write(tmp_path, "back.csv", "time, a_base\n0, 0\n0.01, 1\n0.005, 2\n")
    with pytest.raises(signals.InputError, match=r"back.csv:4: time 0.005 s does not increase"):
        signals.read_signal(path)
    path = write(tmp_path, "nan.csv", "time, a_base\n0, 0\n0.01, nan\n0.02, 2\n")
    with pytest.raises(signals.InputError, match=r"nan.csv:3: a_base is nan, not a finite number"):
        signals.read_signal(path)
    path = write(tmp_path, "one.csv", "time, a_base\n0, 0\n")
    with pytest.raises(signals.InputError, match=r"one.csv: 1 data row, at least two needed"):
        signals.read_signal(path)


def test_record_too_short_or_shorter_than_duration_is_refused(tmp_path):
    t = np.arange(20001) * 1e-3  # 20 s at 1 kHz
    path = record(tmp_path, t, np.sin(2 * np.pi * 3 * t))
    # 10 periods of Wk's lower band limit 0.4 Hz: 25 s
    with pytest.raises(signals.InputError, match=r"shorter than 10 periods of the lowest frequency 0.4 Hz"):
        vr.base_signal(20.0, 0, signal=path)
    with pytest.raises(signals.InputError, match=r"--duration 30 s exceeds the record's length 20 s"):
        vr.base_signal(30.0, 0, signal=path)


def test_files_as_spreadsheets_write_them_are_read_or_named(tmp_path):
    # Excel's "CSV UTF-8" starts with a byte-order mark, and Windows ends lines with CRLF:
    # both read (the mark made the header "\ufefffrequency_hz", refused, before).
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbffrequency_hz,psd\r\n1,0.05\r\n20,0.05\r\n")
    freq, psd = signals.read_psd(path)
    assert list(freq) == [1.0, 20.0] and list(psd) == [0.05, 0.05]
    # a legacy code page (here Latin-1's degree sign on line 3): named, not a traceback
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"time, a_base\n0, 0\n0.001, 1 \xb0\n")
    with pytest.raises(signals.InputError, match=r"latin1.csv:3: not UTF-8 text \(byte 0xb0\)"):
        signals.read_signal(path)


def test_a_record_too_long_to_hold_is_refused_before_any_allocation():
    # 1e7 s at 1 kHz: 1e10 samples; numpy's allocation of 37 GiB failed with a traceback
    with pytest.raises(signals.InputError, match=r"1e\+10 samples at 1000 Hz, more than the 1e\+08"):
        vr.base_signal(1e7, 0, flat=(1.0, 20.0, 1.0))


def test_a_still_floor_is_refused_not_reported_nan(tmp_path):
    # SEAT = a_w body / a_w base is undefined on a floor that does not move: refused up
    # front (random.json printed "SEAT": NaN, invalid JSON, before).
    t = np.arange(30001) * 1e-3
    with pytest.raises(signals.InputError, match=r"still.csv: a_base is zero everywhere"):
        signals.read_signal(record(tmp_path, t, 0.0 * t, "still.csv"))
    with pytest.raises(signals.InputError, match=r"--flat: RMS must be finite and > 0, got 0"):
        vr.base_signal(30.0, 0, flat=(1.0, 20.0, 0.0))


def test_a_record_sampled_below_160_hz_is_used_with_a_warning(tmp_path):
    # A 100 Hz logger record: accepted (Wk is applied after resampling up), with a warning
    # that nothing above 50 Hz, under ISO 2631-1's 80 Hz, is in it (it was refused before).
    t = np.arange(3001) * 1e-2
    path = record(tmp_path, t, np.sin(2 * np.pi * 3 * t), "logger.csv")
    with pytest.warns(signals.InputWarning, match=r"logger.csv: sampled at 100 Hz.* 0.5 to 50 Hz"):
        t2, a2, _ = vr.base_signal(30.0, 0, signal=path)
    assert len(t2) == 3001 and t2[-1] == pytest.approx(30.0)
    t = np.arange(30001) * 1e-3  # 1 kHz: no warning
    path = record(tmp_path, t, np.sin(2 * np.pi * 3 * t), "fine.csv")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", signals.InputWarning)
        vr.base_signal(30.0, 0, signal=path)


def test_flat_psd_synthesis_has_its_rms_by_parseval():
    freq, psd = signals.flat_psd(1.0, 20.0, 1.0)
    assert np.trapezoid(psd, freq) == pytest.approx(1.0, rel=1e-12)
    t, a = signals.synthesize(freq, psd, 300.0, 1000.0, seed=4)
    assert t[-1] == pytest.approx(300.0) and len(a) == 300001
    # random phases, deterministic amplitudes: the mean square over the period equals the
    # integral of the PSD (Parseval), to rounding
    assert float(np.mean(a[:-1] ** 2)) == pytest.approx(1.0, rel=1e-9)
    # and its Welch PSD is the flat level inside the band (10 s segments, 59 averages:
    # the estimate scatters by about 1/sqrt(59) = 13 % per bin, 2 % over the band's 190 bins)
    f, s = sps.welch(a, fs=1000.0, nperseg=10000)
    band = (f > 1.5) & (f < 19.5)
    assert float(np.mean(s[band])) == pytest.approx(1.0 / 19.0, rel=3e-2)
    assert float(np.mean(s[(f > 25) & (f < 400)])) < 1e-6 / 19.0


def test_synthesis_is_seeded_and_gaussian():
    freq, psd = signals.flat_psd(1.0, 20.0, 2.0)
    _, a = signals.synthesize(freq, psd, 200.0, 1000.0, seed=11)
    _, b = signals.synthesize(freq, psd, 200.0, 1000.0, seed=11)
    _, c = signals.synthesize(freq, psd, 200.0, 1000.0, seed=12)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    # a sum of 3800 independent random-phase cosines: Gaussian; the kurtosis of a Gaussian
    # is 3 (its estimate from ~ 4000 independent values scatters by about 0.1)
    x = a[:-1] / 2.0
    assert float(np.mean(x ** 4)) == pytest.approx(3.0, abs=0.2)


def test_synthesis_refuses_a_psd_above_nyquist_and_flat_refuses_a_bad_band():
    with pytest.raises(signals.InputError, match="Nyquist"):
        signals.synthesize(np.array([1.0, 600.0]), np.array([1.0, 1.0]), 10.0, 1000.0)
    with pytest.raises(signals.InputError, match="0 < FMIN < FMAX"):
        signals.flat_psd(20.0, 1.0, 1.0)
    assert math.isclose(signals.lowest_frequency(np.array([0.5, 1, 20]), np.array([0.0, 1, 1])), 0.5)
    # a ramp from 0 Hz, and a PSD nonzero at 0 Hz, reach down to their first positive point
    assert signals.lowest_frequency(np.array([0.0, 2, 20]), np.array([0.0, 1, 1])) == 2.0
    assert signals.lowest_frequency(np.array([0.0, 2, 20]), np.array([1.0, 1, 1])) == 2.0
