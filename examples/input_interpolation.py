"""Interpolated inputs (canInterpolateInputs): a shock table at 1 ms without the staircase.

A co-simulation master normally holds each input over the communication step. The FMU
also accepts the input's time derivatives with it (fmi2SetRealInputDerivatives, orders 1
and 2): the input then follows its Taylor polynomial over the step, which the FMU's
integrator integrates exactly. A master that sends, with each table value, the slope of
the table segment *ahead* gets the solution for the piecewise-linear table.

The case: an 11 ms, 15 g half-sine shock from below, tabulated on the 1 ms communication
grid, into the isolator at rest in equilibrium with constant friction (stuck until the
shock breaks it away inside a step). Three masters, each against the scipy solution of
the input it actually gives (qzs/reference.py, reference_ramped_input):
- the forward-slope master below (fmpy's low-level FMU2Slave): the piecewise-linear table;
- the staircase (no derivatives): how far holding the value is from the linear table;
- fmpy's own simulate_fmu(set_input_derivatives=True). fmpy 0.3.32 sends, at each
  communication point, the slope of the segment that *ends* there, so the input follows a
  lagged polynomial, not the table. It also sizes its derivative buffer for 9 inputs
  (`derivatives=(value_type * 9)()`, then `derivatives[:] = d`), which raises
  "Can only assign sequence of same size" for any other number: with this FMU's two
  inputs it fails. `fmpy_input_derivatives()` below sizes the buffer right and records
  what fmpy sends.

Run: python examples/input_interpolation.py
Writes target/report/input_interpolation.{md,csv}.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from qzs import fmu as H
from qzs.reference import reference_ramped_input

NAME = "input_interpolation"
STEP = 1e-3  # s
PEAK = 15.0 * 9.81  # m/s2
DURATION = 0.011  # s
POINTS = 60
START_VALUES = dict(friction_model=1, v_start=0.0, start_in_equilibrium=True)


def shock(t):
    """The half-sine from below (- down), 0 outside the pulse."""
    return -PEAK * math.sin(math.pi * t / DURATION) if 0.0 <= t <= DURATION else 0.0


def table(points=POINTS, step=STEP):
    """The shock on the communication grid: (times, values)."""
    t = np.arange(points + 1) * step
    return t, np.array([shock(ti) for ti in t])


def master(times, values, interpolate, tolerance=1e-10):
    """Explicit master over fmpy's FMU2Slave: at each point, set a_base to the table value
    and (with `interpolate`) its derivative to the slope of the segment ahead. Returns x at
    every point and x at the start."""
    fmu, vr = H.co_simulation_instance("ramps")
    try:
        fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setInteger([vr["friction_model"]], [START_VALUES["friction_model"]])
        fmu.setReal([vr["v_start"]], [0.0])
        fmu.setBoolean([vr["start_in_equilibrium"]], [True])
        fmu.exitInitializationMode()
        xs = [fmu.getReal([vr["x"]])[0]]
        for i in range(len(times) - 1):
            h = times[i + 1] - times[i]
            fmu.setReal([vr["a_base"]], [values[i]])
            if interpolate:
                fmu.setRealInputDerivatives([vr["a_base"]], [1],
                                            [(values[i + 1] - values[i]) / h])
            fmu.doStep(currentCommunicationPoint=times[i], communicationStepSize=h)
            xs.append(fmu.getReal([vr["x"]])[0])
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return np.array(xs)


def reference(pieces, t_end, x_start):
    sv = dict(START_VALUES, x_start=x_start, start_in_equilibrium=False)
    return reference_ramped_input(pieces, t_end, sv)


def forward_pieces(times, values):
    return [(times[i], values[i], (values[i + 1] - values[i]) / (times[i + 1] - times[i]))
            for i in range(len(times) - 1)]


def held_pieces(times, values):
    return [(times[i], values[i], 0.0) for i in range(len(times) - 1)]


@contextlib.contextmanager
def fmpy_input_derivatives():
    """fmpy's Input with its derivative buffer sized to the inputs (fmpy 0.3.32 allocates 9
    and fails for any other count), recording every (time, values, derivatives) sent."""
    import ctypes

    import fmpy.simulation as S

    sent = []
    original_init, original_apply = S.Input.__init__, S.Input.apply

    def init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        self.continuous = [info._replace(derivatives=(ctypes.c_double * len(info.vrs))())
                           for info in self.continuous]

    def apply(self, time, *args, **kwargs):
        result = original_apply(self, time, *args, **kwargs)
        for info in self.continuous:
            sent.append((time, list(info.values), list(info.derivatives)))
        return result

    S.Input.__init__, S.Input.apply = init, apply
    try:
        yield sent
    finally:
        S.Input.__init__, S.Input.apply = original_init, original_apply


def fmpy_interpolated(times, values):
    """fmpy.simulate_fmu with set_input_derivatives=True; returns (result, what it sent)."""
    # Both inputs (F_ext unused at m_base = 0): fmpy warns about a missing one, and two
    # inputs are what its fixed derivative buffer cannot take.
    signal = np.zeros(len(times), dtype=[("time", np.float64), ("a_base", np.float64),
                                         ("F_ext", np.float64)])
    signal["time"], signal["a_base"] = times, values
    with fmpy_input_derivatives() as sent:
        res = H.simulate(START_VALUES, stop_time=times[-1], output_interval=STEP, input=signal,
                         output=["x"], relative_tolerance=1e-10, set_input_derivatives=True)
    return res, sent


def sent_pieces(sent):
    """The polynomials fmpy gave: the last (value, derivative) sent at each time."""
    by_time = {}
    for time, values, derivatives in sent:
        by_time[time] = (values[0], derivatives[0])
    return [(t, v, d) for t, (v, d) in sorted(by_time.items())]


def main():
    times, values = table()
    forward = master(times, values, interpolate=True)
    staircase = master(times, values, interpolate=False)
    x0 = forward[0]
    ref_linear = reference(forward_pieces(times, values), times[-1], x0)
    ref_held = reference(held_pieces(times, values), times[-1], x0)
    res, sent = fmpy_interpolated(times, values)
    pieces = [pc for pc in sent_pieces(sent) if pc[0] < times[-1]]
    ref_fmpy = reference(pieces, times[-1], x0)
    worst = lambda a, b: float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    rows = [
        ["forward-slope master vs piecewise-linear table", H.fmt(worst(forward, ref_linear), 3)],
        ["staircase master vs its own (held) input", H.fmt(worst(staircase, ref_held), 3)],
        ["staircase master vs piecewise-linear table", H.fmt(worst(staircase, ref_linear), 3)],
        ["fmpy set_input_derivatives vs the lagged polynomial it sent",
         H.fmt(worst(res["x"][:len(ref_fmpy)], ref_fmpy), 3)],
        ["fmpy set_input_derivatives vs piecewise-linear table",
         H.fmt(worst(res["x"][:len(ref_linear)], ref_linear), 3)],
    ]
    H.write_report(NAME, "Interpolated inputs: an 11 ms, 15 g half-sine at 1 ms steps",
                   [("Largest |x| differences over 60 ms (m)",
                     H.markdown_table(["master vs reference", "max |dx| [m]"], rows))],
                   ["t", "a_base", "x_forward_slope", "x_staircase", "x_reference_linear"],
                   np.column_stack([times, values, forward, staircase, ref_linear]).tolist())
    for name, value in rows:
        print(f"{name}: {value} m")


if __name__ == "__main__":
    H.run_script(main)
