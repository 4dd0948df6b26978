"""Model Exchange through fmpy: the paper's cases with CVode against Co-Simulation,
sticking, a fixed-step Euler importer, and directional derivatives against finite
differences of the FMU's own functions."""

from __future__ import annotations

import ctypes
import shutil
import tempfile

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

from qzs import fmu as H

OUT = ["x", "v", "x_max", "x_min", "E_dissipated", "stuck", "a_body_max", "F_base_max",
       "x_base", "v_base"]
CASE1 = {"friction_model": 1, "x0": 0.0, "b0": 2805.57}


def run(fmu_file, fmi_type, start_values=None, **kw):
    return fmpy.simulate_fmu(fmu_file, fmi_type=fmi_type, start_values=start_values or {},
                             stop_time=2.0, output_interval=1e-3, output=OUT, **kw)


def test_both_interfaces_are_declared_and_valid(fmu_file):
    assert validate_fmu(fmu_file) == []
    md = fmpy.read_model_description(fmu_file)
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "QzsIsolator"
    # stop, breakaway, two friction kinks, the jerk, two stroke limits, the valid range,
    # and an end stop letting go (its contact force reaching zero)
    assert md.numberOfEventIndicators == 9
    assert [d.variable.name for d in md.derivatives] == [
        "der(x)", "der(v)", "der(E_dissipated)", "der(x_base)", "der(v_base)"]
    assert md.modelExchange.providesDirectionalDerivative
    assert md.coSimulation.providesDirectionalDerivative


@pytest.mark.parametrize("case", [{}, CASE1], ids=["case2", "case1"])
def test_cvode_reproduces_co_simulation(fmu_file, case):
    # The required bounds: x_max, x_min to 2e-5 m, E_dissipated to 1e-2 J. Measured
    # with CVode at rtol 1e-8: 1.5e-7 m and 1e-3 J (case 2), 6e-8 m and 4e-4 J (case 1);
    # the CS run (tolerance 1e-8) is good to 4e-10 m, so this is CVode's own error.
    cs = run(fmu_file, "CoSimulation", case)
    me = run(fmu_file, "ModelExchange", case, solver="CVode", relative_tolerance=1e-8)
    for key in ("x_max", "x_min"):
        assert abs(me[key][-1] - cs[key][-1]) < 2e-6, key
    assert abs(me["E_dissipated"][-1] - cs["E_dissipated"][-1]) < 1e-2
    # The signed extremes are events in ME too (the jerk's sign change).
    for key in ("a_body_max", "F_base_max"):
        assert me[key][-1] == pytest.approx(cs[key][-1], rel=1e-4), key
    assert bool(me["stuck"][-1]) == bool(cs["stuck"][-1])


def test_force_coupling_agrees_between_the_interfaces(fmu_file):
    # The 2000 J impact onto a 50 kg base whose mounts carry the weight (F_ext held at
    # -(m + m_base) g): CVode integrates the five states, CS its own integrator. The
    # base recoils by centimetres; x_max, x_min and x_base agree to 2e-6 m (CVode's own
    # error, as in the test above).
    m, g, m_base = H.DEFAULTS["m"], H.DEFAULTS["g"], 50.0
    sv = {"m_base": m_base, "F_ext": -(m + m_base) * g}
    cs = run(fmu_file, "CoSimulation", sv)
    me = run(fmu_file, "ModelExchange", sv, solver="CVode", relative_tolerance=1e-8)
    assert np.max(np.abs(cs["x_base"])) > 0.01
    for key in ("x_max", "x_min", "x_base"):
        assert abs(me[key][-1] - cs[key][-1]) < 2e-6, (key, me[key][-1], cs[key][-1])
    assert abs(me["v_base"][-1] - cs["v_base"][-1]) < 1e-4


def test_a_sticking_case_ends_stuck_with_v_exactly_zero(fmu_file):
    me = run(fmu_file, "ModelExchange", CASE1, solver="CVode", relative_tolerance=1e-8)
    stuck = me["stuck"].astype(bool)
    assert stuck[-1]
    assert np.all(me["v"][stuck] == 0.0)
    last = me["x"][stuck][-200:]
    assert np.ptp(last) == 0.0, "x constant while stuck"


def test_fixed_step_euler_reproduces_x_max_to_its_discretization_error(fmu_file):
    # fmpy's Euler (no root location: events are seen at the end of the step that
    # crosses them). Its error is first order: measured 1.0e-3 m at h = 2e-4 s and
    # 5.0e-4 m at 1e-4 s. The test holds both the size (< 1e-3 m at 1e-4 s) and the
    # order (halving h halves the error, ratio 1.6..2.5), so it is the integrator's
    # own discretization error, not the FMU's.
    cs = run(fmu_file, "CoSimulation")
    err = {}
    for h in (2e-4, 1e-4):
        me = fmpy.simulate_fmu(fmu_file, fmi_type="ModelExchange", solver="Euler",
                               step_size=h, stop_time=0.5, output_interval=h,
                               output=["x_max"])
        err[h] = abs(me["x_max"][-1] - cs["x_max"][-1])
    assert err[1e-4] < 1e-3
    assert 1.6 < err[2e-4] / err[1e-4] < 2.5, err


def states(values):
    return (ctypes.c_double * len(values))(*values)


def me_instance(fmu_file, start_values):
    md = fmpy.read_model_description(fmu_file)
    unzipped = fmpy.extract(fmu_file, tempfile.mkdtemp())
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in start_values.items():
        if isinstance(value, int):
            fmu.setInteger([vr[name]], [value])
        else:
            fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    return fmu, vr, unzipped


