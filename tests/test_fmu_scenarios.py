"""Scenario tests against the built FMU: SPEC section 4 numbers, an independent
tight-tolerance reference, communication-step independence, physics consistency of the
outputs, the energy series and the half-sine shock."""

from __future__ import annotations

import math

import numpy as np
import pytest

from example_scripts import load
from qzs import fmu as H


# ---------------------------------------------------------------- SPEC section 4, case 2

@pytest.mark.parametrize("key,label,paper,unit", H.CASE2_ROWS, ids=[r[0] for r in H.CASE2_ROWS])
def test_case2_matches_paper_within_2_percent(case2, key, label, paper, unit):
    _, q = case2
    assert math.isfinite(q[key]), f"{label} not found in the result"
    assert abs(H.rel_diff(q[key], paper)) <= 0.02, \
        f"{label}: FMU {q[key]:.6g} {unit}, paper {paper} {unit}"


@pytest.mark.parametrize("key", [r[0] for r in H.CASE2_ROWS] + ["t_x_max", "t_x_2"])
def test_case2_matches_tight_tolerance_reference(case2, case2_reference, key):
    """The FMU (tolerance 1e-8) against scipy DOP853 at rtol 1e-12 (qzs.reference)."""
    _, q = case2
    # Achieved: at most 5.3e-8 relative (v_zero_up; the velocities at the crossings are
    # read off the 1e-4 s output grid), 4e-10 m on the stops, 2.4e-11 s on their times.
    # Bounds: 2e-7 relative, and 2e-9 absolute for the values near zero.
    assert q[key] == pytest.approx(case2_reference[key], rel=2e-7, abs=2e-9)


def test_case2_first_oscillation_shape(case2):
    _, q = case2
    assert not q["stuck_at_x2"]
    assert q["x_2"] < 0.0  # returns above the neutral position
    assert q["x_min_output"] == pytest.approx(q["x_2"], abs=1e-7)
    assert q["x_max_sampled"] == pytest.approx(q["x_max"], abs=1e-7)
    assert q["t_x_star_down"] < q["t_x_max"] < q["t_x_star_up"] < q["t_zero_up"] < q["t_x_2"]


# ---------------------------------------------------------------- SPEC section 4, case 1

def test_case1_x_max_from_eq4(case1):
    _, q = case1
    assert q["x_max"] == pytest.approx(H.CASE1_PAPER_X_MAX, rel=0.005)


def test_case1_eq8_hysteresis_balance(case1):
    _, q = case1
    assert q["eq8_balance"] == pytest.approx(H.IMPACT_ENERGY, rel=0.03)


def test_case1_against_reference(case1):
    from qzs.reference import reference_first_oscillation

    ref, _ = reference_first_oscillation(H.CASE1_START_VALUES, stop_time=2.0)
    _, q = case1
    for key in ("x_max", "x_2", "F_x2", "E_x2", "v_x_star_down", "v_x_star_up", "v_zero_up"):
        # Achieved: at most 9.9e-8 relative (x_2 = -0.0088 m: 8.7e-10 m); as case 2.
        assert q[key] == pytest.approx(ref[key], rel=2e-7, abs=2e-9), key


def test_case1_ends_stuck_in_static_balance(case1):
    res, _ = case1
    p = H.full_parameters(H.CASE1_START_VALUES)
    assert bool(res["stuck"][-1])
    assert res["v"][-1] == 0.0
    x = res["x"][-1]
    net = p["m"] * p["g"] - H.restoring_force(x, p)
    assert abs(net) <= p["b0"] / 2 + 1e-9
    # stuck: the friction force is whatever balances the rest
    assert res["F_friction"][-1] == pytest.approx(net, abs=1e-6)
    # and the reported x does not move while stuck
    stuck = res["stuck"].astype(bool)
    assert np.all(res["v"][stuck] == 0.0)
    assert np.ptp(res["x"][stuck][-100:]) == 0.0


# ---------------------------------------------------------------- communication step

