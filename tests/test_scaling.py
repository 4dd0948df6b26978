"""The payload scaling tool (qzs/scale.py): the paper's design
scaled by dynamic similarity to 50 kg dropped from 0.5 m and to 500 kg at 1000 J.

(a) the FMU on the scaled design against an independent solution of the scaled
    model's equation (scipy DOP853, every stop, stick and friction kink an event, the
    extremes of a_body located where the jerk is zero);
(b) similarity: the scaled stroke is lambda times the paper's, the peak acceleration and
    the dissipated share are the paper's;
(c) the scaled design's static equilibrium is lambda times the paper's (x = 0.45 mm in
    the paper's design), and a body started there at rest stays there.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from qzs import fmu as H
from qzs import scale as S

# Two payloads: (mass, energy, drop height).
CASES = {"50kg_drop_0.5m": dict(mass=50.0, drop_height=0.5),
         "500kg_1000J": dict(mass=500.0, energy=1000.0)}
PAPER_STOP_TIME = 2.0  # s, the DefaultExperiment's; a scaled run lasts sqrt(lambda) times
FMU_TOLERANCE = 1e-10  # the FMU's relative integrator tolerance in these runs

# An FMU built before the end stops and validity outputs lacks them; the tests
# that need them fail on it unless QZS_ALLOW_OLD_FMU=1 (then they check what it has).
ALLOW_OLD_FMU = os.environ.get("QZS_ALLOW_OLD_FMU") == "1"

# The criterion: match an independent solution to 1e-6 relative.
# Measured against the independent solution: x_max 1.2e-11 and 2.0e-12, a_body_peak
# 9.7e-11 and 8.5e-11 relative (50 kg, 500 kg); the end state, after the whole run, at
# most 3.4e-10: the FMU's tolerance of 1e-10.
MATCH = 1e-6


def scaled(case):
    return S.scaled_design(**CASES[case])


def length_scale(case):
    return S.scales(**CASES[case])[1]


def has_new_outputs():
    names = {v.name for v in H.model_description().modelVariables}
    return set(S.NEW_OUTPUTS) <= names and set(S.STOP_PARAMETERS) <= names


def run_fmu(start_values, stop_time):
    """Running extremes and end state of one FMU run (Co-Simulation, 10 communication
    steps: the extremes are located on the solution, not sampled), with the end stop
    and validity outputs when the FMU has them."""
    new = list(S.NEW_OUTPUTS) if has_new_outputs() else []
    res = H.simulate(start_values, stop_time=stop_time, output_interval=stop_time / 10,
                     relative_tolerance=FMU_TOLERANCE,
                     output=["x", "v", "x_max", "x_min", "a_body_peak", "E_dissipated",
                             "stuck", "F_base_max"] + new)
    return {name: float(res[name][-1]) for name in res.dtype.names}


def require_new_outputs():
    """Whether to check the new outputs: yes with an FMU that has them; with one that
    does not, only when QZS_ALLOW_OLD_FMU=1 allows it, else the test fails."""
    if has_new_outputs():
        return True
    assert ALLOW_OLD_FMU, (f"the FMU {H.fmu_path()} lacks the end stop and validity "
                           "variables: build it with them, or set "
                           "QZS_ALLOW_OLD_FMU=1 to check only the rest")
    return False


# ---------------------------------------------------------------- independent solution

def reference_extremes(p, stop_time, rtol=1e-12, atol=1e-14):
    """Solve m x'' = m g - R(x) - c_v v - s f(x) (a_base = 0, tanh spring) from
    (x_start, v_start) to stop_time with scipy's DOP853, independently of the FMU.

    s is the sliding direction (+1 down, -1 up, 0 stuck). A segment ends at a stop
    (v = 0), where the body sticks if |m g - R(x)| <= f(x) (then for good: nothing
    changes afterwards) and otherwise slides on in the direction of the net force, or at
    a kink of f(x) (x = 0, x = x_star), where the integration restarts so that each
    segment is smooth. a_body = x'' (0 while stuck); its extremes are at the ends of
    the segments (both sides of every switch) and where the jerk
    -(R'(x) + s f'(x)) v - c_v x'' is zero inside a segment (located as events).
    Returns x_max, x_min, a_body_peak, E_dissipated, x and v at stop_time, stuck.
    """
    assert int(p["spring_model"]) == 1, "tanh fit only"
    m, g, c_v = p["m"], p["g"], p["c_v"]
    h, k, d, a, x0 = p["h"], p["k"], p["d"], p["a"], p["x0"]
    friction = int(p["friction_model"])
    b0, x_star = p["b0"], p["x_star"]
    kinks = (0.0, x_star) if friction == 2 else ()

    def spring(x):
        return h * math.tanh(k * (x + x0) + d) - a

    def spring_slope(x):
        return h * k / math.cosh(k * (x + x0) + d) ** 2

    def level(x):
        if friction == 0:
            return 0.0
        if friction == 1:
            return b0 / 2.0
        return 0.0 if x <= 0.0 else (b0 / 2.0 if x >= x_star else b0 * x / (2.0 * x_star))

    def on_the_ramp(x, s):
        """Whether a segment starting at x in direction s runs on the ramp of f(x),
        where f' = b0 / (2 x_star); a segment never straddles a kink, and one that
        starts on a kink runs on the piece on side s of it."""
        if friction != 2:
            return False
        if x == 0.0:
            return s > 0
        if x == x_star:
            return s < 0
        return 0.0 < x < x_star

    def accel(x, v, s):
        return (m * g - spring(x) - c_v * v - s * level(x)) / m

    def at_rest(x):
        net = m * g - spring(x)
        if abs(net) <= level(x):
            return 0
        return 1 if net > 0 else -1

    x, v, e = p["x_start"], p["v_start"], 0.0
    s = (1 if v > 0 else -1) if v != 0 else at_rest(x)
    t = 0.0
    x_max = x_min = x
    peak = 0.0 if s == 0 else abs(accel(x, v, s))
    while t < stop_time and s != 0:
        def rhs(_t, y, s=s):
            fr = s * level(y[0])
            return [y[1], accel(y[0], y[1], s), (fr + c_v * y[1]) * y[1]]

        def stop(_t, y, s=s):
            return y[1]
        stop.terminal, stop.direction = True, -float(s)

        slope = b0 / (2.0 * x_star) if on_the_ramp(x, s) else 0.0

        def jerk(_t, y, s=s, slope=slope):
            return -(spring_slope(y[0]) + s * slope) * y[1] - c_v * accel(y[0], y[1], s)
        jerk.terminal, jerk.direction = False, 0.0

        events = [stop, jerk]
        # Only the kinks ahead: the one the segment starts on is behind it.
        for kink in kinks:
            if (kink - x) * s > 0.0:
                def cross(_t, y, kink=kink):
                    return y[0] - kink
                cross.terminal, cross.direction = True, float(s)
                events.append(cross)
        sol = solve_ivp(rhs, (t, stop_time), [x, v, e], method="DOP853", rtol=rtol,
                        atol=atol, events=events)
        for ye in sol.y_events[1]:
            peak = max(peak, abs(accel(ye[0], ye[1], s)))
        x, v, e = sol.y[:, -1]
        t = sol.t[-1]
        peak = max(peak, abs(accel(x, v, s)))  # the segment's end, left side
        x_max, x_min = max(x_max, x), min(x_min, x)
        if sol.status != 1:
            break  # reached stop_time
        if sol.t_events[0].size:  # a stop
            v = 0.0
            s = at_rest(x)
        else:  # a kink: continue in the same direction on the next piece of f(x)
            x = min(kinks, key=lambda kink: abs(kink - x))
        if s != 0:
            peak = max(peak, abs(accel(x, v, s)))  # the next segment's start, right side
    return dict(x_max=x_max, x_min=x_min, a_body_peak=peak, E_dissipated=e,
                x=x, v=v, stuck=float(s == 0))


# ---------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def paper_run():
    return run_fmu(S.paper_design(), PAPER_STOP_TIME)


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    """(name, start values, lambda, FMU result) of one scaled payload."""
    name = request.param
    sv, lam = scaled(name), length_scale(name)
    return name, sv, lam, run_fmu(sv, PAPER_STOP_TIME * math.sqrt(lam))


# ---------------------------------------------------------------- the tool itself

def test_scales_follow_the_contract():
    """mu = m'/m, lambda = (E'/m')/(E/m) with E' = m' g H for a drop (contract-19)."""
    paper = S.paper_design()
    e_paper = 0.5 * paper["m"] * paper["v_start"] ** 2
    # The paper's impact: 2000 J into 142.85 kg (SPEC 2.2's v_start, to its 16 digits).
    assert e_paper == pytest.approx(2000.0, rel=1e-15)
    mu, lam, energy = S.scales(50.0, drop_height=0.5)
    assert energy == 50.0 * 9.82 * 0.5
    assert mu == 50.0 / 142.85
    assert lam == pytest.approx((9.82 * 0.5) / (2000.0 / 142.85), rel=1e-15)
    mu, lam, energy = S.scales(500.0, energy=1000.0)
    assert (mu, energy) == (500.0 / 142.85, 1000.0)
    assert lam == pytest.approx(2.0 / (2000.0 / 142.85), rel=1e-15)


