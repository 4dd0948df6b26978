"""The paper's isolator for another payload: scaling by dynamic similarity.

The paper's design (the FMU defaults) protects m = 142.85 kg against a 2000 J impact.
For a payload m' and an impact energy E' (or a drop height H: E' = m' g H, impact
velocity sqrt(2 g H)), `scaled_design` returns the start values of the design that
behaves exactly like the paper's, only bigger or smaller in length and time:

    mu     = m' / m                       force scale
    lambda = (E' / m') / (E / m)          length scale (= v'^2 / v^2)

    h, a, b0 (forces)                     * mu
    k (1/m)                               / lambda
    x0, x_star, l1, l2, x_start,
    x_stroke_max, x_stroke_min (lengths)  * lambda
    c1, c2, c_lin, k_stop (N/m)           * mu / lambda
    c_v, c_stop (N.s/m)                   * mu / sqrt(lambda)
    with a Hunt-Crossley stop (stop_law 2, F = delta^n (k_stop + c_stop delta'),
    n = stop_exponent): k_stop               * mu / lambda^n
                        c_stop               * mu / lambda^(n + 1/2)
    m_base (kg)                           * mu
    d, g, alpha1, alpha2, the model
    choices                               unchanged
    v_start                               sqrt(2 E' / m') = sqrt(lambda) * v_start

Why it works: put x' = lambda x and t' = sqrt(lambda) t into
m' x'' = m' g - m' a_base - R'(x') - c_v' v' - sign(v') f'(x'). Accelerations are
unchanged (lambda / sqrt(lambda)^2 = 1), velocities scale by sqrt(lambda), and the rules
above make every force term mu times the paper's at the corresponding point: the tanh
fit R'(x') = mu R(x) (h, a by mu, k by 1/lambda, x0 by lambda), the friction level
f'(x') = mu f(x) (b0 by mu, x_star by lambda), the geometric springs (lengths by
lambda, rates by mu / lambda), a spring or stop rate mu / lambda, a damper
mu / sqrt(lambda), gravity m' g = mu m g. So the scaled design's motion is the paper's
with x' = lambda x, t' = sqrt(lambda) t, a_body' = a_body, forces mu times and energies
mu lambda times the paper's. In particular:
- x = 0 stays the static equilibrium: R scales with the weight m g (R'(0) - m' g is mu
  times the paper's R(0) - m g, which with the paper's tanh fit is 10.4 N, 0.74 % of
  the weight: its equilibrium is x = 0.45 mm, so the scaled one is lambda * 0.45 mm;
  `start_in_equilibrium = true` starts a body at rest exactly there);
- the share of the impact energy dissipated (0.884 in the first oscillation) is the
  paper's;
- the peak body acceleration is the paper's, the stroke lambda times the paper's, and
  every time (of the stops, of sticking) sqrt(lambda) times.

Gravity: the paper uses g = 9.82 m/s2, which is the FMU's default; the standard value
is 9.80665 m/s2 (0.14 % less). Similarity keeps g: the paper's tanh fit puts the
static equilibrium near x = 0 (at 0.45 mm) for 9.82. The `g` argument is the FMU's g:
it is written into the start values and gives the drop height's impact velocity
sqrt(2 g H), so that the body's free fall and the FMU's gravity agree. With another g
than the base design's the similarity with the paper is no longer exact: the static
equilibrium moves by m' (g - 9.82) / R'(0), which is lambda * -0.083 mm at
g = 9.80665 (R'(0) = 23075 N/m in the paper's design, and it scales with
mu / lambda), and the tool says so.

The command line (`qzs scale --help`):
  qzs scale --mass 50 --drop-height 0.5
  qzs scale --mass 500 --energy 1000 --run
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from . import fmu as H

PAPER_GRAVITY = H.DEFAULTS["g"]  # 9.82 m/s2, the paper's value and the FMU's default
STANDARD_GRAVITY = 9.80665  # m/s2, the conventional standard (ISO 80000-3)

# The end stops' defaults (SPEC 2.2): they belong to the paper's design as
# the FMU ships it, but only an FMU built with end stops declares them.
PAPER_STOPS = dict(x_stroke_max=0.8, x_stroke_min=-0.3, k_stop=1e7, c_stop=2e4)
STOP_PARAMETERS = tuple(PAPER_STOPS)

# How each parameter scales: (exponent of mu, exponent of lambda). A name not listed is
# dimensionless (or a model choice) and is copied unchanged: d, g, alpha1, alpha2,
# spring_model, friction_model, start_in_equilibrium, end_stops.
SCALING = {
    "m": (1.0, 0.0), "m_base": (1.0, 0.0),
    "h": (1.0, 0.0), "a": (1.0, 0.0), "b0": (1.0, 0.0),
    "k": (0.0, -1.0),
    "x0": (0.0, 1.0), "x_star": (0.0, 1.0), "l1": (0.0, 1.0), "l2": (0.0, 1.0),
    "x_start": (0.0, 1.0), "x_stroke_max": (0.0, 1.0), "x_stroke_min": (0.0, 1.0),
    "c1": (1.0, -1.0), "c2": (1.0, -1.0), "c_lin": (1.0, -1.0), "k_stop": (1.0, -1.0),
    "c_v": (1.0, -0.5), "c_stop": (1.0, -0.5),
    "v_start": (0.0, 0.5),
}
UNITS = dict(m="kg", m_base="kg", g="m/s2", h="N", a="N", b0="N", k="1/m", d="1",
             x0="m", x_star="m", l1="m", l2="m", x_start="m", x_stroke_max="m",
             x_stroke_min="m", c1="N/m", c2="N/m", c_lin="N/m", k_stop="N/m",
             c_v="N.s/m", c_stop="N.s/m", alpha1="rad", alpha2="rad", v_start="m/s")


def paper_design(include_stops=False):
    """The paper's design (the FMU defaults) as start values; with the stop parameters
    if asked."""
    p = dict(H.DEFAULTS)
    if include_stops:
        p.update(PAPER_STOPS)
    return p


def impact_energy(design):
    """Kinetic energy of the body at the start, 0.5 m v_start^2, J."""
    return 0.5 * design["m"] * design["v_start"] ** 2


def scales(mass, energy=None, drop_height=None, g=PAPER_GRAVITY, base=None):
    """(mu, lambda, E') of the scaling from `base` (default the paper's design) to the
    payload `mass` with the impact energy `energy` (J) or a drop from `drop_height` (m)
    under gravity g. With neither, lambda = 1: the base's impact velocity."""
    base = _complete(base)
    if not mass > 0.0:
        raise ValueError(f"mass must be > 0 kg, not {mass}")
    if energy is not None and drop_height is not None:
        raise ValueError("give the impact energy or the drop height, not both")
    if drop_height is not None:
        if not drop_height >= 0.0:
            raise ValueError(f"drop_height must be >= 0 m, not {drop_height}")
        energy = mass * g * drop_height
    mu = mass / base["m"]
    if energy is None:
        return mu, 1.0, impact_energy(base) * mu
    if not energy >= 0.0:
        raise ValueError(f"energy must be >= 0 J, not {energy}")
    base_energy = impact_energy(base)
    if base_energy <= 0.0:
        raise ValueError("the base design has no impact (v_start = 0), so an impact energy "
                         "gives no length scale; scale a design with an impact")
    lam = (energy / mass) / (base_energy / base["m"])
    if lam <= 0.0:
        raise ValueError("an impact energy of 0 J gives no length scale")
    return mu, lam, energy


