"""Vibration runs of the FMU: transmissibility, Coulomb lock-up, steady-state detection,
the random a_w of a linear isolator, the command line's files.

Expected values: the exact transmissibility of the linear viscous isolator
|(k + i c w) / (k - m w^2 + i c w)|; Coulomb lock-up (stuck while m |a_base| <= f, so
the body moves with the base, T = 1); sqrt(integral |Wk H|^2 S df) for a linear isolator
on a random floor.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from qzs.vibration import cli, random as vr, signals, simulate, transmissibility as tr
from qzs.vibration import weighting

M, G, C_LIN, X0 = 142.85, 9.82, 31173.0, 0.045  # SPEC 2.2 defaults
B0 = 3366.69
LINEAR_DAMPED = dict(spring_model=3, friction_model=0, c_v=422.0)  # zeta = c / (2 sqrt(k m)) = 0.1


def exact_linear(f, k=C_LIN, m=M, c=422.0):
    w = 2 * math.pi * np.asarray(f, dtype=float)
    return np.abs((k + 1j * c * w) / (k - m * w * w + 1j * c * w))


def test_linear_viscous_isolator_has_the_exact_transmissibility(fmu_copy):
    # below, at and above the natural frequency sqrt(k/m)/(2 pi) = 2.35 Hz
    freqs = [0.7, 2.35, 6.0]
    rows = tr.run(fmu_copy, LINEAR_DAMPED, freqs, [1.0])
    expect = exact_linear(freqs)
    for r, e in zip(rows, expect):
        assert r["steady"]
        # 1e-3: the piecewise-linear input (1 - 8e-5 at 200 samples per period), the
        # sampled peak (1.2e-4), the steady criterion (1e-4) and the FMU's tolerance 1e-8
        assert r["T_rms"] == pytest.approx(e, rel=1e-3)
        assert r["T_peak"] == pytest.approx(e, rel=1e-3)
        assert r["stuck_share"] == 0.0 and r["in_valid_range"] and r["stop_contacts"] == 0
        # relative motion amplitude of the linear system: |H_rel| A / w^2, H_rel = m / (k - m w^2 + i c w)
        w = 2 * math.pi * r["frequency_hz"]
        x_amp = M / abs(C_LIN - M * w * w + 1j * 422.0 * w)
        assert r["x_amplitude"] == pytest.approx(x_amp, rel=1e-3)


@pytest.mark.parametrize("share, locked", [(0.97, True), (1.03, False)])
def test_coulomb_lock_up_below_the_friction_threshold_and_not_above(fmu_copy, share, locked):
    # constant friction f = b0 / 2: stuck while m |a_base| <= f, from equilibrium at rest
    f = B0 / 2
    amplitude = share * f / M  # 11.43 and 12.14 m/s2 around f / m = 11.78
    row = tr.run(fmu_copy, dict(friction_model=1), [2.0], [amplitude])[0]
    if locked:
        assert row["T_rms"] == pytest.approx(1.0, abs=1e-12)  # a_body = a_base at every sample
        assert row["T_peak"] == pytest.approx(1.0, rel=1.2e-4)  # sampled peak of the sine
        assert row["stuck_share"] == 1.0 and row["x_amplitude"] == 0.0 and row["steady"]
    else:
        assert row["stuck_share"] < 1.0 and row["x_amplitude"] > 0.0 and row["steady"]
        # while it slides, friction caps the body's acceleration: m |a_body| = f + |R(x) - m g|,
        # and |R(x) - m g| <= k x_amplitude (a few N against f = 1683 N here): within 0.5 %
        assert row["T_peak"] * amplitude == pytest.approx(f / M, rel=5e-3)
        assert row["T_peak"] < 0.98


def test_undamped_frictionless_isolator_is_never_reported_steady(fmu_copy):
    rows = tr.run(fmu_copy, dict(spring_model=3, friction_model=0, c_v=0.0), [1.0, 4.0], [0.5], backend="fmpy")
    rows += tr.run(fmu_copy, dict(spring_model=3, friction_model=0, c_v=0.0), [1.0, 4.0], [0.5], backend="batch")
    assert [r["steady"] for r in rows] == [False] * 4


def test_random_a_w_of_the_linear_isolator_is_the_frequency_domain_value(fmu_copy):
    duration, seed = 120.0, 3
    values, t, a, run = vr.run(fmu_copy, LINEAR_DAMPED, duration, seed, flat=(1.0, 20.0, 1.0), backend="fmpy")
    freq, psd = signals.flat_psd(1.0, 20.0, 1.0)
    f = np.linspace(1.0, 20.0, 20001)
    s = np.interp(f, freq, psd)
    wk = np.abs(weighting.analogue_response(f))
    expect_body = math.sqrt(np.trapezoid((wk * exact_linear(f)) ** 2 * s, f))
    expect_base = math.sqrt(np.trapezoid(wk ** 2 * s, f))
    # The record is one period of random-phase cosines, so a_w has no statistical
    # scatter; what remains is the start from rest (the body's and the filter's
    # transients, a few seconds of 120) and the 1 kHz linear interpolation (1.3e-3 at
    # 20 Hz): within 1 %.
    assert values["a_w_base"] == pytest.approx(expect_base, rel=1e-2)
    assert values["a_w_body"] == pytest.approx(expect_body, rel=1e-2)
    assert values["SEAT"] == pytest.approx(expect_body / expect_base, rel=1e-2)
    # Parseval over the period; the record's closing sample repeats the first (one in 120 001)
    assert values["rms_base"] == pytest.approx(1.0, rel=1e-4)
    assert values["duration"] == duration and values["seed"] == seed
    assert values["in_valid_range"] and values["stop_contacts"] == 0


def test_the_commands_write_the_spec_files(fmu_copy, tmp_path):
    rows = cli.transmissibility((1.0, 3.0, 3), [0.5], "both", fmu_copy, dict(friction_model=1), tmp_path)
    assert len(rows) == 6
    with open(tmp_path / "transmissibility.csv") as fh:
        table = list(csv.reader(fh))
    assert table[0] == tr.COLUMNS
    assert [r[2] for r in table[1:]] == ["up"] * 3 + ["down"] * 3
    assert (tmp_path / "transmissibility.png").stat().st_size > 0
    values = cli.random(30.0, 5, flat=(1.0, 20.0, 1.0), fmu=fmu_copy, out=tmp_path, backend="fmpy")
    saved = json.loads((tmp_path / "random.json").read_text())
    assert list(saved) == vr.KEYS and saved == pytest.approx(values)
    assert (tmp_path / "random.png").stat().st_size > 0


def test_cli_names_a_bad_file_and_keeps_going_without_a_traceback(fmu_copy, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("frequency_hz, psd\n1, 0.1\n2, -1\n")
    from qzs import cli as qzs_cli

    code = qzs_cli.main(["vibration", "random", "--psd", str(bad), "--duration", "60", "--fmu", str(fmu_copy),
                         "--out", str(tmp_path)])
    assert code == 2
    assert f"{bad}:3: negative psd" in capsys.readouterr().err


def test_cli_prints_a_low_rate_records_warning_and_strict_json(fmu_copy, tmp_path, capsys):
    t = np.arange(3001) * 1e-2  # 30 s at 100 Hz
    path = tmp_path / "logger.csv"
    path.write_text("time, a_base\n" + "".join(f"{ti:.2f}, {np.sin(2 * np.pi * 3 * ti):.6f}\n" for ti in t))
    from qzs import cli as qzs_cli

    code = qzs_cli.main(["vibration", "random", "--signal", str(path), "--duration", "30", "--fmu", str(fmu_copy),
                         "--out", str(tmp_path)])
    assert code == 0
    assert "qzs vibration random: warning: " + str(path) + ": sampled at 100 Hz" in capsys.readouterr().err
    saved = json.loads((tmp_path / "random.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert 0 < saved["SEAT"] < 1.1


def test_the_inputs_a_vibration_run_drives_have_no_second_owner(fmu_copy, tmp_path, capsys):
    # a_base comes from the floor signal; F_ext moves a base mass (m_base > 0), which then
    # does not follow a_base: either would make a run whose floor is not the one asked
    # for (m_base failed deep in the FMU's initialization, a_base was overwritten).
    from qzs import cli as qzs_cli

    base = ["vibration", "random", "--flat", "1", "20", "1", "--duration", "30", "--fmu", str(fmu_copy),
            "--out", str(tmp_path)]
    assert qzs_cli.main(base + ["--set", "a_base=2"]) == 2
    assert "--set a_base: the input the vibration run drives" in capsys.readouterr().err
    assert qzs_cli.main(base + ["--set", "m_base=10"]) == 2
    assert "m_base = 10 kg: a vibration run prescribes the floor's motion" in capsys.readouterr().err
    with pytest.raises(signals.InputError, match="F_ext is the input a vibration run drives"):
        simulate.start_values({"F_ext": 0.0})
    with pytest.raises(SystemExit) as e:  # a design question's usage error: before any run
        qzs_cli.main(["design", "--energy", "2000", "--objective", "SEAT", "--vibration-flat", "1", "20", "1",
                      "--set", "m_base=10", "--fmu", str(fmu_copy), "--out", str(tmp_path)])
    assert e.value.code == 2
    assert "--objective SEAT: m_base = 10 kg" in capsys.readouterr().err


def test_transmissibility_refuses_a_fractional_number_of_frequencies(fmu_copy, tmp_path, capsys):
    from qzs import cli as qzs_cli

    code = qzs_cli.main(["vibration", "transmissibility", "--freq", "1", "5", "2.5", "--amplitude", "1",
                         "--fmu", str(fmu_copy), "--out", str(tmp_path)])
    assert code == 2  # it ran 2 frequencies before, silently
    assert "--freq: N = 2.5 is not a whole number" in capsys.readouterr().err


def test_simulate_signal_starts_at_rest_in_equilibrium_under_the_first_sample(fmu_copy):
    # a constant a_base: the body stays where it starts, at the equilibrium under it
    a = np.full(101, 2.0)
    out = simulate.simulate_signal(fmu_copy, dict(spring_model=3, friction_model=0), 1e-3, a, ["x", "v"],
                                   backend="fmpy")
    x_eq = M * (G - 2.0) / C_LIN - X0  # R(x) = c_lin (x + x0) = m (g - a_base)
    np.testing.assert_allclose(out["x"], x_eq, atol=1e-12)
    np.testing.assert_allclose(out["v"], 0.0, atol=1e-12)


@pytest.mark.parametrize("friction_model", [1, 2])
def test_batch_runner_and_fmpy_backends_agree(fmu_copy, friction_model):
    # The same calls (setReal, setRealInputDerivatives order 1, doStep per sample) from
    # Rust and from fmpy: the same trajectory to the integrator's rounding. Constant
    # friction (1) sticks and slips; variable friction (2) slides, with its kinks at x = 0.
    freq, psd = signals.flat_psd(1.0, 20.0, 1.0)
    _, a = signals.synthesize(freq, psd, 20.0, 1000.0, seed=2)
    names = ["a_body", "x", "stuck", "x_max", "x_min", "stop_contacts", "in_valid_range"]
    params = dict(friction_model=friction_model)
    batch = simulate.simulate_signal(fmu_copy, params, 1e-3, a, names, backend="batch")
    ref = simulate.simulate_signal(fmu_copy, params, 1e-3, a, names, backend="fmpy")
    for name in names:
        # 1e-9 of the signal's scale (a_body ~ 1 m/s2, x ~ 0.03 m): rounding, not a model difference
        np.testing.assert_allclose(batch[name], ref[name], rtol=0, atol=1e-9, err_msg=name)
    # and the transmissibility rows from rest by both paths
    rows_b = tr.run(fmu_copy, params, [1.5], [0.5], backend="batch")
    rows_f = tr.run(fmu_copy, params, [1.5], [0.5], backend="fmpy")
    for rb, rf in zip(rows_b, rows_f):
        assert rb["steady"] == rf["steady"]
        for key in ("T_rms", "T_peak", "x_amplitude", "stuck_share"):
            assert rb[key] == pytest.approx(rf[key], rel=1e-9, abs=1e-12), key


def test_free_vibration_whose_period_divides_the_block_is_not_steady(fmu_copy):
    # An undamped linear isolator tuned to exactly 2 Hz (c_lin = m (2 pi 2)^2, x0 = m g / c_lin)
    # forced at 20 Hz: its free vibration repeats every 1 s block, so block statistics
    # would agree; the motion does not repeat with the 20 Hz period, so it is not steady.
    c_lin = M * (2 * math.pi * 2.0) ** 2
    params = dict(spring_model=3, friction_model=0, c_v=0.0, c_lin=c_lin, x0=M * G / c_lin)
    assert tr.plan(20.0).periods_per_block == 20  # 1 s blocks
    row = tr.run(fmu_copy, params, [20.0], [0.5], backend="batch")[0]
    assert row["steady"] is False