@pytest.mark.parametrize("name", list(CASES))
def test_scaled_parameters_follow_their_units(name):
    mu, lam, energy = S.scales(**CASES[name])
    p, sv = S.paper_design(include_stops=True), S.scaled_design(**CASES[name],
                                                               include_stops=True)
    # Exact to rounding: each is one or two multiplications (1e-15 relative).
    rules = {"h": mu, "a": mu, "b0": mu, "k": 1 / lam, "x0": lam, "x_star": lam,
             "l1": lam, "l2": lam, "x_stroke_max": lam, "x_stroke_min": lam,
             "c1": mu / lam, "c2": mu / lam, "c_lin": mu / lam, "k_stop": mu / lam,
             "c_stop": mu / math.sqrt(lam)}
    for key, factor in rules.items():
        assert sv[key] == pytest.approx(p[key] * factor, rel=1e-15), key
    for key in ("d", "g", "alpha1", "alpha2", "spring_model", "friction_model"):
        assert sv[key] == p[key], key
    assert sv["m"] == CASES[name]["mass"]
    assert 0.5 * sv["m"] * sv["v_start"] ** 2 == pytest.approx(energy, rel=1e-15)
    if "drop_height" in CASES[name]:  # the impact velocity of the drop, with the FMU's g
        assert sv["v_start"] == pytest.approx(math.sqrt(2 * 9.82 * 0.5), rel=1e-15)