def scaled_design(mass, energy=None, drop_height=None, g=PAPER_GRAVITY, base=None,
                  include_stops=False):
    """Start values of the base design (default: the paper's, the FMU defaults) scaled
    by dynamic similarity to the payload `mass` (kg) and the impact energy `energy` (J),
    or a drop from `drop_height` (m) with impact velocity sqrt(2 g H).

    Every parameter of the base is scaled by the rule of its unit (module docstring);
    v_start is sqrt(2 E' / m'). `g` is the FMU's gravity (written into the result).
    The end stop parameters (x_stroke_max, x_stroke_min, k_stop, c_stop) are in the
    result only with include_stops=True (or when the base has them), because an FMU
    built before the end stops does not declare them; `end_stops` itself is never
    switched on here. Returns a new dict of floats (and the base's Integer and Boolean
    choices unchanged).
    """
    base = _complete(base, include_stops)
    mu, lam, energy = scales(mass, energy, drop_height, g, base)
    rules = stop_scaling(base)
    out = {}
    for name, value in base.items():
        if name in rules and not isinstance(value, bool):
            e_mu, e_lam = rules[name]
            out[name] = float(value) * mu ** e_mu * lam ** e_lam
        else:
            out[name] = value
    out["m"] = float(mass)  # exactly the payload, not base m * (mass / base m)
    out["v_start"] = math.sqrt(2.0 * energy / mass)
    out["g"] = float(g)
    return out


