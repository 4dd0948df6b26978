"""Shared helpers of the Python harness for the QzsIsolator FMU (SPEC.md).

- locate the FMU (``target/fmu/QzsIsolator.fmu``, or the env variable ``QZS_FMU``),
- run scenarios with ``fmpy.simulate_fmu`` (start values, stop time, output interval,
  an optional ``a_base`` input signal),
- extract the paper's quantities (SPEC section 4) from a sampled result,
- evaluate R(x) and f(x) of SPEC section 1 in Python (for overlays and the reference),
- write Markdown/CSV tables and PNG plots into ``target/report/``.

Sign conventions (SPEC section 1): x, v, a_base, a_body positive downward; R(x) and
F_friction positive when they push the body up; F_base positive downward.
"""

from __future__ import annotations

import atexit
import csv
import math
import os
import shutil
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FMU = REPO_ROOT / "target" / "fmu" / "QzsIsolator.fmu"
# What scripts/paper builds (this machine's platform only), used while the full archive
# has not been built.
HOST_ONLY_FMU = REPO_ROOT / "target" / "fmu" / "host-only" / "QzsIsolator.fmu"
REPORT_DIR = REPO_ROOT / "target" / "report"

# SPEC section 2 defaults (alpha in rad, as in the FMU; SPEC gives 65 deg and 12 deg)
DEFAULTS = dict(
    m=142.85, g=9.82, spring_model=1,
    h=53500.0, k=6.5, d=1.74, a=50302.12, x0=0.045,
    l1=0.60, l2=0.59, c1=57900.0, c2=6960.0,
    alpha1=math.radians(65.0), alpha2=math.radians(12.0),
    c_lin=31173.0, friction_model=2, b0=3366.69, x_star=0.35, c_v=0.0,
    x_start=0.0, v_start=5.291634914655725,
)

OUTPUTS = ["x", "v", "a_body", "F_spring", "F_friction", "F_base", "E_dissipated",
           "x_max", "x_min", "a_body_peak", "a_body_max", "a_body_min", "F_base_max",
           "F_base_min", "x_base", "v_base", "stuck", "sliding",
           # validity, stroke and residual motion (the run's records)
           "in_valid_range", "t_left_valid_range", "stroke_margin", "stop_contacts",
           "t_last_stick", "residual_amplitude", "x_offset"]

# The columns of every report's validity table (validity_rows): what a result means.
VALIDITY_COLUMNS = ["run", "in_valid_range", "t_left_valid_range [s]", "x_min [m]",
                    "stroke_margin [m]", "stop_contacts", "x at the end [m]", "stuck at the end",
                    "x_offset [m]", "residual_amplitude [m]", "t_last_stick [s]"]

SPRING_MODELS = {1: "tanh", 2: "geometric", 3: "linear"}
FRICTION_MODELS = {0: "none", 1: "constant", 2: "variable"}

IMPACT_ENERGY = 2000.0  # J, the paper's impact

# SPEC section 4, case 1 (constant friction)
CASE1_START_VALUES = dict(friction_model=1, x0=0.0, b0=2805.57)
CASE1_PAPER_X_MAX = 0.703  # m, eq. 4
# Paper case 2 (the defaults): lower stop x_max and first upper stop x_2 of the model,
# from the independent scipy solution (qzs.reference.reference_first_oscillation,
# DOP853 at rtol 1e-12, stops and kinks as events). Tests compare the FMU with these.
CASE2_X_MAX_REFERENCE = 0.699922097718  # m
CASE2_X_MIN_REFERENCE = -0.110033788731  # m

# SPEC section 4, case 2 (defaults): (key, label, paper value, unit)
CASE2_ROWS = [
    ("v_x_star_down", "velocity at x = x_star going down", 4.12, "m/s"),
    ("x_max", "lower stop x_max", 0.70, "m"),
    ("v_x_star_up", "velocity at x = x_star coming up", -0.74, "m/s"),
    ("v_zero_up", "velocity at x = 0 coming up", -1.82, "m/s"),
    ("x_2", "upper stop x_2 (first x_min)", -0.11, "m"),
    ("F_x2", "F(x_2) = R(x_2) - m*g", -5450.0, "N"),
    ("ratio", "ratio |F(x_2)|/(h - a - m*g + b0/2)", 1.56, "1"),
    ("share", "share of impact energy dissipated in the first oscillation", 0.88, "1"),
]