def test_stop_parameters_only_when_asked():
    """An FMU without end stops refuses unknown names, so they are opt-in."""
    plain = S.scaled_design(50.0, drop_height=0.5)
    assert not set(S.STOP_PARAMETERS) & set(plain)
    assert set(S.STOP_PARAMETERS) <= set(S.scaled_design(50.0, drop_height=0.5,
                                                         include_stops=True))
    assert set(plain) <= {v.name for v in H.model_description().modelVariables}


def test_bad_requests_are_refused():
    with pytest.raises(ValueError, match="not both"):
        S.scaled_design(50.0, energy=100.0, drop_height=0.5)
    with pytest.raises(ValueError, match="mass"):
        S.scaled_design(0.0, energy=100.0)
    with pytest.raises(ValueError, match="no impact"):
        S.scaled_design(50.0, energy=100.0, base={"v_start": 0.0})


# ---------------------------------------------------------------- (a) independent solution

def test_reference_reproduces_the_paper_case():
    """The independent solution itself, on the paper's design: its stops are those of
    qzs.reference's (an independent scipy solution of its own) to 1e-10 m."""
    ref = reference_extremes(S.paper_design(), 1.7)  # past the first upper stop (1.58 s)
    assert ref["x_max"] == pytest.approx(H.CASE2_X_MAX_REFERENCE, abs=1e-10)
    assert ref["x_min"] == pytest.approx(H.CASE2_X_MIN_REFERENCE, abs=1e-10)