def stop_scaling(base):
    """SCALING with the end stop's rates for the base's contact law: a Hunt-Crossley stop
    (stop_law 2) has the force delta^n (k_stop + c_stop delta'), so that mu times the
    force at lambda times the penetration (and sqrt(lambda) times its rate) needs
    k_stop * mu / lambda^n and c_stop * mu / lambda^(n + 1/2); with n = 1 these are the
    Kelvin-Voigt rules."""
    rules = dict(SCALING)
    if int(base.get("stop_law", 1)) == 2:
        n = float(base.get("stop_exponent", 1.5))
        rules["k_stop"] = (1.0, -n)
        rules["c_stop"] = (1.0, -(n + 0.5))
    return rules


def _complete(base, include_stops=False):
    """The base design over the paper's, so that every scaled name is present."""
    full = paper_design(include_stops)
    full.update(base or {})
    return full


def similarity_prediction(paper_value, name, lam):
    """What similarity predicts for the scaled design's output `name` from the paper
    design's value: lengths * lambda, times * sqrt(lambda) (-1, 'never', stays),
    accelerations, shares, counts and flags unchanged."""
    lengths = {"x_max", "x_min", "x_end", "x_offset", "residual_amplitude"}
    times = {"t_x_max", "t_x_2", "t_last_stick", "t_left_valid_range"}
    if name in lengths:
        return paper_value * lam
    if name in times:
        return paper_value if paper_value == -1.0 else paper_value * math.sqrt(lam)
    if name == "v_end":
        return paper_value * math.sqrt(lam)
    return paper_value


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------

# Outputs of the FMU with end stops and validity (SPEC 2.2); read only when declared.
NEW_OUTPUTS = ("stop_contacts", "stroke_margin", "in_valid_range", "t_left_valid_range",
               "t_last_stick", "residual_amplitude", "x_offset")


def declared_names():
    return {v.name for v in H.model_description().modelVariables}


def run_design(start_values, stop_time, output_interval, tolerance, names):
    """Simulate one design; return its result quantities (x_max, a_body_peak, shares,
    end state, and those new outputs the FMU declares)."""
    new = [n for n in NEW_OUTPUTS if n in names]
    res = H.simulate(start_values, stop_time=stop_time, output_interval=output_interval,
                     relative_tolerance=tolerance, output=H.OUTPUTS + new)
    q = H.paper_quantities(res, start_values)
    e_impact = impact_energy(H.full_parameters(start_values))
    out = dict(x_max=float(res["x_max"][-1]), x_min=float(res["x_min"][-1]),
               a_body_peak=float(res["a_body_peak"][-1]), t_x_max=q["t_x_max"],
               t_x_2=q["t_x_2"], share_first_oscillation=q["share"],
               share_end=float(res["E_dissipated"][-1]) / e_impact,
               x_end=float(res["x"][-1]), v_end=float(res["v"][-1]),
               stuck_end=bool(res["stuck"][-1]))
    for n in new:
        value = res[n][-1]
        out[n] = bool(value) if n == "in_valid_range" else float(value)
    return out