def test_results_do_not_depend_on_output_interval():
    fine = H.simulate(stop_time=2.0, output_interval=1e-3)
    coarse = H.simulate(stop_time=2.0, output_interval=1e-2)
    idx = np.searchsorted(fine["time"], coarse["time"])
    assert np.allclose(fine["time"][idx], coarse["time"], atol=1e-12, rtol=0)
    # The integrator's grid does not depend on the communication points, so the
    # results are not just close: they are the same numbers.
    for name in ("x", "v", "E_dissipated", "x_max", "x_min", "a_body_max", "a_body_min",
                 "F_base_max", "F_base_min", "a_body_peak", "sliding"):
        assert np.array_equal(fine[name][idx], coarse[name]), \
            f"{name}: 1e-3 and 1e-2 s steps differ by {np.max(np.abs(fine[name][idx] - coarse[name])):.3g}"


def test_tolerance_is_the_integrator_tolerance():
    """SPEC 2: the tolerance of fmi2SetupExperiment is the internal relative tolerance:
    the error against the rtol 1e-12 reference shrinks with it."""
    from qzs.reference import reference_first_oscillation

    _, ref = reference_first_oscillation(stop_time=2.0, output_interval=1e-2)
    err = {}
    for tol in (1e-5, 1e-8, 1e-11):
        res = H.simulate(stop_time=2.0, output_interval=1e-2, relative_tolerance=tol,
                         output=["x"])
        err[tol] = np.max(np.abs(res["x"] - ref["x"]))
    assert err[1e-8] < 1e-6
    assert err[1e-11] < 1e-8
    assert err[1e-11] < err[1e-8] / 30 < err[1e-5] / 900


def test_variable_communication_steps():
    """A run with irregular communication points (fmpy input events) lands on the same
    trajectory as the regular one."""
    regular = H.simulate(stop_time=1.0, output_interval=1e-2, output=["x", "v"])
    t_ev = np.array([0.0, 0.0137, 0.0137, 0.3333, 0.3333, 0.71, 0.71, 1.0])
    sig = np.zeros(len(t_ev), dtype=[("time", float), ("a_base", float)])
    sig["time"] = t_ev  # all-zero input with repeated times: extra communication points
    irregular = H.simulate(stop_time=1.0, output_interval=1e-2, input=sig, output=["x", "v"])
    assert len(irregular) > len(regular)
    for name in ("x", "v"):
        on_grid = np.interp(regular["time"], irregular["time"], irregular[name])
        common = np.isin(np.round(regular["time"], 9), np.round(irregular["time"], 9))
        assert np.max(np.abs(on_grid[common] - regular[name][common])) < 1e-6


# ---------------------------------------------------------------- output consistency

def test_outputs_are_consistent_along_the_run(case2):
    res, _ = case2
    p = H.full_parameters()
    m, g = p["m"], p["g"]
    R = H.restoring_force(res["x"], p)
    assert np.allclose(res["F_spring"], R, rtol=1e-9, atol=1e-6)
    assert np.allclose(res["F_base"], res["F_spring"] + res["F_friction"] + p["c_v"] * res["v"],
                       rtol=1e-9, atol=1e-6)
    sliding = res["v"] != 0
    f = H.friction_level(res["x"], p)
    assert np.allclose(res["F_friction"][sliding], (np.sign(res["v"]) * f)[sliding],
                       rtol=1e-9, atol=1e-6)
    # a_body = a_base + x'' with a_base = 0
    acc = (m * g - res["F_spring"] - res["F_friction"] - p["c_v"] * res["v"]) / m
    assert np.allclose(res["a_body"][sliding], acc[sliding], rtol=1e-9, atol=1e-7)
    assert np.all(np.diff(res["E_dissipated"]) >= -1e-9)
    assert np.all(res["x_max"] >= np.maximum.accumulate(res["x"]) - 1e-12)
    assert np.all(res["x_min"] <= np.minimum.accumulate(res["x"]) + 1e-12)
    assert np.all(res["a_body_peak"] >= np.maximum.accumulate(np.abs(res["a_body"])) - 1e-9)


@pytest.mark.parametrize("c_v", [0.0, 250.0])
def test_energy_balance(c_v):
    """KE0 + m*g*x - (U(x) - U(0)) - KE = E_dissipated at every sample (a_base = 0)."""
    p = H.full_parameters({"c_v": c_v})
    res = H.simulate({"c_v": c_v}, stop_time=2.0, output_interval=1e-3)
    m, g, h, k, d, a, x0 = (p[n] for n in ("m", "g", "h", "k", "d", "a", "x0"))

    def U(x):
        s = x + x0
        return h / k * np.log(np.cosh(k * s + d)) - a * s

    x, v = res["x"], res["v"]
    balance = 0.5 * m * p["v_start"] ** 2 + m * g * x - (U(x) - U(0.0)) - 0.5 * m * v ** 2
    # Achieved: 1.7e-5 J (c_v = 0) and 1.1e-5 J (c_v = 250) out of ~2000 J, i.e. ~1e-8
    # relative: the integrator's tolerance. Bound 5e-5 J.
    assert np.max(np.abs(balance - res["E_dissipated"])) < 5e-5