def test_fmu_matches_the_independent_solution(case):
    name, sv, lam, fmu = case
    ref = reference_extremes(sv, PAPER_STOP_TIME * math.sqrt(lam))
    for key in ("x_max", "x_min", "a_body_peak", "E_dissipated"):
        assert fmu[key] == pytest.approx(ref[key], rel=MATCH), (name, key, fmu[key], ref[key])
    assert fmu["stuck"] == ref["stuck"]


# ---------------------------------------------------------------- (b) similarity

def test_scaled_design_is_the_paper_design_rescaled(case, paper_run):
    """x' = lambda x, a' = a, E' = mu lambda E at t' = sqrt(lambda) t. Bound: MATCH
    (the required 1e-6); measured: x_max 1.8e-11 and 7.8e-12, a_body_peak 2.3e-11 and
    9.4e-12 relative, x at the end 4.3e-10 at most (both runs at tolerance 1e-10)."""
    name, sv, lam, fmu = case
    mu = S.scales(**CASES[name])[0]
    for key in ("x_max", "x_min", "x"):
        assert fmu[key] == pytest.approx(lam * paper_run[key], rel=MATCH), (name, key)
    assert fmu["v"] == pytest.approx(math.sqrt(lam) * paper_run["v"], rel=MATCH)
    assert fmu["a_body_peak"] == pytest.approx(paper_run["a_body_peak"], rel=MATCH)
    assert fmu["E_dissipated"] == pytest.approx(mu * lam * paper_run["E_dissipated"], rel=MATCH)
    assert fmu["stuck"] == paper_run["stuck"]
    if require_new_outputs():
        # The paper's rebound leaves the tanh fit's range (-x0), the scaled one its own
        # (-lambda x0) at the corresponding time. Measured (50 kg): t_left_valid_range
        # 1.8e-11, residual_amplitude 1.5e-11, x_offset 4.4e-10 relative.
        assert fmu["in_valid_range"] == paper_run["in_valid_range"] == 0.0
        assert fmu["stop_contacts"] == paper_run["stop_contacts"] == 0.0
        assert fmu["t_left_valid_range"] == pytest.approx(
            math.sqrt(lam) * paper_run["t_left_valid_range"], rel=MATCH)
        for key in ("residual_amplitude", "x_offset"):
            assert fmu[key] == pytest.approx(lam * paper_run[key], rel=MATCH), key
        # Never stuck in either run (-1), or stuck at corresponding times.
        assert fmu["t_last_stick"] == pytest.approx(
            paper_run["t_last_stick"] * (1.0 if paper_run["t_last_stick"] == -1.0
                                         else math.sqrt(lam)), rel=MATCH)


def test_end_stops_scale_with_the_design():
    """A harder impact (4000 J into the paper's 142.85 kg) bottoms out on the lower stop
    at 0.8 m. Scaled to 50 kg from 0.5 m with the stops (include_stops: x_stroke_* by
    lambda, k_stop by mu / lambda, c_stop by mu / sqrt(lambda)), the contact is the
    paper's, lambda times deeper and with mu times the force. Bound MATCH; measured
    (x_max 0.8125 m, a_body_peak 1041 m/s2 in the contact, one contact): 3e-12
    relative at most."""
    base = dict(S.paper_design(), v_start=H.impact_velocity(4000.0))
    mu, lam, _ = S.scales(50.0, drop_height=0.5, base=base)
    with_stops = require_new_outputs()
    sv = S.scaled_design(50.0, drop_height=0.5, base=base, include_stops=with_stops)
    if with_stops:
        base, sv = dict(base, end_stops=True), dict(sv, end_stops=True)
    paper = run_fmu(base, PAPER_STOP_TIME)
    mine = run_fmu(sv, PAPER_STOP_TIME * math.sqrt(lam))
    for key in ("x_max", "x_min"):
        assert mine[key] == pytest.approx(lam * paper[key], rel=MATCH), key
    assert mine["a_body_peak"] == pytest.approx(paper["a_body_peak"], rel=MATCH)
    assert mine["F_base_max"] == pytest.approx(mu * paper["F_base_max"], rel=MATCH)
    if with_stops:
        assert paper["x_max"] > S.PAPER_STOPS["x_stroke_max"]  # it does reach the stop
        assert mine["stop_contacts"] == paper["stop_contacts"] >= 1.0
        assert mine["stroke_margin"] == pytest.approx(lam * paper["stroke_margin"], rel=MATCH)
        assert paper["stroke_margin"] < 0.0  # by the penetration