ROW_LABELS = dict(
    x_max=("x_max (stroke)", "m"), x_min=("x_min (rebound)", "m"),
    a_body_peak=("a_body_peak", "m/s2"), t_x_max=("time of x_max", "s"),
    t_x_2=("time of the first upper stop", "s"),
    share_first_oscillation=("share of E dissipated in the first oscillation", "1"),
    share_end=("share of E dissipated at the end", "1"), x_end=("x at the end", "m"),
    v_end=("v at the end", "m/s"), stuck_end=("stuck at the end", ""),
    stop_contacts=("stop_contacts", ""), stroke_margin=("stroke_margin", "m"),
    in_valid_range=("in_valid_range", ""), t_left_valid_range=("t_left_valid_range", "s"),
    t_last_stick=("t_last_stick", "s"), residual_amplitude=("residual_amplitude", "m"),
    x_offset=("x_offset", "m"))


EXAMPLE = "qzs scale --mass 50 --drop-height 0.5 --run"

HELP = """\
Scale the paper's isolator design (142.85 kg, 2000 J; the FMU defaults) to another
payload by dynamic similarity: forces * mu = m'/m, lengths * lambda = (E'/m')/(E/m),
times * sqrt(lambda). Prints the start values for the FMU as a table and as JSON, and
writes the JSON to DIR/scale.json.
"""


def add_options(ap):
    ap.add_argument("--mass", type=float, required=True,
                    help="payload mass m' in kg (the paper's is 142.85); required, no default")
    impact = ap.add_mutually_exclusive_group()
    impact.add_argument("--drop-height", type=float, metavar="H",
                        help="drop height in m: impact energy m' g H, impact velocity "
                             "sqrt(2 g H) with the FMU's g (--g) (default: not used)")
    impact.add_argument("--energy", type=float, metavar="J",
                        help="impact energy E' in J (the paper's is 2000). Without "
                             "--energy and --drop-height the impact velocity stays the "
                             "paper's 5.29 m/s (lambda = 1) (default: not used)")
    ap.add_argument("--g", type=float, default=PAPER_GRAVITY,
                    help=f"the FMU's gravity in m/s2, written into the start values and "
                         f"used for the drop's impact velocity (default {PAPER_GRAVITY}, the "
                         f"paper's; standard gravity is {STANDARD_GRAVITY}; the similarity "
                         f"with the paper is exact only at the paper's value)")
    ap.add_argument("--stops", action="store_true",
                    help="include the end stop parameters x_stroke_max, x_stroke_min, "
                         "k_stop, c_stop (scaled; the FMU needs to declare them). "
                         "The stops act only with end_stops = true, which this tool "
                         "leaves to you (also with --run) (default: off)")
    ap.add_argument("--json-only", action="store_true",
                    help="print only the JSON of the start values, for scripts (default: off, the table too)")
    ap.add_argument("--run", action="store_true",
                    help="also simulate the paper's and the scaled design with the FMU and "
                         "print x_max, a_body_peak, the dissipated shares and the end state "
                         "next to what similarity predicts (default: off)")
    ap.add_argument("--stop-time", type=float, default=2.0, metavar="S",
                    help="--run: the paper design's stop time in s (default 2); the scaled "
                         "design runs sqrt(lambda) times as long, to the corresponding time")
    ap.add_argument("--tolerance", type=float, default=1e-10, metavar="TOL",
                    help="--run: the FMU's relative integrator tolerance (default 1e-10)")


def _start_value_table(base, scaled):
    rows = []
    for name, value in scaled.items():
        if name in SCALING and not isinstance(value, bool):
            e_mu, e_lam = SCALING[name]
            rule = " ".join(part for part in (
                {1.0: "mu"}.get(e_mu, ""),
                {1.0: "lambda", -1.0: "/ lambda", 0.5: "sqrt(lambda)",
                 -0.5: "/ sqrt(lambda)"}.get(e_lam, ""),
            ) if part) or "1"
        else:
            rule = "unchanged"
        if name == "v_start":
            rule = "sqrt(2 E'/m')"
        if name == "m":
            rule = "m'"
        rows.append([name, UNITS.get(name, ""), base[name], value, rule])
    return H.markdown_table(["parameter", "unit", "paper", "scaled", "rule"], rows)


