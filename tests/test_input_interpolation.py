"""Interpolated inputs (examples/input_interpolation.py): an 11 ms, 15 g half-sine table at
1 ms communication steps into a body stuck in equilibrium with constant friction."""

from __future__ import annotations

import numpy as np
import pytest

from example_scripts import load

I = load("input_interpolation")


@pytest.fixture(scope="module")
def shock():
    times, values = I.table()
    forward = I.master(times, values, interpolate=True)
    x0 = forward[0]
    return times, values, forward, x0


def worst(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def test_a_forward_slope_master_gets_the_piecewise_linear_table(shock):
    # Reference: scipy (DOP853, rtol 1e-12) with the table interpolated linearly, stops
    # and breakaway as events. Measured 2.6e-12 m; bound 1e-6 m. The staircase of the
    # same table is 4e-4 m off: what interpolation removes.
    times, values, forward, x0 = shock
    linear = I.reference(I.forward_pieces(times, values), times[-1], x0)
    assert worst(forward, linear) < 1e-6
    staircase = I.master(times, values, interpolate=False)
    assert worst(staircase, linear) > 1e-4
    # The staircase is right about its own input (held values): 7e-13 m.
    assert worst(staircase, I.reference(I.held_pieces(times, values), times[-1], x0)) < 1e-6


def test_fmpy_set_input_derivatives_follows_the_lagged_slopes_it_sends(shock):
    # fmpy 0.3.32 sends the slope of the segment ending at each point (and needs its
    # derivative buffer resized for two inputs, which fmpy_input_derivatives does).
    times, values, _, x0 = shock
    res, sent = I.fmpy_interpolated(times, values)
    pieces = [p for p in I.sent_pieces(sent) if p[0] < times[-1]]
    assert len(pieces) == len(times) - 1
    for i, (t, value, slope) in enumerate(pieces[1:], start=1):
        assert t == pytest.approx(times[i], abs=1e-12)
        assert value == pytest.approx(values[i], abs=1e-9)
        assert slope == pytest.approx((values[i] - values[i - 1]) / I.STEP, abs=1e-6), i
    lagged = I.reference(pieces, times[-1], x0)
    assert worst(res["x"][:len(lagged)], lagged) < 1e-6
    # ...which is not the table: the lag costs about as much as the staircase.
    linear = I.reference(I.forward_pieces(times, values), times[-1], x0)
    assert worst(res["x"][:len(linear)], linear) > 1e-4


def test_fmpy_unpatched_cannot_send_derivatives_for_two_inputs():
    # The caveat the README documents: fmpy's fixed 9-element buffer.
    times, values = I.table(points=5)
    signal = np.zeros(len(times), dtype=[("time", np.float64), ("a_base", np.float64),
                                         ("F_ext", np.float64)])
    signal["time"], signal["a_base"] = times, values
    with pytest.raises(ValueError, match="same size"):
        I.H.simulate(I.START_VALUES, stop_time=times[-1], output_interval=I.STEP,
                     input=signal, output=["x"], set_input_derivatives=True)
