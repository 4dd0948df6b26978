"""Model Exchange and Co-Simulation give the same running extremes where inputs jump,
through fmpy (FMI 2.0 and FMI 3.0 archives): SPEC 2.2, "running extremes are true
extremes of the trajectory actually integrated ... the same in CS and ME".

Before the fix ME recorded, at an input jump, a point with the new input and the old
friction mode: a stuck body that the new input breaks away was noted as stuck under it
(the reported case: a_body_max 15.000 and F_base_min -740.0 N in ME against CS's 11.863
and -291.8 N).
"""

from __future__ import annotations

import fmpy
import numpy as np
import pytest

from qzs import fmu as H

FMU3 = H.REPO_ROOT / "target" / "fmu" / "fmi3" / "QzsIsolator.fmu"
EXTREMES = ["x_max", "x_min", "a_body_peak", "a_body_max", "a_body_min", "F_base_max",
            "F_base_min"]
STUCK = {"friction_model": 1, "v_start": 0.0}


def archives(fmu_file):
    assert FMU3.is_file(), f"{FMU3} missing: run ./build-fmu"
    return {"fmi2": fmu_file, "fmi3": str(FMU3)}


def steps(name, times, values):
    """An fmpy input signal that holds values[i] from times[i] on (a repeated time
    point makes the jump)."""
    t, v = [0.0], [values[0]]
    for ti, vi in zip(times[1:], values[1:]):
        t += [ti, ti]
        v += [v[-1], vi]
    t.append(1e3)
    v.append(v[-1])
    return np.array(list(zip(t, v)), dtype=[("time", np.float64), (name, np.float64)])


def extremes(fmu, fmi_type, start_values, signal, stop_time, **kw):
    res = fmpy.simulate_fmu(fmu, fmi_type=fmi_type, start_values=start_values, input=signal,
                            stop_time=stop_time, output_interval=1e-3, output=EXTREMES, **kw)
    return {k: float(res[k][-1]) for k in EXTREMES}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_the_issues_input_jump(fmu_file, version):
    """The stuck body, a_base 0 -> 15 m/s2 at t = 0.1 s, to 0.105 s: the extremes are at
    the jump's right limit, where the body breaks away and slides up."""
    fmu = archives(fmu_file)[version]
    signal = steps("a_base", [0.0, 0.1], [0.0, 15.0])
    cs = extremes(fmu, "CoSimulation", STUCK, signal, 0.105)
    me = extremes(fmu, "ModelExchange", STUCK, signal, 0.105, solver="CVode",
                  relative_tolerance=1e-10)
    assert cs["a_body_max"] == pytest.approx(11.863, abs=1e-3)
    assert cs["F_base_min"] == pytest.approx(-291.8, abs=0.1)
    for k in EXTREMES:
        assert me[k] == pytest.approx(cs[k], rel=1e-6, abs=1e-9), (k, me, cs)


def square_wave(name, amplitude, offset, period, stop_time):
    times = list(np.arange(0.0, stop_time, period / 2))
    values = [offset + (amplitude if i % 2 == 0 else -amplitude) for i in range(len(times))]
    return steps(name, times, values)


# Base excitation with stick-slip: constant friction holds the body until |a_base|
# passes b0/(2 m) = 11.78 m/s2; a +-20 m/s2 square wave of 0.2 s period breaks it away
# at every jump, and it sticks again between them (stops, sticking, breakaway). With
# the force port (m_base = 50 kg), F_ext alternates around the weight of both masses
# (mounts carrying them) by +-4000 N: the base's acceleration jumps by 80 m/s2.
CASES = {
    "a_base": ({**STUCK}, ("a_base", 20.0, 0.0)),
    "m_base": ({**STUCK, "m_base": 50.0}, ("F_ext", 4000.0, -(142.85 + 50.0) * 9.82)),
}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("case", list(CASES))
def test_square_wave_excitation_with_stick_slip(fmu_file, version, case):
    """The criterion: ME (CVode) and CS agree on every running extreme to 1e-6
    relative. CS runs at tolerance 1e-10, ME with CVode at rtol 1e-10; measured
    (FMI 2.0): 7e-9 relative for the a_base case, 5e-8 for the force port (whose
    rebound passes x = -0.045 m, the tanh fit's valid bound, by 0.7 mm: the model is
    the same in both interfaces there, so they still agree)."""
    fmu = archives(fmu_file)[version]
    start, (name, amplitude, offset) = CASES[case]
    signal = square_wave(name, amplitude, offset, 0.2, 1.0)
    cs = extremes(fmu, "CoSimulation", start, signal, 1.0, relative_tolerance=1e-10)
    me = extremes(fmu, "ModelExchange", start, signal, 1.0, solver="CVode",
                  relative_tolerance=1e-10)
    # The body did slip and stick: it moved both ways and the base force swung.
    assert cs["x_max"] > 1e-4 and cs["x_min"] < cs["x_max"] - 1e-4, cs
    for k in EXTREMES:
        assert me[k] == pytest.approx(cs[k], rel=1e-6, abs=1e-9), (k, me, cs)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_tolerances_are_clamped_or_refused_in_both_versions(fmu_file, version):
    """fmi2SetupExperiment and fmi3EnterInitializationMode take the same tolerances: a
    looser one than 1e-3 runs at 1e-3 (with a warning: the results are those of 1e-3 to
    the bit), one below 1e-14 is refused (fmpy raises on the error status)."""
    fmu = archives(fmu_file)[version]
    out = ["x_max", "x_min", "a_body_peak"]

    def run(tol):
        res = fmpy.simulate_fmu(fmu, stop_time=2.0, output_interval=1e-2, output=out,
                                relative_tolerance=tol)
        return [float(res[k][-1]) for k in out]

    assert run(0.5) == run(1e-3)
    assert run(1e-3)[0] == pytest.approx(0.6999221, abs=1e-4)
    with pytest.raises(Exception):
        run(1e-20)