def parse_overrides(items):
    """--set NAME=VALUE items -> {NAME: number or bool}."""
    out = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise SystemExit(f"qzs scale: --set {item!r}: NAME=VALUE")
        text = text.strip()
        if text.lower() in ("true", "false"):
            out[name.strip()] = text.lower() == "true"
            continue
        try:
            out[name.strip()] = float(text)
        except ValueError:
            raise SystemExit(f"qzs scale: --set {name.strip()}: {text!r} is not a number") from None
    return out


def cmd_scale(args):
    """The command: prints the scaled start values (and --run's comparison) and writes
    them to DIR/scale.json."""
    if args.fmu:
        os.environ["QZS_FMU"] = args.fmu
    overrides = parse_overrides(args.set)
    base = paper_design(args.stops)
    mu, lam, energy = scales(args.mass, args.energy, args.drop_height, args.g, base)
    scaled = scaled_design(args.mass, args.energy, args.drop_height, args.g,
                           include_stops=args.stops)
    scaled.update(overrides)
    base.update(overrides)
    folder = Path(args.out) if args.out else H.REPORT_DIR
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scale.json").write_text(json.dumps(scaled, indent=2) + "\n")
    if args.json_only:
        print(json.dumps(scaled, indent=2))
        return scaled
    print(f"payload {args.mass:g} kg, impact energy {energy:.6g} J "
          f"(v_start {scaled['v_start']:.6g} m/s), g = {args.g:g} m/s2")
    print(f"mu = m'/m = {mu:.6g} (forces), lambda = (E'/m')/(E/m) = {lam:.6g} (lengths), "
          f"sqrt(lambda) = {math.sqrt(lam):.6g} (times)")
    if args.g != base["g"]:
        print(f"note: g = {args.g:g} is not the base design's {base['g']:g}: the similarity "
              "with the paper is not exact (x = 0 is then not the static equilibrium)")
    print()
    print(_start_value_table(base, scaled))
    print()
    print(json.dumps(scaled, indent=2))
    if args.run:
        print()
        print(run_comparison(base, scaled, lam, args.stop_time, args.tolerance))
    return scaled


def run_comparison(base, scaled, lam, stop_time, tolerance):
    """Markdown table: the paper design's results, what similarity predicts for the
    scaled design, the scaled design's own results and their relative difference."""
    names = declared_names()
    missing = [n for n in STOP_PARAMETERS if n in scaled and n not in names]
    if missing:
        raise SystemExit(f"error: this FMU ({H.fmu_path()}) does not declare "
                         f"{', '.join(missing)}: run without --stops, or with an FMU "
                         "built with end stops")
    root = math.sqrt(lam)
    paper = run_design(base, stop_time, 1e-4, tolerance, names)
    # The same number of samples at the corresponding times.
    mine = run_design(scaled, stop_time * root, 1e-4 * root, tolerance, names)
    rows = []
    for key, value in paper.items():
        label, unit = ROW_LABELS[key]
        predicted = similarity_prediction(value, key, lam)
        if key == "stroke_margin":
            # lambda times the paper's only if the stroke limits were scaled too (--stops);
            # otherwise the FMU's own limits against the predicted extremes.
            limits = {n: scaled.get(n, PAPER_STOPS[n]) for n in ("x_stroke_max", "x_stroke_min")}
            predicted = min(limits["x_stroke_max"] - paper["x_max"] * lam,
                            paper["x_min"] * lam - limits["x_stroke_min"])
        got = mine[key]
        if isinstance(got, bool) or isinstance(predicted, bool):
            diff = "same" if got == predicted else "DIFFERENT"
        elif predicted == 0.0 or not math.isfinite(predicted):
            diff = f"{got - predicted:+.2e} (abs)"
        else:
            diff = f"{(got - predicted) / abs(predicted):+.2e}"
        rows.append([label, unit, value, predicted, got, diff])
    absent = [n for n in NEW_OUTPUTS if n not in names]
    note = (f"\n\n(This FMU does not declare {', '.join(absent)}: not shown.)"
            if absent else "")
    return (f"FMU {H.fmu_path()}, tolerance {tolerance:g}; paper design to {stop_time:g} s, "
            f"scaled design to {stop_time * root:.6g} s\n\n"
            + H.markdown_table(["quantity", "unit", "paper design", "similarity predicts",
                                "scaled design", "relative difference"], rows) + note)

