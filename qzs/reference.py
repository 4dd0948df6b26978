"""Independent reference solution of the SPEC section 1 equations in Python/scipy.

This does not use the FMU or the Rust code: it integrates

    m*x'' = m*g - m*a_base - R(x) - c_v*v - sign(v)*f(x)

with scipy's DOP853 at a tight tolerance (rtol 1e-12), switching the friction
direction at every stop (v = 0) and sticking when |m*g - m*a_base - R(x)| <= f(x).
It supports a constant base acceleration only (the impact scenarios use a_base = 0),
which is all it is needed for: a tight-tolerance yardstick for the FMU's paper numbers.

The formulas for R(x) and f(x) live in qzs.fmu (restoring_force, friction_level).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .fmu import friction_level, full_parameters, restoring_force


def reference_first_oscillation(start_values=None, stop_time=2.0, output_interval=1e-3,
                                rtol=1e-12, atol=1e-13, a_base=0.0):
    """Integrate one impact scenario; return (events, samples).

    events: dict with the paper quantities located by solve_ivp's event finder:
        v_x_star_down, x_max, t_x_max, v_x_star_up, v_zero_up, x_2, t_x_2,
        F_x2 (= R(x_2) - m*g), E_x2 (dissipated up to x_2), stuck_at_x2, E_impact.
    samples: dict of numpy arrays time, x, v, E_dissipated on the output grid.
    """
    p = full_parameters(start_values)
    m, g, c_v = p["m"], p["g"], p["c_v"]
    x_star = p["x_star"]

    def net_static(x):
        return m * g - m * a_base - restoring_force(x, p)

    def rhs(direction):
        def f(_t, y):
            x, v, _e = y
            fr = friction_level(x, p)
            acc = (net_static(x) - c_v * v - direction * fr) / m
            return [v, acc, fr * abs(v) + c_v * v * v]
        return f

    def stop_event(direction):
        def ev(_t, y):
            return y[1]
        ev.terminal = True
        # sliding down: v falls through 0; sliding up: v rises through 0
        ev.direction = -1.0 if direction > 0 else 1.0
        return ev

    def level_event(level):
        def ev(_t, y):
            return y[0] - level
        ev.terminal = False
        ev.direction = 0.0
        return ev

    t_grid = np.arange(0.0, stop_time + 0.5 * output_interval, output_interval)
    t_grid = t_grid[t_grid <= stop_time + 1e-12]
    xs = np.full_like(t_grid, np.nan)
    vs = np.full_like(t_grid, np.nan)
    es = np.full_like(t_grid, np.nan)

    ev = dict(v_x_star_down=math.nan, x_max=math.nan, t_x_max=math.nan,
              v_x_star_up=math.nan, v_zero_up=math.nan, x_2=math.nan, t_x_2=math.nan,
              F_x2=math.nan, E_x2=math.nan, stuck_at_x2=False,
              E_impact=0.5 * m * p["v_start"] ** 2)

    t, y = 0.0, np.array([p["x_start"], p["v_start"], 0.0])
    stops = 0

    def initial_direction(x, v):
        if v > 0:
            return 1
        if v < 0:
            return -1
        net = net_static(x)
        if abs(net) <= friction_level(x, p):
            return 0
        return 1 if net > 0 else -1

    direction = initial_direction(y[0], y[1])
    while t < stop_time:
        if direction == 0:  # stuck for good (constant a_base)
            mask = t_grid >= t - 1e-15
            xs[mask], vs[mask], es[mask] = y[0], 0.0, y[2]
            break
        events = [stop_event(direction), level_event(x_star), level_event(0.0)]
        sol = solve_ivp(rhs(direction), (t, stop_time), y, method="DOP853", rtol=rtol,
                        atol=atol, events=events, dense_output=True)
        t_end = sol.t[-1]
        mask = (t_grid >= t) & (t_grid <= t_end)
        if mask.any():
            yy = sol.sol(t_grid[mask])
            xs[mask], vs[mask], es[mask] = yy
        # crossings of x_star and 0 in this segment
        for te, ye in zip(sol.t_events[1], sol.y_events[1]):
            if stops == 0 and ye[1] > 0 and math.isnan(ev["v_x_star_down"]):
                ev["v_x_star_down"] = ye[1]
            elif stops == 1 and ye[1] < 0 and math.isnan(ev["v_x_star_up"]):
                ev["v_x_star_up"] = ye[1]
        for te, ye in zip(sol.t_events[2], sol.y_events[2]):
            if stops == 1 and ye[1] < 0 and math.isnan(ev["v_zero_up"]):
                ev["v_zero_up"] = ye[1]
        if sol.status != 1:  # reached stop_time
            break
        t = sol.t_events[0][0]
        y = sol.y_events[0][0].copy()
        y[1] = 0.0
        new_direction = initial_direction(y[0], 0.0)
        stops += 1
        if stops == 1:
            ev["x_max"], ev["t_x_max"] = y[0], t
        elif stops == 2:
            ev["x_2"], ev["t_x_2"] = y[0], t
            ev["F_x2"] = restoring_force(y[0], p) - m * g
            ev["E_x2"] = y[2]
            ev["stuck_at_x2"] = new_direction == 0
        direction = new_direction

    samples = dict(time=t_grid, x=xs, v=vs, E_dissipated=es)
    return ev, samples


def reference_ramped_input(pieces, t_end, start_values=None, rtol=1e-12, atol=1e-13):
    """Reference for an input that is linear on each communication step: `pieces` is a
    list of (t_i, a_i, s_i), the base acceleration a_i + s_i (t - t_i) on [t_i, t_{i+1})
    (the last piece runs to t_end). It may jump at t_i, as fmpy's lagged slopes make it.
    Integrates m x'' = m (g - a(t)) - R(x) - c_v v - sign(v) f(x) with scipy's DOP853,
    with the stops and, while stuck, the breakaway where |m (g - a(t)) - R(x)| reaches
    f(x) located as events. Returns x at every t_i and at t_end.
    """
    p = full_parameters(start_values)
    m, g, c_v = p["m"], p["g"], p["c_v"]

    def held_force(x, a):
        return m * (g - a) - float(restoring_force(x, p))

    def level(x):
        return float(friction_level(x, p))

    def at_rest(x, a):
        need = held_force(x, a)
        if abs(need) <= level(x):
            return 0
        return 1 if need > 0 else -1

    y = np.array([p["x_start"], p["v_start"], 0.0])
    first_a = pieces[0][1]
    direction = (1 if y[1] > 0 else -1) if y[1] != 0 else at_rest(y[0], first_a)
    xs = [y[0]]
    ends = [piece[0] for piece in pieces[1:]] + [t_end]
    for (t0, a0, slope), t1 in zip(pieces, ends):
        def a_of(t, t0=t0, a0=a0, slope=slope):
            return a0 + slope * (t - t0)
        t = t0
        if direction == 0 or y[1] == 0.0:
            direction = at_rest(y[0], a_of(t0))
        while t < t1:
            if direction == 0:
                def breakaway(tt, yy):
                    return level(yy[0]) - abs(held_force(yy[0], a_of(tt)))
                breakaway.terminal, breakaway.direction = True, -1.0
                sol = solve_ivp(lambda tt, yy: [0.0, 0.0, 0.0], (t, t1), y, method="DOP853",
                                rtol=rtol, atol=atol, events=[breakaway])
            else:
                def rhs(tt, yy, s=direction):
                    f = s * level(yy[0])
                    acc = (held_force(yy[0], a_of(tt)) - c_v * yy[1] - f) / m
                    return [yy[1], acc, (f + c_v * yy[1]) * yy[1]]

                def stop(_tt, yy, s=direction):
                    return s * yy[1]
                stop.terminal, stop.direction = True, -1.0
                sol = solve_ivp(rhs, (t, t1), y, method="DOP853", rtol=rtol, atol=atol,
                                events=[stop])
            if sol.status != 1:
                y = sol.y[:, -1]
                break
            t, y = sol.t_events[0][0], sol.y_events[0][0].copy()
            if direction == 0:
                direction = 1 if held_force(y[0], a_of(t)) > 0 else -1
            else:
                y[1] = 0.0
                direction = at_rest(y[0], a_of(t))
        xs.append(y[0])
    return np.array(xs)