# ---------------------------------------------------------------------------
# FMU location and simulation
# ---------------------------------------------------------------------------

class FmuMissing(FileNotFoundError):
    pass


def fmu_path() -> Path:
    """Path of the FMU every tool uses by default: env QZS_FMU if set, else
    target/fmu/QzsIsolator.fmu (./build-fmu's, every platform), else, when only
    scripts/paper has run, target/fmu/host-only/QzsIsolator.fmu (this machine's)."""
    env = os.environ.get("QZS_FMU")
    if env:
        return Path(env).expanduser().resolve()
    if not DEFAULT_FMU.exists() and HOST_ONLY_FMU.exists():
        return HOST_ONLY_FMU
    return DEFAULT_FMU


def require_fmu() -> Path:
    path = fmu_path()
    if not path.exists():
        raise FmuMissing(
            f"FMU not found at {path}. Build it first with ./build-fmu "
            f"(or point the environment variable QZS_FMU at an existing QzsIsolator.fmu).")
    return path


_EXTRACTED = {}


def _extracted(path: Path):
    """Extract the FMU once per process and read its model description once."""
    import fmpy

    key = (str(path), path.stat().st_mtime)
    if key not in _EXTRACTED:
        unzipdir = fmpy.extract(str(path))
        atexit.register(shutil.rmtree, unzipdir, True)
        md = fmpy.read_model_description(str(path))
        _EXTRACTED[key] = (unzipdir, md)
    return _EXTRACTED[key]


def model_description():
    return _extracted(require_fmu())[1]


def simulate(start_values=None, stop_time=2.0, output_interval=1e-4, input=None,
             output=None, relative_tolerance=None, **kwargs):
    """Run the FMU (Co-Simulation) with fmpy.simulate_fmu and return the result array.

    start_values: dict of parameter name -> value (applied before initialization).
    input: optional structured numpy array with fields ('time', 'a_base').
    output: list of variables to record (default: all SPEC outputs).
    """
    import fmpy

    unzipdir, md = _extracted(require_fmu())
    return fmpy.simulate_fmu(
        unzipdir, model_description=md, fmi_type="CoSimulation",
        start_values=dict(start_values or {}), stop_time=stop_time,
        output_interval=output_interval, input=input,
        output=list(output or OUTPUTS), relative_tolerance=relative_tolerance, **kwargs)


def co_simulation_instance(instance_name):
    """A new instantiated FMI 2.0 Co-Simulation instance of the FMU (fmpy's FMU2Slave),
    for a master loop written by hand, and the value references by name. The caller
    terminates and frees it (fmpy's freeInstance() also unloads the library)."""
    from fmpy.fmi2 import FMU2Slave

    unzipdir, md = _extracted(require_fmu())
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def impact_velocity(energy, m=DEFAULTS["m"]):
    """v_start that gives the body the kinetic energy `energy` (J)."""
    return math.sqrt(2.0 * energy / m)


def full_parameters(start_values=None):
    p = dict(DEFAULTS)
    p.update(start_values or {})
    return p


def half_sine_input(amplitude, duration, stop_time, dt=1e-4):
    """Base shock a_base(t) = -amplitude*sin(pi*t/duration) for 0 <= t <= duration, else 0.

    Negative = the base accelerates upward (SPEC: + is down), i.e. the base is pushed
    up into the body. Samples lie on the communication grid (multiples of dt); fmpy holds
    the value at the start of each communication step for the whole step (unless asked
    to send input derivatives: see examples/input_interpolation.py), so the FMU sees a
    zero-order hold of this signal.
    """
    n = int(round(duration / dt))
    t_pulse = np.arange(n + 1) * dt
    a_pulse = -amplitude * np.sin(np.pi * t_pulse / duration)
    a_pulse[-1] = 0.0
    times = np.concatenate([t_pulse, [stop_time]])
    values = np.concatenate([a_pulse, [0.0]])
    # F_ext (read only with m_base > 0) too: fmpy warns about an input without a signal.
    sig = np.zeros(len(times), dtype=[("time", np.float64), ("a_base", np.float64),
                                      ("F_ext", np.float64)])
    sig["time"], sig["a_base"] = times, values
    return sig