def test_linear_spring_without_friction_is_harmonic():
    sv = {"spring_model": 3, "friction_model": 0}
    p = H.full_parameters(sv)
    res = H.simulate(sv, stop_time=1.0, output_interval=1e-3, output=["x", "v", "F_spring"])
    m, g, c, x0, v0 = p["m"], p["g"], p["c_lin"], p["x0"], p["v_start"]
    w = math.sqrt(c / m)
    x_eq = m * g / c - x0
    t = res["time"]
    x = x_eq * (1 - np.cos(w * t)) + v0 / w * np.sin(w * t)
    assert np.max(np.abs(res["x"] - x)) < 1e-6
    assert np.allclose(res["F_spring"], c * (res["x"] + x0), rtol=1e-12, atol=1e-6)


def test_spring_models_static_probe():
    xs = np.linspace(-0.1, 0.9, 21)
    for model in (1, 2, 3):
        sv = {"spring_model": model}
        fmu = H.probe_spring_force(xs, sv)
        formula = H.restoring_force(xs, H.full_parameters(sv))
        assert np.allclose(fmu, formula, rtol=1e-9, atol=1e-6), H.SPRING_MODELS[model]
    # SPEC: the geometric model has a plateau near h - a = 3197.88 N for 0.2 < x + x0 < 0.5
    sv = {"spring_model": 2, "x0": 0.0}
    plateau = H.probe_spring_force(np.linspace(0.2, 0.5, 7), sv)
    assert np.all(np.abs(plateau - 3197.88) < 0.05 * 3197.88), plateau


# ---------------------------------------------------------------- energy series

def test_energy_series_x2_varies_little():
    run_energy = load("energy_series").run_energy

    q = {e: run_energy(e, output_interval=1e-3, stop_time=2.5)[2] for e in (1000.0, 2000.0, 4000.0)}
    x2 = np.array([q[e]["x_2"] for e in q])
    xm = np.array([q[e]["x_max"] for e in q])
    f2 = np.array([q[e]["F_x2"] for e in q])
    assert np.all(np.isfinite(x2)) and np.all(x2 < 0), x2
    # The 2000 J run is paper case 2: x_2 = -0.1100337887 m in the rtol 1e-12 scipy
    # reference (qzs.reference). Here x_2 is read off a 1 ms grid (energy_series), so
    # it is within ~v*dt of the located stop; bound 2e-4 m.
    assert q[2000.0]["x_2"] == pytest.approx(H.CASE2_X_MIN_REFERENCE, abs=2e-4)
    # a factor 4 in energy moves the lower stop by ~0.86 m but x_2 by < 2 cm
    assert np.ptp(x2) < 0.2 * abs(q[2000.0]["x_2"])
    assert np.ptp(x2) < 0.05 * np.ptp(xm)
    assert np.ptp(f2) < 0.35 * abs(q[2000.0]["F_x2"])
    assert np.all(np.diff(xm) > 0)


# ---------------------------------------------------------------- half-sine shock

def test_half_sine_shock_is_finite_and_isolated():
    shock = load("half_sine_shock")
    AMPLITUDE, run_shock, shock_metrics = shock.AMPLITUDE, shock.run_shock, shock.shock_metrics

    sig, res = run_shock(stop_time=0.6)
    k = shock_metrics(sig, res)
    for name in H.OUTPUTS:
        assert np.all(np.isfinite(res[name].astype(float))), name
    assert k["peak_a_base"] == pytest.approx(AMPLITUDE, rel=1e-12)
    assert k["x_max"] > 0.0  # the base pushed up compresses the isolator (x grows)
    assert 0.0 < k["transmissibility"] < 0.5
    assert k["peak_a_body"] >= k["peak_a_body_sampled"] - 1e-9
    assert np.allclose(res["F_base"], res["F_spring"] + res["F_friction"], rtol=1e-9, atol=1e-6)
