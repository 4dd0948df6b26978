"""Shared pieces of the benchmark scripts (work_precision.py, compare_scipy.py,
sweep_plot.py, bench_report.py): paths, timing, tables, and the isolator integrated
with scipy's solve_ivp the careful way.

The careful scipy solution integrates the SPEC section 1 equations as the FMU does:
one smooth right-hand side per segment (friction direction from the mode, the piece
of the friction law valid where the segment starts, continued past its end), and
terminal events at every point where that right-hand side stops being valid: the
stops (v = 0, then stick or turn back) and the kinks of the friction law (x = 0 and
x = x_star), restarting solve_ivp at each. This is the stop/stick logic of
qzs/reference.py with the kinks made terminal too; the formulas of R(x) and f(x)
are those of qzs.fmu (restoring_force, friction_level), written for scalars
(math instead of numpy) so that the right-hand side costs what a careful Python
user's would. ``check_formulas`` compares them with qzs.fmu.

State [x, v, E_dissipated], relative tolerance rtol and absolute tolerances
rtol*[1e-3 m, 1e-2 m/s, 1e-3 J], as in the FMU (src/simulation.rs).
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

REPO_ROOT = Path(__file__).resolve().parent.parent
BENCH_DIR = REPO_ROOT / "target" / "report" / "bench"
ABSOLUTE_SCALE = np.array([1e-3, 1e-2, 1e-3])
STOP_TIME = 2.0
OUTPUT_INTERVAL = 1e-3

from qzs.fmu import DEFAULTS, friction_level, restoring_force  # noqa: E402


def bench_dir() -> Path:
    BENCH_DIR.mkdir(parents=True, exist_ok=True)
    return BENCH_DIR


def write_json(name, data):
    path = bench_dir() / name
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return path


def read_json(name):
    path = BENCH_DIR / name
    return json.loads(path.read_text()) if path.exists() else None


def time_call(fn, min_runs=3, budget=0.5, max_runs=1000):
    """Runs fn() at least min_runs times and for at least `budget` seconds; returns
    (median seconds, min seconds, runs, last result)."""
    times, result = [], None
    start = time.perf_counter()
    while len(times) < max_runs and (len(times) < min_runs or time.perf_counter() - start < budget):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), len(times), result


def markdown_table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def python_for_report():
    return f"Python {sys.version.split()[0]}, numpy {np.__version__}, scipy {__import__('scipy').__version__}"


def time_grid():
    n = int(round(STOP_TIME / OUTPUT_INTERVAL))
    return np.arange(n + 1) * OUTPUT_INTERVAL


# ---------------------------------------------------------------------------
# The model, scalar formulas
# ---------------------------------------------------------------------------

def parameters(**overrides):
    p = dict(DEFAULTS)
    p.update(overrides)
    return p


def spring(p):
    """R(x) as a scalar function (SPEC section 1, the three models)."""
    x0 = p["x0"]
    model = int(p["spring_model"])
    if model == 1:
        h, k, d, a = p["h"], p["k"], p["d"], p["a"]
        return lambda x: h * math.tanh(k * (x + x0) + d) - a
    if model == 2:
        pairs = [(p["l1"], p["c1"], p["alpha1"]), (p["l2"], p["c2"], p["alpha2"])]
        geo = [(l_i, 2.0 * c_i, l_i * math.cos(al), (l_i * math.sin(al)) ** 2) for l_i, c_i, al in pairs]

        def r_geometric(x):
            s = x + x0
            total = 0.0
            for l_i, c2, ax, lat2 in geo:
                u = ax - s
                length = math.sqrt(lat2 + u * u)
                total += c2 * (l_i - length) * u / length
            return total
        return r_geometric
    if model == 3:
        c = p["c_lin"]
        return lambda x: c * (x + x0)
    raise ValueError(f"spring_model {model}")


def level(p, x):
    """f(x), the friction level (scalar)."""
    model = int(p["friction_model"])
    if model == 0:
        return 0.0
    if model == 1 or x >= p["x_star"]:
        return 0.5 * p["b0"]
    return 0.0 if x <= 0.0 else 0.5 * p["b0"] * x / p["x_star"]


def check_formulas(p):
    """The scalar R and f agree with qzs.fmu's (the harness's formulas)."""
    r = spring(p)
    for x in np.linspace(-0.2, 0.8, 41):
        assert abs(r(x) - float(restoring_force(x, p))) <= 1e-9 * (1.0 + abs(r(x))), x
        assert abs(level(p, x) - float(friction_level(x, p))) <= 1e-12, x


def piece_of(p, x, direction):
    """The piece of the friction law a segment starting at x in `direction` uses
    (at a kink: the piece the body moves into), as src/model/friction.rs."""
    if int(p["friction_model"]) != 2:
        return "sat"
    if x < 0.0 or (x == 0.0 and direction <= 0):
        return "zero"
    if x < p["x_star"] or (x == p["x_star"] and direction < 0):
        return "ramp"
    return "sat"


def make_rhs(p, direction, piece):
    m, g, cv = p["m"], p["g"], p["c_v"]
    r = spring(p)
    model = int(p["friction_model"])
    if model == 0 or piece == "zero":
        ramp, const = 0.0, 0.0
    elif piece == "ramp" and model == 2:
        ramp, const = 0.5 * p["b0"] / p["x_star"], 0.0
    else:
        ramp, const = 0.0, 0.5 * p["b0"]
    s = float(direction)

    def rhs(_t, y):
        x, v = y[0], y[1]
        fr = ramp * x + const
        return [v, g - (r(x) + cv * v + s * fr) / m, s * fr * v + cv * v * v]
    return rhs


def _stop_event(direction):
    def stop(_t, y):
        return y[1]
    stop.terminal = True
    stop.direction = -1.0 if direction > 0 else 1.0
    return stop


def _level_event(value, direction):
    def kink(_t, y):
        return y[0] - value
    kink.terminal = True
    kink.direction = 1.0 if direction > 0 else -1.0
    kink.level = value
    return kink


def kink_events(p, piece, direction):
    """The kink the segment can reach (the one it starts on cannot be crossed again
    before the stop, x being monotone while sliding)."""
    if int(p["friction_model"]) != 2:
        return []
    if piece == "zero" and direction > 0:
        return [_level_event(0.0, 1)]
    if piece == "ramp":
        return [_level_event(p["x_star"], 1)] if direction > 0 else [_level_event(0.0, -1)]
    if piece == "sat" and direction < 0:
        return [_level_event(p["x_star"], -1)]
    return []


def at_rest(p, x):
    """0 stuck, else the direction the body breaks away in (a_base = 0)."""
    applied = p["m"] * p["g"] - spring(p)(x)
    if abs(applied) <= level(p, x):
        return 0
    return 1 if applied > 0 else -1


def careful_run(p, method="DOP853", rtol=1e-8, restart_at_kinks=True, grid=None):
    """The 2 s impact with solve_ivp, restarted at every event. Returns a dict:
    x (on the grid), x_max, x_min, nfev, segments, stops, stuck."""
    grid = time_grid() if grid is None else grid
    atol = rtol * ABSOLUTE_SCALE
    xs = np.full(grid.shape, np.nan)
    t, y = 0.0, np.array([p["x_start"], p["v_start"], 0.0])
    direction = 1 if y[1] > 0 else (-1 if y[1] < 0 else at_rest(p, y[0]))
    x_max = x_min = y[0]
    nfev = segments = stops = 0
    filled = -1  # last grid index filled
    stuck = False
    while t < STOP_TIME:
        if direction == 0:
            xs[filled + 1:] = y[0]
            stuck = True
            break
        piece = piece_of(p, y[0], direction) if restart_at_kinks else None
        if restart_at_kinks:
            rhs = make_rhs(p, direction, piece)
            events = [_stop_event(direction)] + kink_events(p, piece, direction)
        else:
            rhs = _whole_law_rhs(p, direction)
            events = [_stop_event(direction)]
        t_eval = grid[filled + 1:]
        sol = solve_ivp(rhs, (t, STOP_TIME), y, method=method, rtol=rtol, atol=atol,
                        events=events, t_eval=t_eval)
        nfev += sol.nfev
        segments += 1
        n = len(sol.t)
        xs[filled + 1:filled + 1 + n] = sol.y[0]
        filled += n
        if sol.status != 1:
            y = sol.y[:, -1]
            break
        which = next(i for i, te in enumerate(sol.t_events) if len(te))
        t = float(sol.t_events[which][0])
        y = np.array(sol.y_events[which][0], dtype=float)
        if which == 0:  # stop
            y[1] = 0.0
            stops += 1
            x_max, x_min = max(x_max, y[0]), min(x_min, y[0])
            direction = at_rest(p, y[0])
        else:  # kink: keep the direction, switch the piece
            y[0] = events[which].level
    x_end = xs[-1] if not np.isnan(xs[-1]) else y[0]
    return dict(x=xs, x_max=max(x_max, x_end), x_min=min(x_min, x_end), nfev=int(nfev),
                segments=segments, stops=stops, stuck=stuck)


def _whole_law_rhs(p, direction):
    """The friction law with its kinks inside the right-hand side (no kink events)."""
    m, g, cv = p["m"], p["g"], p["c_v"]
    r = spring(p)
    s = float(direction)

    def rhs(_t, y):
        x, v = y[0], y[1]
        fr = level(p, x)
        return [v, g - (r(x) + cv * v + s * fr) / m, s * fr * v + cv * v * v]
    return rhs


def python_exe_note():
    return os.path.basename(sys.executable)
