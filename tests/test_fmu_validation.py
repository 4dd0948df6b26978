"""The FMU as a file and an FMI 2.0 Co-Simulation component: modelDescription.xml
against SPEC section 2, fmpy's validator, plain fmpy.simulate_fmu, FMU state."""

from __future__ import annotations

import math
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from qzs import fmu as H

# SPEC section 2: name -> (causality, unit, start, type)
PARAMETERS = {
    "m": ("kg", 142.85), "g": ("m/s2", 9.82),
    "h": ("N", 53500.0), "k": ("1/m", 6.5), "d": ("1", 1.74), "a": ("N", 50302.12),
    "x0": ("m", 0.045), "l1": ("m", 0.60), "l2": ("m", 0.59),
    "c1": ("N/m", 57900.0), "c2": ("N/m", 6960.0),
    "alpha1": ("rad", math.radians(65.0)), "alpha2": ("rad", math.radians(12.0)),
    "c_lin": ("N/m", 31173.0), "b0": ("N", 3366.69), "x_star": ("m", 0.35),
    "c_v": ("N.s/m", 0.0), "x_start": ("m", 0.0), "v_start": ("m/s", 5.291634914655725),
    "m_base": ("kg", 0.0),
    # The end stops (SPEC 2.2; k_stop, c_stop: the documented contact law's defaults).
    "x_stroke_max": ("m", 0.8), "x_stroke_min": ("m", -0.3),
    "k_stop": ("N/m", 1e7), "c_stop": ("N.s/m", 2e4),
    # The Hunt-Crossley law's exponent: Hertz's 1.5 (src/model/parameters.rs).
    "stop_exponent": ("1", 1.5),
}
# stop_law 1: the Kelvin-Voigt end stop law (README, "End stops").
ENUM_PARAMETERS = {"spring_model": 1, "friction_model": 2, "stop_law": 1}
REAL_OUTPUTS = {
    "x": "m", "v": "m/s", "a_body": "m/s2", "F_spring": "N", "F_friction": "N",
    "F_base": "N", "E_dissipated": "J", "x_max": "m", "x_min": "m", "a_body_peak": "m/s2",
    "a_body_max": "m/s2", "a_body_min": "m/s2", "F_base_max": "N", "F_base_min": "N",
    "x_base": "m", "v_base": "m/s",
    "stroke_margin": "m", "t_left_valid_range": "s",
    # The residual motion (issue "Fit for real designs"; SPEC leaves the names open).
    "t_last_stick": "s", "residual_amplitude": "m", "x_offset": "m",
}
# The Boolean and Integer outputs.
OTHER_OUTPUTS = ["stuck", "sliding", "stop_contacts", "in_valid_range"]


def unit_of(var):
    if var.unit is not None:
        return var.unit
    if var.declaredType is not None:
        return getattr(var.declaredType, "unit", None)
    return None


@pytest.fixture(scope="module")
def md(fmu_file):
    return fmpy.read_model_description(fmu_file)


@pytest.fixture(scope="module")
def variables(md):
    return {v.name: v for v in md.modelVariables}


def test_validate_fmu_reports_no_problems(fmu_file):
    assert validate_fmu(fmu_file) == []


def test_fmpy_lists_the_platforms_it_knows(fmu_file):
    # SPEC 2.1: fmpy (0.3.32) names the x86_64 Linux and Windows folders
    # and darwin for any Mac folder; it has no name for aarch64-linux (whose fmpy user
    # takes the FMI 3.0 archive: see the README).
    assert sorted(fmpy.supported_platforms(fmu_file)) == ["darwin64", "linux64", "win64"]


def test_archive_layout(fmu_file):
    names = set(zipfile.ZipFile(fmu_file).namelist())
    for required in ("modelDescription.xml", "binaries/linux64/QzsIsolator.so",
                     "binaries/win64/QzsIsolator.dll", "documentation/index.html"):
        assert required in names, f"{required} missing from the FMU"


def test_header_and_capabilities(md):
    assert md.fmiVersion == "2.0"
    cs = md.coSimulation
    assert cs is not None, "no CoSimulation element"
    assert cs.modelIdentifier == "QzsIsolator"
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate
    assert cs.canNotUseMemoryManagementFunctions
    assert not cs.needsExecutionTool
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize),
            float(ex.tolerance)) == (0.0, 2.0, 0.001, 1e-8)


