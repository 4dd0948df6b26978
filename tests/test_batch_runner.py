"""The batch runner (batch/, qzs/batch.py) against fmpy: on 10^4 random
scenarios (the three spring models, the three friction models, a base mass with its
force port, end stops, equilibrium starts, half-sine pulses, three tolerances) its
results are fmpy's (qzs/sweep.py's FmuRunner, the same FMI calls through
fmpy), bit for bit; a table with 1 % bad rows (parameters out of range, a base mass
without F_ext, a tolerance the FMU refuses, a step that cannot go on) completes, and
exactly those rows carry an error with the FMU's own message, the same text as fmpy's
runner reports; the good rows are what they are without the bad ones."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from qzs import batch as qb
from qzs import cli
from qzs import sweep as qs
from qzs.studies import montecarlo, optimize, question

G = 9.82


@pytest.fixture(scope="module")
def fmu_copy(fmu_file, tmp_path_factory):
    """A private copy: the FMU in target/ may be rebuilt while the tests run."""
    path = tmp_path_factory.mktemp("fmu") / "QzsIsolator.fmu"
    shutil.copyfile(fmu_file, path)
    return path


@pytest.fixture(scope="module")
def native(fmu_copy):
    return qb.BatchRunner(fmu_copy)


@pytest.fixture(scope="module")
def fmpy_runner(fmu_copy):
    return qs.FmuRunner(fmu_copy)


def random_scenarios(n, seed):
    """n scenarios over the design space: every spring and friction model, a third
    with a base mass (force port: F_ext holds the system at rest, as it must be set),
    end stops, equilibrium starts, 2 % half-sine shocks, three tolerances."""
    rng = np.random.default_rng(seed)
    m = rng.uniform(80.0, 200.0, n)
    m_base = np.where(rng.random(n) < 1 / 3, rng.uniform(20.0, 400.0, n), 0.0)
    energy = rng.uniform(200.0, 4000.0, n)
    pulse = rng.random(n) < 0.02
    df = pd.DataFrame(dict(
        spring_model=rng.integers(1, 4, n),
        friction_model=rng.integers(0, 3, n),
        m=m,
        b0=rng.uniform(500.0, 5000.0, n),
        x_star=rng.uniform(0.05, 0.6, n),
        c_v=np.where(rng.random(n) < 0.3, rng.uniform(0.0, 400.0, n), 0.0),
        v_start=np.where(pulse, 0.0, np.sqrt(2.0 * energy / m)),
        m_base=m_base,
        F_ext=np.where(m_base > 0, -(m + m_base) * G, np.nan),
        end_stops=rng.random(n) < 0.2,
        start_in_equilibrium=pulse | (rng.random(n) < 0.05),
        pulse_peak=np.where(pulse, rng.uniform(-30.0, -5.0, n) * G, np.nan),
        pulse_duration=np.where(pulse, rng.uniform(0.004, 0.02, n), np.nan),
        tolerance=rng.choice([1e-6, 1e-8, 1e-10], n),
        stop_time=rng.uniform(0.3, 1.5, n),
    ))
    return df


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def test_ten_thousand_random_scenarios_equal_fmpy_bit_for_bit(native, fmpy_runner):
    table = random_scenarios(10_000, seed=21)
    assert set(table["spring_model"]) == {1, 2, 3} and set(table["friction_model"]) == {0, 1, 2}
    assert (table["m_base"] > 0).sum() > 3000 and table["pulse_peak"].notna().sum() > 100
    want = qs.run_local(table, runner=fmpy_runner)
    got = native.run(table)
    assert list(got.columns) == list(want.columns)
    assert (want["status"] == "ok").mean() > 0.99, want.loc[want["status"] != "ok", "error"].head().tolist()
    assert list(got["status"]) == list(want["status"])
    assert list(got["error"]) == list(want["error"])
    ok = (want["status"] == "ok").to_numpy()
    for name, _ in native.plan.reals:
        same = bits(got[name])[ok] == bits(want[name])[ok]
        assert same.all(), (name, np.flatnonzero(~same)[:5], got[name][ok][~same][:3], want[name][ok][~same][:3])
    for name in [n for n, _ in native.plan.booleans + native.plan.integers]:
        assert got[name].equals(want[name]), name
    # Every output of the FMU's table is compared, and the table varies: the runs are
    # no copies of one another.
    assert len(native.plan.reals) >= 15 and got.loc[ok, "x_max"].nunique() > 9_000
    pd.testing.assert_frame_equal(got, want)


def bad_table(n=1000, seed=7):
    """A random table with 1 % bad rows; returns (table, {row: what the FMU must say})."""
    table = random_scenarios(n, seed)
    table["stop_time"] = 0.5
    rng = np.random.default_rng(seed)
    bad_rows = sorted(rng.choice(n, size=n // 100, replace=False))
    kinds = [
        (dict(b0=-5.0), "parameter b0 = -5 is out of range"),
        (dict(m=-1.0), "parameter m = -1 is out of range"),
        (dict(x_star=0.0), "x_star"),
        (dict(m_base=50.0, F_ext=np.nan), "F_ext"),
        (dict(tolerance=1e-20), "tolerance"),
        # An undamped linear isolator ringing for 10^4 s: the step budget of one
        # fmi2DoStep runs out (fmi2Discard).
        (dict(spring_model=3, friction_model=0, c_v=0.0, m_base=0.0, F_ext=np.nan, end_stops=False,
              pulse_peak=np.nan, pulse_duration=np.nan, tolerance=1e-10, stop_time=1e4), "fmi2DoStep"),
    ]
    expect = {}
    for k, row in enumerate(bad_rows):
        change, words = kinds[k % len(kinds)]
        for col, value in change.items():
            table.loc[row, col] = value
        expect[row] = words
    return table, expect


def test_one_percent_bad_rows_are_marked_exactly_with_the_fmus_message(native, fmpy_runner):
    table, expect = bad_table()
    got = native.run(table)
    bad = sorted(np.flatnonzero(got["status"] != "ok"))
    assert bad == sorted(expect), (bad, sorted(expect))
    for row, words in expect.items():
        text = got["error"][row]
        assert "[FMU log: " in text and words in text, (row, text)
        assert got[["x_max", "a_body_peak"]].iloc[row].isna().all()
    # The same rows, the same words, as fmpy's runner says them.
    want = qs.run_local(table.iloc[sorted(expect)], runner=fmpy_runner)
    assert list(want["error"]) == [got["error"][r] for r in sorted(expect)]
    # The good rows are what they are in a table without the bad ones: the instance
    # recovered after each failure.
    good = [r for r in range(len(table)) if r not in expect]
    alone = native.run(table.iloc[good])
    assert (alone["status"] == "ok").all()
    for name, _ in native.plan.reals:
        assert (bits(got[name].iloc[good]) == bits(alone[name])).all(), name


def test_an_fmu_that_cannot_be_instantiated_fails_the_batch_with_its_message(native):
    """A wrong GUID: fmi2Instantiate returns NULL; the whole batch is refused, with the
    FMU's message (fmpy's runner raises at instantiation too)."""
    wrong = qb.BatchRunner.__new__(qb.BatchRunner)
    wrong.__dict__.update(native.__dict__)
    wrong.guid = b"{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(qb.BatchError, match="cannot instantiate.*FMU log: .*[Gg][Uu][Ii][Dd]"):
        wrong.run(pd.DataFrame(dict(b0=[3000.0])))


def test_the_native_backend_on_dask_equals_the_fmpy_backend(fmu_copy):
    from distributed import Client

    table = random_scenarios(300, seed=3)
    table.loc[5, "b0"] = -1.0
    with Client(qs.local_cluster(n_workers=2, threads_per_worker=1, processes=False)) as client:
        nat = qs.run_sweep(table, fmu_copy, client=client, backend="native", batch_size=64, progress=False)
        via_fmpy = qs.run_sweep(table, fmu_copy, client=client, backend="fmpy", batch_size=64, progress=False)
    pd.testing.assert_frame_equal(nat, via_fmpy)
    assert nat["status"][5] == "error" and "b0 = -1" in nat["error"][5]
    assert (nat["status"] == "ok").sum() >= 295


# ---------------------------------------------------------------------------
# The studies on the batch runner: montecarlo and optimize
# ---------------------------------------------------------------------------

def test_order_statistic_interval_holds_the_true_quantile():
    """The distribution-free 95 % interval of a quantile covers the true one about
    95 % of the time (here: P95 of a standard normal, 200 draws of 2000 samples)."""
    from statistics import NormalDist

    true = NormalDist().inv_cdf(0.95)
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(200):
        lo, hi = montecarlo.order_statistic_interval(np.sort(rng.normal(size=2000)), 0.95)
        hits += lo <= true <= hi
    assert 0.90 <= hits / 200 <= 0.99, hits


def test_a_parameters_samples_do_not_depend_on_the_others(fmu_copy):
    plan = qs.plan_for(fmu_copy)
    b0 = montecarlo.parse_distribution("b0=normal:3366.69:67", plan)
    alone, _ = montecarlo.mc_table([b0], {}, 1000, 3, plan)
    both, derived = montecarlo.mc_table([montecarlo.parse_distribution("energy=uniform:1800:2200", plan), b0], {}, 1000, 3, plan)
    assert (alone["b0"] == both["b0"]).all()
    # energy sets v_start with the FMU's m (142.85 kg): E = m v^2 / 2.
    assert np.allclose(0.5 * 142.85 * both["v_start"] ** 2, derived["energy"], rtol=1e-12)
    for bad in ("b0=normal:1:0", "b0=uniform:2:1", "nosuch=normal:1:1", "friction_model=normal:1:1", "b0=gauss:1:1"):
        with pytest.raises(question.UsageError):
            montecarlo.parse_distribution(bad, plan)


def test_montecarlo_quantiles_are_the_samples_quantiles(fmu_copy, tmp_path):
    out = tmp_path / "montecarlo_samples.parquet"
    argv = ["montecarlo", "--fmu", str(fmu_copy), "--threads", "--workers", "2", "--no-progress", "--samples", "600",
            "--param", "b0=normal:3366.69:67", "--param", "energy=uniform:1800:2200", "--seed", "4",
            "--out", str(tmp_path), "--tolerance", "1e-6"]
    status, summary = montecarlo.run_montecarlo(cli.build_parser().parse_args(argv))
    assert status == 0 and summary["ok"] == 600
    table = qs.read_table(out)
    # The quantiles are those of the runs that stayed in the valid range only, the
    # share of the others beside them (the paper's design leaves the tanh fit's range
    # on most rebounds, so the two populations differ).
    inside = table["in_valid_range"].astype(bool)
    assert 0 < inside.sum() < len(table)
    peak = np.maximum(table["F_base_max"].abs(), table["F_base_min"].abs())
    for name, values in (("a_body_peak", table["a_body_peak"]), ("x_max", table["x_max"]), ("F_base_peak", peak)):
        q = summary["metrics"][name]["quantiles"]
        # The same numbers by numpy: rel 1e-12 leaves room for nothing but rounding.
        assert q["P95"]["value"] == pytest.approx(np.quantile(values[inside], 0.95), rel=1e-12)
        assert q["P95"]["ci95"][0] <= q["P95"]["value"] <= q["P95"]["ci95"][1]
    assert summary["valid"] == inside.sum() and summary["invalid"] == (~inside).sum()
    assert summary["invalid_share"] == pytest.approx((~inside).mean(), rel=1e-12)
    # The stroke grows with the impact energy: the strongest sensitivity of x_max.
    assert summary["sensitivity"]["energy"]["x_max"] > 0.9
    for name in ("montecarlo.md", "montecarlo.json", "montecarlo_hist.png", "montecarlo_sensitivity.png"):
        assert (tmp_path / name).exists(), name


def test_differential_evolution_matches_or_beats_the_grid_and_is_feasible(fmu_copy, tmp_path):
    argv = ["optimize", "--fmu", str(fmu_copy), "--mass", "50", "--drop-height", "0.3", "0.6", "2",
            "--stroke-limit", "0.3", "--b0", "600", "2400", "5", "--x-star", "0.02", "0.28", "5",
            "--maxiter", "8", "--popsize", "8", "--tolerance", "1e-6", "--out", str(tmp_path)]
    status, summary = optimize.run_optimize(cli.build_parser().parse_args(argv))
    assert status == 0 and summary["de"]["feasible"], summary["de"]
    assert summary["grid"] is not None
    assert summary["de"]["worst_case"] <= summary["grid"]["worst_case"] * (1 + 1e-9)
    assert 600 <= summary["de"]["b0"] <= 2400 and 0.02 <= summary["de"]["x_star"] <= 0.28
    assert (tmp_path / "optimize.md").exists()


# ---------------------------------------------------------------------------
# Every array's length is checked, in Python and in the library
# ---------------------------------------------------------------------------

def test_arrays_shorter_than_the_table_are_refused_by_name(native):
    """4 rows with 1-element stop times or tolerances (or short pulse arrays): a
    ValueError naming the array; before, rows 1-3 ran with values read past its end."""
    names = ["b0", "m"]
    values = np.tile([3000.0, 142.85], (4, 1))
    four, one = np.full(4, 0.5), np.full(1, 0.5)
    tol = np.full(4, 1e-6)
    for kwargs, words in [
        (dict(stop_times=one, tolerances=tol), "stop_times has shape (1,) but 4 rows"),
        (dict(stop_times=four, tolerances=tol[:1]), "tolerances has shape (1,) but 4 rows"),
        (dict(stop_times=four, tolerances=tol, pulse_peaks=np.full(4, -50.0), pulse_durations=np.full(3, 0.01)),
         "pulse_durations has shape (3,)"),
        (dict(stop_times=four, tolerances=tol, pulse_peaks=np.full(2, -50.0), pulse_durations=np.full(4, 0.01)),
         "pulse_peaks has shape (2,)"),
        (dict(stop_times=four, tolerances=tol, pulse_peaks=np.full(4, -50.0)), "give both or neither"),
    ]:
        with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
            native.run_arrays(names, values, **kwargs)
    with pytest.raises(ValueError, match=r"values has shape \(4, 2\) but 3 names"):
        native.run_arrays(names + ["x_star"], values, four, tol)
    # The same arrays, right: every row runs.
    out, status, failed = native.run_arrays(names, values, four, tol)
    assert (status == 0).all() and not failed and out.shape == (4, len(native.output_names))


def test_the_library_checks_each_length_itself(native):
    """A spec whose stop_times claims 1 element for 4 rows, passed past the Python
    checks: the library refuses the batch (bad argument, naming the array and both
    lengths) and runs nothing."""
    values = np.tile([3000.0], (4, 1))
    spec = native._spec(["b0"], values, 4)
    stop = np.full(4, 0.5)
    tol = np.full(4, 1e-6)
    spec.stop_times, spec.stop_times_len = qb._arg(stop[:1], qb.ctypes.c_double)
    spec.tolerances, spec.tolerances_len = qb._arg(tol, qb.ctypes.c_double)
    spec.steps = 1
    outputs, status, messages = native._results(spec, 4)
    status[:] = 77
    with pytest.raises(qb.BatchError, match="bad argument: stop_times has 1 elements but n_rows needs 4"):
        native._call(spec, outputs, status, messages)
    assert (status == 77).all()


# ---------------------------------------------------------------------------
# Input signals: BatchRunner.run_signal
# ---------------------------------------------------------------------------

# The linear viscous isolator: c_lin 31173 N/m (the FMU's default reference spring),
# m 142.85 kg, c_v for a damping ratio of 0.2 (c = 2 zeta sqrt(k m) = 844 N s/m), so
# that the transient has decayed by e^-(zeta w_n t) < 1e-9 after 8 s.
LINEAR = dict(spring_model=3, friction_model=0, c_lin=31173.0, m=142.85, c_v=844.0, start_in_equilibrium=True)


def sine_fit(t, y, w):
    """Amplitude of the component of y(t) at w (least squares on sin, cos, 1)."""
    a = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c = np.linalg.lstsq(a, y, rcond=None)[0]
    return float(np.hypot(c[0], c[1]))


def test_a_sine_through_the_linear_isolator_has_the_exact_transmissibility(native):
    """|a_body| / |a_base| at steady state = |(k + i c w) / (k - m w^2 + i c w)|, to
    1e-3 (the piecewise-linear input differs from the sine by (w dt)^2 / 12 < 3e-4 at
    the highest frequency here, 8 Hz at dt = 1 ms; the FMU runs at tolerance 1e-9)."""
    k, m, c = LINEAR["c_lin"], LINEAR["m"], LINEAR["c_v"]
    freqs = np.array([0.8, 2.0, 2.35, 3.5, 8.0])  # Hz; the natural frequency is 2.35 Hz
    dt, t_end = 1e-3, 12.0
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    w = 2 * np.pi * freqs
    signal = np.sin(np.outer(w, t))  # 1 m/s2, one per row
    params = pd.DataFrame([LINEAR] * len(freqs))
    run = native.run_signal(params, signal, dt, tolerance=1e-9)
    assert run.ok.all(), run.errors
    assert run.traces["a_body"].shape == (len(freqs), len(t)) and (run.time == t).all()
    late = t >= 8.0
    for i, wi in enumerate(w):
        # An integer number of periods in the fit window.
        periods = int((t_end - 8.0) * freqs[i])
        win = late & (t <= 8.0 + periods / freqs[i] + dt / 2)
        got = sine_fit(t[win], run.traces["a_body"][i, win], wi) / sine_fit(t[win], signal[i, win], wi)
        exact = abs((k + 1j * c * wi) / (k - m * wi ** 2 + 1j * c * wi))
        assert got == pytest.approx(exact, rel=1e-3), (freqs[i], got, exact)
    # No friction: never stuck.
    assert (run.traces["stuck"] == 0).all()


def fmpy_signal_loop(fmu_path, params, signal, dt, names, tolerance):
    """The calls of run_signal, one by one through fmpy's FMU2Slave: the parameters,
    a_base = s_0, setup and initialization, then per sample setReal of s_k, the
    traces, setRealInputDerivatives (order 1, the slope to the next sample), doStep."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu_path))
    v = {x.name: x for x in md.modelVariables}
    unzip = fmpy.extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="fmpy")
    fmu.instantiate()
    n = len(signal)
    a_vr = v["a_base"].valueReference
    reals = [v[x].valueReference for x in names if v[x].type == "Real"]
    bools = [v[x].valueReference for x in names if v[x].type == "Boolean"]
    out = {x: np.empty(n) for x in names}
    for name, value in params.items():
        kind = v[name].type
        if kind == "Real":
            fmu.setReal([v[name].valueReference], [float(value)])
        elif kind == "Integer":
            fmu.setInteger([v[name].valueReference], [int(value)])
        else:
            fmu.setBoolean([v[name].valueReference], [bool(value)])
    fmu.setReal([a_vr], [float(signal[0])])
    fmu.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=(n - 1) * dt)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(n):
        if k > 0:
            fmu.setReal([a_vr], [float(signal[k])])
        r = fmu.getReal(reals)
        b = fmu.getBoolean(bools)
        for name, x in zip([x for x in names if v[x].type == "Real"], r):
            out[name][k] = x
        for name, x in zip([x for x in names if v[x].type == "Boolean"], b):
            out[name][k] = 1.0 if x else 0.0
        if k + 1 < n:
            fmu.setRealInputDerivatives([a_vr], [1], [(signal[k + 1] - signal[k]) / dt])
            fmu.doStep(k * dt, (k + 1) * dt - k * dt)
    fmu.terminate()
    fmu.freeInstance()
    return out