@pytest.mark.parametrize("state", ["sliding", "stuck"])
def test_directional_derivatives_match_central_differences(fmu_file, state):
    # Sliding: the default impact at x = 0.2 m, 3 m/s (on the friction ramp). Stuck:
    # constant friction at rest at the neutral position. Unknowns: the derivatives and
    # outputs; knowns: the states and a_base. Central differences of fmi2GetDerivatives
    # and fmi2GetReal with steps 1e-6 (relative), error O(h^2); bound 1e-5 relative.
    sv = {"v_start": 3.0, "x_start": 0.2} if state == "sliding" else \
        {"friction_model": 1, "v_start": 0.0}
    fmu, vr, unzipped = me_instance(fmu_file, sv)
    try:
        x0 = np.array(fmu.getReal([vr[n] for n in ("x", "v", "E_dissipated", "x_base",
                                                   "v_base")]))
        unknowns = ["der(x)", "der(v)", "der(E_dissipated)", "der(x_base)", "der(v_base)",
                    "a_body", "F_base", "F_friction"]
        knowns = ["x", "v", "a_base"] if state == "sliding" else ["a_base"]
        a0 = 0.0
        for known in knowns:
            analytic = np.array(fmu.getDirectionalDerivative(
                [vr[u] for u in unknowns], [vr[known]], [1.0]))

            def evaluate(delta):
                if known == "a_base":
                    fmu.setReal([vr["a_base"]], [a0 + delta])
                    fmu.setContinuousStates(states(x0), len(x0))
                else:
                    y = x0.copy()
                    y[["x", "v"].index(known)] += delta
                    fmu.setContinuousStates(states(y), len(y))
                values = np.array(fmu.getReal([vr[u] for u in unknowns]))
                fmu.setReal([vr["a_base"]], [a0])
                fmu.setContinuousStates(states(x0), len(x0))
                return values

            h = 1e-6 * max(1.0, abs(x0[["x", "v", "a_base"].index(known)] if known != "a_base" else 1.0))
            numeric = (evaluate(h) - evaluate(-h)) / (2 * h)
            scale = np.maximum(np.abs(analytic), 1e-6 * np.max(np.abs(analytic)) + 1e-9)
            assert np.all(np.abs(analytic - numeric) <= 1e-5 * scale + 1e-6), \
                (known, dict(zip(unknowns, zip(analytic, numeric))))
        if state == "stuck":
            m = H.DEFAULTS["m"]
            d = fmu.getDirectionalDerivative([vr["F_base"]], [vr["a_base"]], [1.0])[0]
            assert d == pytest.approx(-m, rel=1e-12), "dF_base/da_base = -m while stuck"
    finally:
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


def test_co_simulation_directional_derivative_is_the_interface_jacobian(fmu_file):
    md = fmpy.read_model_description(fmu_file)
    unzipped = fmpy.extract(fmu_file, tempfile.mkdtemp())
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setInteger([vr["friction_model"]], [1])
        fmu.setReal([vr["v_start"]], [0.0])
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.01)
        assert fmu.getBoolean([vr["stuck"]])[0]
        d = fmu.getDirectionalDerivative([vr["F_base"], vr["a_body"]], [vr["a_base"]], [1.0])
        assert d[0] == pytest.approx(-H.DEFAULTS["m"], rel=1e-12)
        assert d[1] == pytest.approx(1.0, rel=1e-12)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


RECORDS = ["x_max", "x_min", "stop_contacts", "stroke_margin", "in_valid_range",
           "t_left_valid_range", "t_last_stick", "residual_amplitude", "x_offset", "F_base_max"]


@pytest.mark.parametrize("case", [
    {},
    # 4000 J into the end stops, with a tighter rebound limit: contacts at both stops.
    {"end_stops": True, "v_start": H.impact_velocity(4000.0), "x_stroke_min": -0.08},
    # Constant friction: the body sticks for good (t_last_stick, residual_amplitude).
    {"friction_model": 1},
], ids=["paper", "end_stops", "sticks"])
def test_the_records_of_a_run_are_the_same_in_both_interfaces(fmu_file, case):
    # The validity, stroke and residual-motion
    # outputs mean the same in Model Exchange (CVode at 1e-9, events located by the
    # indicators) as in Co-Simulation (located on the integrator's dense output).
    # Bounds: CVode's event times and states agree with CS's to ~1e-7 here (measured
    # 1.2e-7 s for t_left_valid_range on the paper's run); 1e-5 leaves room.
    runs = {}
    for fmi_type in ("CoSimulation", "ModelExchange"):
        kw = dict(solver="CVode", relative_tolerance=1e-9) if fmi_type == "ModelExchange" else {}
        r = fmpy.simulate_fmu(fmu_file, fmi_type=fmi_type, start_values=case, stop_time=2.0,
                              output_interval=1e-3, output=RECORDS, **kw)
        runs[fmi_type] = {k: r[k][-1] for k in RECORDS}
    cs, me = runs["CoSimulation"], runs["ModelExchange"]
    assert cs["stop_contacts"] == me["stop_contacts"]
    assert cs["in_valid_range"] == me["in_valid_range"]
    for key in ("x_max", "x_min", "stroke_margin", "t_left_valid_range", "t_last_stick",
                "residual_amplitude", "x_offset"):
        assert me[key] == pytest.approx(cs[key], abs=1e-5), (key, cs, me)
    assert me["F_base_max"] == pytest.approx(cs["F_base_max"], rel=1e-5)
    if case.get("end_stops"):
        assert cs["stop_contacts"] >= 2 and cs["stroke_margin"] < 0.0, cs
    if case.get("friction_model") == 1:
        assert cs["t_last_stick"] > 0.0, cs