def zoh_input_at(sig, t, dt):
    """The a_base the FMU actually sees at times t: value at the start of each step."""
    t_left = np.floor(np.asarray(t) / dt + 1e-9) * dt
    return np.interp(t_left, sig["time"], sig["a_base"])


# ---------------------------------------------------------------------------
# SPEC section 1 formulas in Python (independent of the FMU)
# ---------------------------------------------------------------------------

def restoring_force(x, p):
    """R(x), N, positive up, for p['spring_model'] (1 tanh, 2 geometric, 3 linear).

    Geometric: each pair i is two mirror-image springs of rate c_i and unstrained length
    l_i; at s = 0 a spring makes the angle alpha_i with the axis of motion, its frame
    end lies l_i*cos(alpha_i) below and l_i*sin(alpha_i) beside its body end. Moving
    the body down by s gives the length L_i = sqrt((l_i sin a_i)^2 + (l_i cos a_i - s)^2)
    and the pair pushes the body up with 2*c_i*(l_i - L_i)*(l_i cos a_i - s)/L_i.
    """
    s = np.asarray(x, dtype=float) + p["x0"]
    model = int(p["spring_model"])
    if model == 1:
        return p["h"] * np.tanh(p["k"] * s + p["d"]) - p["a"]
    if model == 2:
        total = np.zeros_like(s)
        for l_i, c_i, al in ((p["l1"], p["c1"], p["alpha1"]), (p["l2"], p["c2"], p["alpha2"])):
            ax, lat = l_i * np.cos(al), l_i * np.sin(al)
            length = np.sqrt(lat ** 2 + (ax - s) ** 2)
            total = total + 2.0 * c_i * (l_i - length) * (ax - s) / length
        return total
    if model == 3:
        return p["c_lin"] * s
    raise ValueError(f"spring_model {model}")


def friction_level(x, p):
    """f(x) >= 0, N, for p['friction_model'] (0 none, 1 constant, 2 variable)."""
    x = np.asarray(x, dtype=float)
    model = int(p["friction_model"])
    b0 = p["b0"]
    if model == 0:
        return np.zeros_like(x)
    if model == 1:
        return np.full_like(x, b0 / 2.0)
    if model == 2:
        return np.where(x <= 0.0, 0.0,
                        np.where(x >= p["x_star"], b0 / 2.0, b0 * x / (2.0 * p["x_star"])))
    raise ValueError(f"friction_model {model}")


# ---------------------------------------------------------------------------
# Extraction of the paper quantities from a sampled result
# ---------------------------------------------------------------------------

def _hermite(t0, t1, x0, x1, v0, v1, t):
    """Cubic Hermite interpolation of x on [t0, t1] using the velocities."""
    h = t1 - t0
    s = (t - t0) / h
    h00 = 2 * s ** 3 - 3 * s ** 2 + 1
    h10 = s ** 3 - 2 * s ** 2 + s
    h01 = -2 * s ** 3 + 3 * s ** 2
    h11 = s ** 3 - s ** 2
    return h00 * x0 + h10 * h * v0 + h01 * x1 + h11 * h * v1


def _crossing_time(t, x, v, i, level):
    """Time in [t[i], t[i+1]] where the Hermite interpolant of x equals level (bisection)."""
    a, b = t[i], t[i + 1]
    fa = _hermite(t[i], t[i + 1], x[i], x[i + 1], v[i], v[i + 1], a) - level
    for _ in range(80):
        mid = 0.5 * (a + b)
        fm = _hermite(t[i], t[i + 1], x[i], x[i + 1], v[i], v[i + 1], mid) - level
        if (fm > 0) == (fa > 0):
            a, fa = mid, fm
        else:
            b = mid
    return 0.5 * (a + b)