def test_variable_names_are_exactly_the_spec(variables):
    expected = set(PARAMETERS) | set(ENUM_PARAMETERS) | set(REAL_OUTPUTS) \
        | {"a_base", "F_ext", "start_in_equilibrium", "end_stops"} | set(OTHER_OUTPUTS) \
        | {"der(x)", "der(v)", "der(E_dissipated)", "der(x_base)", "der(v_base)"}
    assert set(variables) == expected


@pytest.mark.parametrize("name", sorted(PARAMETERS))
def test_real_parameter(variables, name):
    unit, start = PARAMETERS[name]
    v = variables[name]
    assert v.type == "Real"
    assert v.causality == "parameter"
    assert v.variability == "fixed"
    assert unit_of(v) == unit
    assert float(v.start) == pytest.approx(start, rel=1e-12, abs=0.0)


def test_angles_display_in_degrees(variables):
    for name in ("alpha1", "alpha2"):
        v = variables[name]
        disp = v.displayUnit or (v.declaredType.displayUnit if v.declaredType else None)
        assert disp == "deg", f"{name}: displayUnit {disp!r}"


@pytest.mark.parametrize("name", sorted(ENUM_PARAMETERS))
def test_model_choice_parameter(variables, name):
    # Integers with min/max, not Enumerations: libcosim ignores Enumeration variables.
    v = variables[name]
    assert v.type == "Integer"
    assert v.causality == "parameter"
    assert v.variability == "fixed"
    assert int(v.start) == ENUM_PARAMETERS[name]
    ranges = {"spring_model": (1, 3), "friction_model": (0, 2), "stop_law": (1, 2)}
    assert (int(v.min), int(v.max)) == ranges[name]


@pytest.mark.parametrize("name", ["m", "k", "c_lin", "b0", "x_star", "c_v", "alpha1"])
def test_range_checked_parameters_declare_their_range(variables, name):
    v = variables[name]
    assert v.min is not None, f"{name}: min"
    assert float(v.min) <= float(v.start)


def test_input(variables):
    v = variables["a_base"]
    assert (v.type, v.causality, v.variability, unit_of(v)) == \
        ("Real", "input", "continuous", "m/s2")
    assert float(v.start) == 0.0


@pytest.mark.parametrize("name", sorted(REAL_OUTPUTS))
def test_real_output(variables, name):
    v = variables[name]
    assert (v.type, v.causality, unit_of(v)) == ("Real", "output", REAL_OUTPUTS[name])


def test_stuck_output(variables):
    v = variables["stuck"]
    assert (v.type, v.causality) == ("Boolean", "output")


def test_sliding_output(variables):
    v = variables["sliding"]
    assert (v.type, v.causality, v.variability) == ("Integer", "output", "discrete")


STATES = {"x", "v", "E_dissipated", "x_base", "v_base"}


def test_model_structure_lists_every_output(md, variables):
    listed = [u.variable.name for u in md.outputs]
    assert sorted(listed) == sorted(list(REAL_OUTPUTS) + OTHER_OUTPUTS)
    for u in md.outputs:
        deps = u.dependencies
        assert deps is not None, f"{u.variable.name}: dependencies not given"
        # The knowns: the inputs and the continuous states (the standard's, in CS and ME).
        assert {d.name for d in deps} <= {"a_base", "F_ext"} | STATES, u.variable.name
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    # states and functions of the state only: no direct feedthrough of the inputs; the
    # base's motion is an integral of F_ext (what makes force coupling loop-free)
    for name in ("x", "v", "F_spring", "E_dissipated", "x_max", "x_min", "x_base", "v_base"):
        assert not deps[name] & {"a_base", "F_ext"}, f"{name} should not depend on the inputs"
    assert deps["x"] == {"x"} and deps["x_base"] == {"x_base"}
    # while stuck, a_body = a_base (or g + F_ext/(m + m_base)) and the friction force
    # balances the inertial load
    for name in ("a_body", "F_friction", "F_base"):
        assert deps[name] == {"a_base", "F_ext", "x", "v"}, f"{name}: {deps[name]}"