@pytest.mark.parametrize("friction_model", [0, 1, 2])
def test_run_signal_equals_fmpys_loop_of_the_same_calls_bit_for_bit(native, fmu_copy, friction_model):
    """A random 1 kHz floor (2 s, 5 m/s2 RMS) through the three friction models: the
    traces of run_signal are those of fmpy's FMU2Slave making the same calls, bit for
    bit (constant friction sticks and slips many times here)."""
    rng = np.random.default_rng(11 + friction_model)
    dt, n = 1e-3, 2001
    signal = 5.0 * rng.standard_normal(n)
    params = dict(friction_model=friction_model, start_in_equilibrium=True)
    names = ("a_body", "x", "stuck")
    run = native.run_signal(pd.DataFrame([params]), signal, dt, outputs=names, tolerance=1e-6)
    assert run.ok.all(), run.errors
    want = fmpy_signal_loop(fmu_copy, params, signal, dt, names, 1e-6)
    for name in names:
        assert (bits(run.traces[name][0]) == bits(want[name])).all(), name
    if friction_model == 1:
        stuck = run.traces["stuck"][0]
        assert 0 < stuck.mean() < 1 and np.count_nonzero(np.diff(stuck)) > 20


def test_run_signal_checks_its_arguments(native):
    params = pd.DataFrame(dict(b0=[3000.0, 3100.0]))
    good = np.zeros(11)
    for kwargs, words in [
        (dict(signal=np.zeros((3, 11))), r"signal has shape \(3, 11\) but 2 rows"),
        (dict(signal=np.zeros(1)), "signal has 1 samples"),
        (dict(signal=np.r_[good[:5], np.nan, good[6:]]), r"signal\[5\] = nan is not finite"),
        (dict(signal=good, dt=0.0), "dt = 0.0 must be finite and > 0"),
        (dict(signal=good, stop_time=0.0105), "stop_time = 0.0105 s is not a multiple"),
        (dict(signal=good, stop_time=0.02), "stop_time = 0.02 s is not a multiple"),
        (dict(signal=good, tolerance=[1e-6]), r"tolerances has shape \(1,\) but 2 rows"),
        (dict(signal=good, outputs=("a_body", "nosuch")), "no Real, Integer or Boolean variable 'nosuch'"),
    ]:
        kwargs.setdefault("dt", 1e-3)
        with pytest.raises(ValueError, match=words):
            native.run_signal(params, **kwargs)
    with pytest.raises(ValueError, match="a_base"):
        native.run_signal(pd.DataFrame(dict(a_base=[1.0])), good, 1e-3)
    # A stop time within the signal uses its first samples; a row that fails keeps
    # its place, NaN, with the FMU's message.
    run = native.run_signal(pd.DataFrame(dict(b0=[3000.0, -1.0])), good, 1e-3, stop_time=0.005)
    assert run.time.shape == (6,) and list(run.status != 0) == [False, True]
    assert np.isnan(run.traces["x"][1]).all() and np.isfinite(run.traces["x"][0]).all()
    assert "b0 = -1" in run.errors[1]