def _interp(t, y, i, tc):
    return y[i] + (y[i + 1] - y[i]) * (tc - t[i]) / (t[i + 1] - t[i])


def first_crossing(res, level, direction, t_from=0.0, t_to=math.inf):
    """First crossing of x = level, direction +1 (x increasing, downward) or -1 (upward),
    within (t_from, t_to). Returns (time, velocity) or (nan, nan)."""
    t, x, v = res["time"], res["x"], res["v"]
    d = x - level
    if direction > 0:
        idx = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
    else:
        idx = np.nonzero((d[:-1] > 0) & (d[1:] <= 0))[0]
    idx = idx[(t[idx + 1] > t_from) & (t[idx] < t_to)]
    if len(idx) == 0:
        return math.nan, math.nan
    i = int(idx[0])
    tc = _crossing_time(t, x, v, i, level)
    return tc, _interp(t, v, i, tc)


def turning_point(res, direction, t_from=0.0):
    """First stop after t_from: direction +1 = lower stop (v goes from > 0 to <= 0),
    -1 = upper stop (v goes from < 0 to >= 0). Returns (index i of the last sample
    before the stop, time of v = 0, x at that time).

    At a stop the acceleration jumps (the friction force reverses), so the samples after
    the stop are not used: v and x are extrapolated from sample i with the acceleration
    of the last interval before the stop (backward difference of v)."""
    t, x, v = res["time"], res["x"], res["v"]
    if direction > 0:
        idx = np.nonzero((v[:-1] > 0) & (v[1:] <= 0))[0]
    else:
        idx = np.nonzero((v[:-1] < 0) & (v[1:] >= 0))[0]
    idx = idx[t[idx + 1] > t_from]
    if len(idx) == 0:
        return None, math.nan, math.nan
    i = int(idx[0])
    if i >= 1 and v[i - 1] != 0.0:
        acc = (v[i] - v[i - 1]) / (t[i] - t[i - 1])
    else:
        acc = (v[i + 1] - v[i]) / (t[i + 1] - t[i])
    tau = -v[i] / acc
    tau = min(max(tau, 0.0), t[i + 1] - t[i])
    return i, t[i] + tau, x[i] + v[i] * tau + 0.5 * acc * tau * tau


def _extrapolate_in_x(x, y, i, x_target):
    """y (a function of x along the branch before a stop) at x_target, linear in x from
    samples i-1 and i. Near a stop x changes by ~a*dt^2/2 per sample, so this is far
    more accurate than interpolating in time across the stop."""
    if i >= 1 and x[i] != x[i - 1]:
        return float(y[i] + (y[i] - y[i - 1]) / (x[i] - x[i - 1]) * (x_target - x[i]))
    return float(y[i])