def test_hunt_crossley_stops_scale_with_the_design():
    """The same harder impact onto a Hunt-Crossley stop (stop_law 2, force
    delta^n (k_stop + c_stop delta'), n = 1.5): similarity needs k_stop * mu / lambda^n
    and c_stop * mu / lambda^(n + 1/2) (qzs.scale.stop_scaling); the Kelvin-Voigt rules
    (mu / lambda, mu / sqrt(lambda)) would give another contact (checked: they miss
    x_max by far more than MATCH when lambda != 1). Bound MATCH, as above."""
    base = dict(S.paper_design(include_stops=True), v_start=H.impact_velocity(4000.0),
                end_stops=True, stop_law=2, stop_exponent=1.5)
    mu, lam, _ = S.scales(50.0, drop_height=0.5, base=base)
    assert abs(lam - 1.0) > 0.1  # else the rules could not be told apart
    sv = S.scaled_design(50.0, drop_height=0.5, base=base, include_stops=True)
    assert sv["k_stop"] == pytest.approx(base["k_stop"] * mu / lam ** 1.5, rel=1e-15)
    assert sv["c_stop"] == pytest.approx(base["c_stop"] * mu / lam ** 2.0, rel=1e-15)
    paper = run_fmu(base, PAPER_STOP_TIME)
    mine = run_fmu(sv, PAPER_STOP_TIME * math.sqrt(lam))
    assert paper["x_max"] > base["x_stroke_max"]  # it does reach the stop
    for key in ("x_max", "x_min", "stroke_margin"):
        assert mine[key] == pytest.approx(lam * paper[key], rel=MATCH), key
    assert mine["a_body_peak"] == pytest.approx(paper["a_body_peak"], rel=MATCH)
    assert mine["F_base_max"] == pytest.approx(mu * paper["F_base_max"], rel=MATCH)
    assert mine["stop_contacts"] == paper["stop_contacts"] >= 1.0
    kelvin_voigt_rules = dict(sv, k_stop=base["k_stop"] * mu / lam,
                              c_stop=base["c_stop"] * mu / math.sqrt(lam))
    wrong = run_fmu(kelvin_voigt_rules, PAPER_STOP_TIME * math.sqrt(lam))
    assert wrong["x_max"] != pytest.approx(lam * paper["x_max"], rel=100 * MATCH)


def test_dissipated_share_is_the_papers(case):
    """The first oscillation's share (paper: 0.88) is kept; read off a sampled run as
    the paper quantities are (H.paper_quantities). The stop x_2 is extrapolated from the
    last sample before it, on a grid sqrt(lambda) times the paper's 1e-4 s, so both runs
    make the same error there; the share compared to MATCH (measured: 1.8e-11)."""
    name, sv, lam, _ = case
    root = math.sqrt(lam)
    shares = []
    for start_values, scale in ((S.paper_design(), 1.0), (sv, root)):
        res = H.simulate(start_values, stop_time=1.7 * scale, output_interval=1e-4 * scale,
                         relative_tolerance=FMU_TOLERANCE)
        shares.append(H.paper_quantities(res, start_values)["share"])
    assert shares[0] == pytest.approx(0.88, abs=0.02)  # the paper's value, read off a plot
    assert shares[1] == pytest.approx(shares[0], rel=MATCH)