def test_plain_simulate_fmu_is_the_paper_experiment(fmu_file):
    res = fmpy.simulate_fmu(fmu_file)
    assert res["time"][0] == 0.0
    assert res["time"][-1] == pytest.approx(2.0)
    assert res["x_max"][-1] == pytest.approx(0.70, rel=0.02)
    # The model's own value (scipy reference at rtol 1e-12: 0.6999220977 m); fmpy's
    # default run uses the default experiment's tolerance 1e-8, good to 4e-10 m here.
    assert res["x_max"][-1] == pytest.approx(H.CASE2_X_MAX_REFERENCE, abs=2e-9)
    for name in list(REAL_OUTPUTS) + ["stuck"]:
        assert name in res.dtype.names


def _instantiate(fmu_file, name="t"):
    md = H.model_description()
    unzipdir = H._extracted(H.require_fmu())[0]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr


def _advance(fmu, t0, t1, dt):
    t = t0
    n = int(round((t1 - t0) / dt))
    for i in range(n):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t = t0 + (i + 1) * dt
    return t


def test_fmu_state_get_set_and_serialize(fmu_file):
    fmu, vr = _instantiate(fmu_file)
    out = [vr[n] for n in ("x", "v", "E_dissipated", "x_max", "F_friction")]
    try:
        fmu.setupExperiment(tolerance=1e-8, startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t = _advance(fmu, 0.0, 0.3, 0.01)
        state = fmu.getFMUstate()
        blob = fmu.serializeFMUstate(state)
        _advance(fmu, t, 0.6, 0.01)
        first = fmu.getReal(out)
        fmu.setFMUstate(state)
        assert fmu.getReal([vr["x"]])[0] != first[0]
        _advance(fmu, t, 0.6, 0.01)
        again = fmu.getReal(out)
        restored = fmu.deSerializeFMUstate(blob)
        fmu.setFMUstate(restored)
        _advance(fmu, t, 0.6, 0.01)
        third = fmu.getReal(out)
        fmu.freeFMUstate(state)
        fmu.freeFMUstate(restored)
        assert again == first
        assert third == first
        fmu.terminate()
    finally:
        fmu.freeInstance()


def test_reset_gives_a_fresh_run(fmu_file):
    fmu, vr = _instantiate(fmu_file)
    try:
        results = []
        for _ in range(2):
            fmu.setupExperiment(tolerance=1e-8, startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            _advance(fmu, 0.0, 0.5, 0.05)
            results.append(fmu.getReal([vr["x"], vr["v"], vr["x_max"]]))
            fmu.reset()
        assert results[0] == results[1]
    finally:
        fmu.freeInstance()


def test_input_acts_directly_while_stuck(fmu_file):
    """Case 1 ends stuck; then a_body follows a_base at once (body moves with the base)
    and the friction force takes the new balance, before any further doStep."""
    fmu, vr = _instantiate(fmu_file)
    try:
        fmu.setupExperiment(tolerance=1e-8, startTime=0.0)
        for name, value in H.CASE1_START_VALUES.items():
            if name == "friction_model":
                fmu.setInteger([vr[name]], [value])
            else:
                fmu.setReal([vr[name]], [value])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        _advance(fmu, 0.0, 3.0, 0.05)
        assert fmu.getBoolean([vr["stuck"]])[0], "case 1 should end stuck"
        f0 = fmu.getReal([vr["F_friction"]])[0]
        fmu.setReal([vr["a_base"]], [1.0])
        a_body, f1, v = fmu.getReal([vr["a_body"], vr["F_friction"], vr["v"]])
        assert fmu.getBoolean([vr["stuck"]])[0]
        assert v == 0.0
        assert a_body == pytest.approx(1.0, abs=1e-9)
        # stuck: F_friction (+ up) = m*g - m*a_base - R(x), so it drops by m*1 N
        assert f1 - f0 == pytest.approx(-H.DEFAULTS["m"] * 1.0, rel=1e-9)
    finally:
        fmu.freeInstance()


def test_result_is_finite_and_time_grid_exact(case2):
    res, _ = case2
    # Every output the harness records (qzs.fmu.OUTPUTS).
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name
    assert np.allclose(np.diff(res["time"]), 1e-4)