def paper_quantities(res, start_values=None):
    """The SPEC section 4 quantities of the first oscillation of a sampled FMU result.

    Crossings of x_star / 0 are located on the Hermite interpolant of (x, v) between the
    samples, velocities are interpolated linearly; x_max is the FMU's own x_max output
    (event-located) at the end of the first downward stroke; x_2 is x at the first
    upper stop (v = 0) after x_max, extrapolated from the last sample before the stop
    (see turning_point); F(x_2) = F_spring - m*g and E_dissipated are taken at x_2,
    linearly in x from the last two samples before the stop. If the body sticks at the upper stop (v exactly 0 and
    `stuck`), the values of the first stuck sample are taken (they no longer change).
    """
    p = full_parameters(start_values)
    m, g = p["m"], p["g"]
    t, x, v = res["time"], res["x"], res["v"]
    q = {"E_impact": 0.5 * m * p["v_start"] ** 2}

    i1, t1, x1 = turning_point(res, +1)
    q["t_x_max"] = t1
    if i1 is None:
        q.update(x_max=math.nan, x_max_sampled=math.nan)
    else:
        q["x_max"] = float(res["x_max"][i1 + 1])  # exact extreme reported by the FMU
        q["x_max_sampled"] = float(x1)
    q["t_x_star_down"], q["v_x_star_down"] = first_crossing(res, p["x_star"], +1, 0.0, t1)
    i2, t2, x2 = turning_point(res, -1, t1 if i1 is not None else math.inf)
    q["t_x_star_up"], q["v_x_star_up"] = first_crossing(res, p["x_star"], -1, t1, t2)
    q["t_zero_up"], q["v_zero_up"] = first_crossing(res, 0.0, -1, t1, t2)
    if i2 is None:
        q.update(t_x_2=math.nan, x_2=math.nan, F_x2=math.nan, E_x2=math.nan,
                 stuck_at_x2=False, x_min_output=math.nan)
    else:
        stuck = bool(res["stuck"][i2 + 1]) and v[i2 + 1] == 0.0
        if stuck:
            j = i2 + 1
            q["t_x_2"] = float(t[j])
            q["x_2"] = float(x[j])
            q["F_x2"] = float(res["F_spring"][j]) - m * g
            q["E_x2"] = float(res["E_dissipated"][j])
        else:
            q["t_x_2"] = t2
            q["x_2"] = float(x2)
            q["F_x2"] = _extrapolate_in_x(x, res["F_spring"], i2, x2) - m * g
            q["E_x2"] = _extrapolate_in_x(x, res["E_dissipated"], i2, x2)
        q["stuck_at_x2"] = stuck
        q["x_min_output"] = float(res["x_min"][i2 + 1])
    q["ratio"] = abs(q["F_x2"]) / (p["h"] - p["a"] - m * g + p["b0"] / 2.0)
    q["share"] = q["E_x2"] / q["E_impact"]
    q["eq8_balance"] = (q["x_max"] - q["x_2"]) * p["b0"]
    return q


def rel_diff(model, paper):
    return (model - paper) / abs(paper)


# ---------------------------------------------------------------------------
# Static probe of R(x) through the FMU
# ---------------------------------------------------------------------------