# ---------------------------------------------------------------- (c) static equilibrium

def static_equilibrium(p):
    """R(x) = m g nearest to 0 (the paper's design: x = 0.45 mm)."""
    span = 0.01 * p["x0"] / 0.045  # 10 mm at the paper's scale; R is monotonic there
    return brentq(lambda x: float(H.restoring_force(x, p)) - p["m"] * p["g"], -span, span,
                  xtol=1e-18, rtol=1e-15)


@pytest.mark.parametrize("name", list(CASES))
def test_static_equilibrium_scales_with_the_design(name):
    """R scales with the weight, so the equilibrium is lambda times the paper's. The
    paper's own tanh fit is not exactly at x = 0: R(0) = m g - 10.4 N (0.74 % of the
    weight), so its equilibrium is x = 0.45 mm, and the scaled one lambda * 0.45 mm."""
    mu, lam, _ = S.scales(**CASES[name])
    p, sv = S.paper_design(), scaled(name)
    unbalance = p["m"] * p["g"] - float(H.restoring_force(0.0, p))
    assert unbalance == pytest.approx(10.36, abs=0.01)  # the paper's numbers
    # The scaled unbalance is mu times the paper's (rounding of forces ~5e4 N: 1e-10 N).
    assert sv["m"] * sv["g"] - float(H.restoring_force(0.0, sv)) == pytest.approx(
        mu * unbalance, abs=1e-10 * mu)
    x_eq = static_equilibrium(p)
    assert x_eq == pytest.approx(4.502e-4, rel=1e-3)
    # Root finding to 1e-15 relative on both sides; the forces round at ~1e-11 relative
    # near a root of R - m g (cancellation of 5e4 N down to 0): 1e-9 relative.
    assert static_equilibrium(sv) == pytest.approx(lam * x_eq, rel=1e-9)


def test_scaled_design_started_in_equilibrium_stays_there(case):
    """At rest in equilibrium (start_in_equilibrium, v_start = 0) the body is held by
    static friction (f = b0 x / (2 x_star) > 0 at x_eq > 0) and does not move at all:
    x stays at lambda * 0.45 mm, exactly (the same number at every sample)."""
    name, sv, lam, _ = case
    at_rest = dict(sv, v_start=0.0, start_in_equilibrium=True)
    res = H.simulate(at_rest, stop_time=1.0, output_interval=1e-2,
                     relative_tolerance=FMU_TOLERANCE, output=["x", "v", "stuck", "a_body_peak"])
    assert np.all(res["stuck"]) and np.all(res["v"] == 0.0)
    assert np.ptp(res["x"]) == 0.0 and res["a_body_peak"][-1] == 0.0
    # The FMU's own root of R(x) = m g against brentq's: 1e-9 relative, as above.
    assert res["x"][0] == pytest.approx(static_equilibrium(at_rest), rel=1e-9)


def test_scaled_design_released_at_zero_settles_like_the_papers(case):
    """Released at rest at x = 0 (not the equilibrium: 10.4 N * mu unbalanced, and no
    friction for x <= 0), the body sinks past the equilibrium x_eq (the paper's design:
    to 0.745 mm = 1.65 x_eq) and sticks near it (0.395 mm). It does not stay at x = 0,
    so the honest statement is: it moves lambda times as far as the paper's body does
    (to MATCH), less than 2 x_eq (a lossless linear spring's overshoot)."""
    name, sv, lam, _ = case
    released = dict(sv, v_start=0.0, x_start=0.0)
    paper = run_fmu(dict(S.paper_design(), v_start=0.0), 1.0)
    mine = run_fmu(released, math.sqrt(lam))
    x_eq = static_equilibrium(S.paper_design())
    assert x_eq < paper["x_max"] < 2 * x_eq
    assert paper["x_min"] == 0.0 and paper["stuck"] == 1.0
    for key in ("x_max", "x"):
        assert mine[key] == pytest.approx(lam * paper[key], rel=MATCH), key
    assert mine["x_min"] == 0.0 and mine["stuck"] == 1.0