def probe_spring_force(xs, start_values=None):
    """F_spring reported by the FMU right after initialization with x_start = x, for
    each x in xs (one instance, fmi2Reset between the points). This is the FMU's R(x)."""
    from fmpy.fmi2 import FMU2Slave

    unzipdir, md = _extracted(require_fmu())
    vr = {v.name: v for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
    fmu.instantiate()
    out = []
    try:
        for x in xs:
            fmu.setupExperiment(startTime=0.0)
            values = dict(start_values or {})
            values["x_start"] = float(x)
            values.setdefault("v_start", 0.0)
            for name, value in values.items():
                var = vr[name]
                if var.type in ("Integer", "Enumeration"):
                    fmu.setInteger([var.valueReference], [int(value)])
                else:
                    fmu.setReal([var.valueReference], [float(value)])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            out.append(fmu.getReal([vr["F_spring"].valueReference])[0])
            fmu.reset()
    finally:
        fmu.freeInstance()
    return np.array(out)


# ---------------------------------------------------------------------------
# Report output
# ---------------------------------------------------------------------------

def report_dir() -> Path:
    REPORT_DIR.mkdir(parents=True, exist_ok=True)
    return REPORT_DIR


def fmt(value, digits=6):
    """Number -> string with `digits` significant digits (n/a for NaN, yes/no for bool)."""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if isinstance(value, (int, np.integer)):
        return str(value)
    return f"{float(value):.{digits}g}"


def pct(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{100.0 * value:+.2f} %"


def markdown_table(headers, rows):
    lines = ["| " + " | ".join(h.replace("|", "\\|") for h in headers) + " |",
             "|" + "|".join("---" for _ in headers) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(fmt(c).replace("|", "\\|") for c in row) + " |")
    return "\n".join(lines)


def write_csv(path, headers, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(headers)
        for row in rows:
            w.writerow([repr(float(c)) if isinstance(c, (float, np.floating)) else c
                        for c in row])


def validity_rows(runs):
    """One row per (label, result) of `runs`: whether the motion stayed in the valid
    range of the restoring-force characteristic (and when it left), the stroke margin
    and end-stop contacts, and the end state (residual motion), from the FMU's outputs
    at the end of the run."""
    rows = []
    for label, res in runs:
        end = {k: res[k][-1] for k in ("in_valid_range", "t_left_valid_range", "x_min",
                                       "stroke_margin", "stop_contacts", "x", "stuck",
                                       "x_offset", "residual_amplitude", "t_last_stick")}
        rows.append([label, bool(end["in_valid_range"]),
                     float(end["t_left_valid_range"]) if not end["in_valid_range"] else "-",
                     float(end["x_min"]), float(end["stroke_margin"]), int(end["stop_contacts"]),
                     float(end["x"]), bool(end["stuck"]), float(end["x_offset"]),
                     float(end["residual_amplitude"]),
                     float(end["t_last_stick"]) if end["t_last_stick"] >= 0 else "-"])
    return rows


def validity_text(runs):
    """The validity section of a report: the table of validity_rows and what it says."""
    rows = validity_rows(runs)
    left = [r[0] for r in rows if not r[1]]
    note = ("Every run stayed inside the valid range of the restoring-force characteristic."
            if not left else
            f"**Outside the model's validity:** {', '.join(left)} left the range where the "
            "restoring-force characteristic is valid (the tanh fit holds for x >= -x0); the "
            "results after t_left_valid_range are the fit's extrapolation.")
    return note + "\n\n" + markdown_table(VALIDITY_COLUMNS, rows)


def write_report(name, title, sections, csv_headers, csv_rows, figures=(), runs=()):
    """Write target/report/<name>.md (sections: list of (heading, markdown text)) and
    target/report/<name>.csv. figures: list of (png file name, caption). runs: the
    (label, result) pairs the report is made of; their validity and end state become
    a section of the report and target/report/<name>_validity.csv, so that no result
    table is read without knowing whether it is inside the model's validity."""
    out = report_dir()
    parts = [f"# {title}", ""]
    if runs:
        sections = list(sections) + [("Validity and end state", validity_text(runs))]
        write_csv(out / f"{name}_validity.csv", VALIDITY_COLUMNS, validity_rows(runs))
    for heading, text in sections:
        if heading:
            parts += [f"## {heading}", ""]
        parts += [text, ""]
    if figures:
        parts += ["## Figures", ""]
        for png, caption in figures:
            parts += [f"![{caption}]({png})", "", f"*{caption}*", ""]
    parts.append(f"FMU: `{fmu_path()}`")
    (out / f"{name}.md").write_text("\n".join(parts) + "\n")
    write_csv(out / f"{name}.csv", csv_headers, csv_rows)
    return out / f"{name}.md"


def _pyplot():
    """matplotlib.pyplot with the Agg backend (files only), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def new_figure(title, xlabel, ylabel, figsize=(8, 5)):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=figsize)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def save_figure(fig, name):
    path = report_dir() / name
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path


def run_script(main):
    """Entry point of the scenario scripts: run main(), exit 2 with a hint if no FMU."""
    import sys

    try:
        main()
    except FmuMissing as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


def case2_table_rows(q, ref=None):
    """Rows (label, unit, paper, FMU, FMU vs paper, [reference, FMU - reference])."""
    rows = []
    for key, label, paper, unit in CASE2_ROWS:
        row = [label, unit, paper, q[key], pct(rel_diff(q[key], paper))]
        if ref is not None:
            row += [ref[key], f"{q[key] - ref[key]:+.2e}"]
        rows.append(row)
    return rows


def reference_case2_quantities(ref_events, start_values=None):
    """Add ratio and share to the scipy reference's event dict (same keys as
    paper_quantities)."""
    p = full_parameters(start_values)
    r = dict(ref_events)
    r["ratio"] = abs(r["F_x2"]) / (p["h"] - p["a"] - p["m"] * p["g"] + p["b0"] / 2.0)
    r["share"] = r["E_x2"] / r["E_impact"]
    r["eq8_balance"] = (r["x_max"] - r["x_2"]) * p["b0"]
    return r
