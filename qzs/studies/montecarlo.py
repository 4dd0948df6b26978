"""`qzs montecarlo`: the robustness of a design to its manufacturing tolerances and to
the spread of its load: distributions of parameters in, quantiles and sensitivities out."""

from __future__ import annotations

import json
import math
import time
import zlib
from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING
from pathlib import Path

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

from .. import sweep as qs
from ..plots import plot_montecarlo
from .question import (PAPER_ENERGY, PAPER_MASS, UsageError, _number, impact_cases, length_scale, out_dir,
                       add_payload_options, parse_set, record_columns, scaled_design, sweep_kwargs)

EXAMPLE = 'qzs montecarlo --samples 100000 --param b0=normal:3366.69:67 --param x_star=normal:0.35:0.001 --param m=normal:142.85:3 --param energy=uniform:1800:2200'

HELP = """\
The question: how robust is a design to its manufacturing tolerances and to the
spread of its load? Each `--param NAME=normal:MEAN:SD` or `NAME=uniform:LOW:HIGH` gives
a parameter's distribution (an FMU Real parameter such as b0, x_star, h, k, a, x0, c1,
m, or the pseudo-parameters energy, J, and drop_height, m, which set v_start); every
other parameter is the FMU's start value or `--set NAME=VALUE`. `--samples` runs are
drawn (each parameter from its own stream of (--seed, its name), so a parameter's
samples do not change when others are added) and run on Dask like `run`.

- Output: a table of the quantiles P50, P95 and P99.9 (each with its distribution-free
  95 % interval, from the order statistics) of the peak body acceleration a_body_peak,
  the stroke x_max and the peak base force max(|F_base_max|, |F_base_min|), their max,
  and the share of runs that left the valid range of the spring characteristic
  (in_valid_range false); failed runs are counted and left out. The sensitivity of
  each output to each parameter is Spearman's rank correlation over the samples.
  Written to --out: montecarlo.md, montecarlo.json, montecarlo_hist.png (the
  histograms, runs out of the valid range in red, the quantiles marked),
  montecarlo_sensitivity.png; `--out` writes every sample and its outputs.


(The example: the paper's design, 2 % on b0, 1 mm on x_star, 3 kg on the payload, the
impact energy uniform between 1800 and 2200 J.)
"""


# Pseudo-parameters a distribution may be given for; they set v_start.
DERIVED = {"energy": "J: v_start = sqrt(2 energy / m)", "drop_height": "m: v_start = sqrt(2 g drop_height)"}
MC_QUANTILES = (0.5, 0.95, 0.999)
# name, unit, label: the three outputs the study gives quantiles of.
MC_METRICS = (("a_body_peak", "m/s2", "peak body acceleration abs(a_body)"),
              ("x_max", "m", "stroke x_max"),
              ("F_base_peak", "N", "peak base force abs(F_base)"))
MC_OUTPUTS = ("a_body_peak", "x_max", "x_min", "F_base_max", "F_base_min", "in_valid_range")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: normal (a = mean, b = standard deviation) or
    uniform (a = low, b = high)."""
    name: str
    kind: str
    a: float
    b: float

    def sample(self, n, seed):
        """n samples from this parameter's own stream: numpy's PCG64 seeded with
        (seed, crc32 of the name), so a parameter's samples do not depend on which
        other parameters vary or in what order they are given, and the first n of a
        larger N are the same numbers."""
        rng = np.random.default_rng([int(seed), zlib.crc32(self.name.encode())])
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        return rng.uniform(self.a, self.b, n)

    def describe(self):
        return (f"{self.name} ~ normal(mean {self.a:.6g}, sd {self.b:.4g})" if self.kind == "normal"
                else f"{self.name} ~ uniform({self.a:.6g}, {self.b:.6g})")


def parse_distribution(text, plan):
    """'NAME=normal:MEAN:SD' or 'NAME=uniform:LOW:HIGH' -> Distribution."""
    if "=" not in text:
        raise UsageError(f"--param {text!r}: NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH")
    name, spec = (s.strip() for s in text.split("=", 1))
    parts = spec.split(":")
    if len(parts) != 3 or parts[0] not in ("normal", "uniform"):
        raise UsageError(f"--param {text!r}: NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH")
    a, b = _number(parts[1], f"--param {name}"), _number(parts[2], f"--param {name}")
    if name not in DERIVED:
        if name not in plan.settable:
            raise UsageError(f"--param {name}: not a parameter of the FMU (nor {', '.join(DERIVED)})")
        if plan.settable[name][1] != "Real":
            raise UsageError(f"--param {name}: a {plan.settable[name][1]} parameter; only Real ones vary")
    if parts[0] == "normal" and not b > 0:
        raise UsageError(f"--param {name}: the standard deviation must be > 0, not {b}")
    if parts[0] == "uniform" and not b > a:
        raise UsageError(f"--param {name}: HIGH {b} must be above LOW {a}")
    return Distribution(name, parts[0], a, b)


def mc_table(dists, fixed, n, seed, plan):
    """The sample table: a column per FMU setting (sampled, or --set / derived),
    and the pseudo-parameters' samples (kept for the sensitivities) separately."""
    import pandas as pd

    cols = {name: np.full(n, value) for name, value in fixed.items()}
    derived = {}
    for d in dists:
        (derived if d.name in DERIVED else cols)[d.name] = d.sample(n, seed)
    if len({d.name for d in dists} & set(DERIVED)) > 1 or (derived and "v_start" in fixed):
        raise UsageError("give one of energy, drop_height or --set v_start, not several")
    start = lambda name: float(fixed.get(name, (plan.starts or {}).get(name)))  # noqa: E731
    m = cols["m"] if "m" in cols else np.full(n, start("m"))
    g = cols["g"] if "g" in cols else np.full(n, start("g"))
    if "energy" in derived:
        e = derived["energy"]
        cols["v_start"] = np.sqrt(np.maximum(2.0 * e / m, 0.0))
    elif "drop_height" in derived:
        cols["v_start"] = np.sqrt(np.maximum(2.0 * g * derived["drop_height"], 0.0))
    return pd.DataFrame(cols), pd.DataFrame(derived)


def order_statistic_interval(sorted_values, p, z=1.96):
    """A distribution-free 95 % confidence interval of the p-quantile: the order
    statistics at ranks n p -+ z sqrt(n p (1 - p)) (the binomial's normal
    approximation)."""
    n = len(sorted_values)
    half = z * math.sqrt(n * p * (1.0 - p))
    lo = int(max(0, math.floor(n * p - half) - 1))
    hi = int(min(n - 1, math.ceil(n * p + half) - 1))
    return float(sorted_values[lo]), float(sorted_values[hi])


def valid_runs(res: pd.DataFrame) -> np.ndarray:
    """The runs that succeeded and stayed in the valid range (res["valid"], from
    record_columns), as a numpy mask."""
    ok = (res["status"] == "ok").to_numpy()
    return ok & res["valid"].fillna(False).to_numpy(dtype=bool)


def mc_summary(res):
    """Quantiles (with their 95 % intervals), mean and max of each metric over the valid
    runs (succeeded, in the valid range: `valid_runs`); beside them the share of the
    runs that succeeded but left the valid range, and the failures."""
    ok = (res["status"] == "ok").to_numpy()
    valid = valid_runs(res)
    invalid = int(ok.sum() - valid.sum())
    out = dict(samples=len(res), ok=int(ok.sum()), failed=int((~ok).sum()), valid=int(valid.sum()),
               invalid=invalid, invalid_share=invalid / max(1, int(ok.sum())),
               valid_source=str(res["valid_source"].iloc[0]) if len(res) else None, metrics={})
    for name, unit, label in MC_METRICS:
        v = np.sort(res.loc[valid, name].to_numpy(dtype=float))
        q = {}
        for p in MC_QUANTILES:
            lo, hi = order_statistic_interval(v, p) if len(v) else (math.nan, math.nan)
            q[f"P{100 * p:g}"] = dict(value=float(np.quantile(v, p)) if len(v) else math.nan, ci95=[lo, hi])
        out["metrics"][name] = dict(unit=unit, label=label, quantiles=q,
                                    mean=float(v.mean()) if len(v) else math.nan,
                                    max=float(v[-1]) if len(v) else math.nan)
    return out


def spearman(x, y):
    """Spearman's rank correlation (ranks by argsort; ties are measure-zero here)."""
    rx = np.empty(len(x))
    rx[np.argsort(x, kind="stable")] = np.arange(len(x))
    ry = np.empty(len(y))
    ry[np.argsort(y, kind="stable")] = np.arange(len(y))
    if rx.std() == 0 or ry.std() == 0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


def sensitivities(samples, res):
    """{parameter: {metric: Spearman's rho}} over the valid runs (`valid_runs`)."""
    ok = valid_runs(res)
    return {p: {name: spearman(samples[p].to_numpy()[ok], res.loc[ok, name].to_numpy(dtype=float))
                for name, _, _ in MC_METRICS} for p in samples.columns}


def montecarlo_text(summary, rho, dists, fixed, n, seed, wall, stats, tol):
    lines = ["# Monte Carlo robustness study (qzs montecarlo)\n",
             f"{n:,} samples (seed {seed}) of: " + "; ".join(d.describe() for d in dists) + "."
             + (f" Held: {', '.join(f'{k} = {v:g}' for k, v in fixed.items())}." if fixed else "")
             + (f" {summary['design']}" if summary.get("design") else "")
             + f" Tolerance {tol}. {summary['ok']:,} runs ok, {summary['failed']:,} failed; {wall:.1f} s "
             f"({n / stats['wall_s']:,.0f} scenarios/s on {stats['threads']} worker threads).\n",
             f"Quantiles of the {summary['valid']:,} valid runs (in the valid range of the spring "
             f"characteristic: {summary['valid_source']}); left the valid range and not counted: "
             f"{summary['invalid']:,} runs, {100 * summary['invalid_share']:.3g} % of the runs that succeeded.\n"]
    rows = []
    for name, m in summary["metrics"].items():
        rows.append([m["label"], m["unit"]] + [f"{q['value']:.5g} ({q['ci95'][0]:.5g} .. {q['ci95'][1]:.5g})"
                                               for q in m["quantiles"].values()] + [f"{m['max']:.5g}"])
    invalid = f"{100 * summary['invalid_share']:.3g} %"
    lines.append("| output | unit | " + " | ".join(f"P{100 * p:g} (95 % interval)" for p in MC_QUANTILES)
                 + " | max | invalid runs |\n|" + "---|" * (4 + len(MC_QUANTILES)) + "\n"
                 + "\n".join("| " + " | ".join(r + [invalid]) + " |" for r in rows) + "\n")
    lines.append("Sensitivity (Spearman's rank correlation of each parameter with each output, over the valid "
                 "runs):\n")
    lines.append("| parameter | " + " | ".join(n for n, _, _ in MC_METRICS) + " |\n|" + "---|" * (1 + len(MC_METRICS))
                 + "\n" + "\n".join(f"| {p} | " + " | ".join(f"{r[n]:+.3f}" for n, _, _ in MC_METRICS) + " |"
                                    for p, r in rho.items()) + "\n")
    return "\n".join(lines)


def payload_settings(args, plan, dists):
    """The FMU settings the payload and impact options give (the paper's design scaled
    to --mass and to the impact, as `design` scales it, and the impact's own settings),
    the stop time, and a sentence saying so; ({}, --stop-time, None) without any of
    these options: then the FMU's start values are the design and the impact."""
    impact_given = bool(args.energy or args.drop_height or args.shock)
    if args.mass is None and not impact_given:
        return {}, args.stop_time, None
    mass = args.mass if args.mass is not None else PAPER_MASS
    if not mass > 0:
        raise UsageError(f"--mass must be > 0 kg, not {mass}")
    varied = [d for d in dists if d.name in DERIVED]
    if impact_given:
        if varied:
            raise UsageError(f"--param {varied[0].name} varies the impact that --energy / --drop-height / --shock "
                             "holds: give one of them")
        cases, energy = impact_cases(SimpleNamespace(mass=mass, g=args.g, energy=args.energy,
                                                     drop_height=args.drop_height, shock=args.shock))
        if len(cases) != 1:
            raise UsageError(f"montecarlo holds ONE impact case, not {len(cases)}: give one value (vary the "
                             "impact with --param energy=... or drop_height=...)")
        case, settings = cases[0]
        what = case["case"]
    elif varied:
        # The design is scaled to the distribution's centre.
        d = varied[0]
        centre = d.a if d.kind == "normal" else 0.5 * (d.a + d.b)
        energy = centre if d.name == "energy" else mass * args.g * centre
        settings, what = {}, f"{d.name} varied, the design scaled to its centre, {energy:.6g} J"
    else:
        energy = PAPER_ENERGY
        settings = dict(v_start=math.sqrt(2.0 * energy / mass), x_start=0.0, start_in_equilibrium=False)
        what = f"impact {energy:g} J (the paper's)"
    base = scaled_design(mass, energy)
    lam = length_scale(mass, energy)
    fixed = {k: v for k, v in base.items() if k != "v_start" and k in plan.settable}
    fixed["g"] = args.g
    fixed.update(settings)
    duration = settings.get("pulse_duration", 0.0)
    stop_time = args.stop_time if args.stop_time is not None else \
        duration + plan.default_stop_time * math.sqrt(lam)
    text = (f"Payload {mass:g} kg, g = {args.g:g} m/s2, {what}: the paper's design scaled to {mass:g} kg and "
            f"{energy:.6g} J (lambda = {lam:.4g}), runs of {stop_time:.4g} s.")
    return fixed, stop_time, text


# What the payload and impact options set in montecarlo (--set may not).
PAYLOAD_OWN = dict(m="--mass", g="--g", v_start="the impact option", x_start="the impact option",
                   start_in_equilibrium="the impact option", a_base="--shock")


def run_montecarlo(args):
    """The study; returns (exit status, summary dict)."""
    fmu = Path(args.fmu or qs.default_fmu())
    plan = qs.plan_for(fmu)
    if not args.param:
        raise UsageError("give at least one --param NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH")
    if not args.samples >= 1:
        raise UsageError(f"--samples must be >= 1, not {args.samples}")
    dists = [parse_distribution(t, plan) for t in args.param]
    if len({d.name for d in dists}) < len(dists):
        raise UsageError("--param: a parameter is given twice")
    design, stop_time, design_text = payload_settings(args, plan, dists)
    held = parse_set(args.set, plan, own=PAYLOAD_OWN if design_text else {})
    if {d.name for d in dists} & set(held):
        raise UsageError("a parameter both varied (--param) and held (--set)")
    if design_text and any(d.name in DERIVED for d in dists) and "v_start" in held:
        raise UsageError("give one of energy, drop_height or --set v_start, not several")
    # A distribution replaces the scaled design's value of its parameter.
    fixed = {k: v for k, v in design.items() if k not in {d.name for d in dists}}
    fixed.update(held)
    table, derived = mc_table(dists, fixed, args.samples, args.seed, plan)
    stats = {}
    started = time.perf_counter()
    res = qs.run_sweep(table, fmu, stats=stats, **dict(sweep_kwargs(args), stop_time=stop_time))
    wall = time.perf_counter() - started
    res = record_columns(qs.with_missing_columns(res, plan), plan)
    samples = table[[d.name for d in dists if d.name not in DERIVED]]
    for name in derived.columns:
        samples = samples.assign(**{name: derived[name].to_numpy()})
        res[name] = derived[name].to_numpy()
    summary = mc_summary(res)
    rho = sensitivities(samples, res)
    tol = args.tolerance if args.tolerance is not None else plan.default_tolerance
    summary.update(wall_s=wall, sweep_wall_s=stats["wall_s"], threads=stats["threads"], seed=args.seed,
                   distributions=[d.describe() for d in dists], sensitivity=rho, tolerance=tol,
                   design=design_text, scenarios_per_s=args.samples / stats["wall_s"])
    folder = out_dir(args)
    text = montecarlo_text(summary, rho, dists, held, args.samples, args.seed, wall, stats, tol)
    (folder / "montecarlo.md").write_text(text)
    (folder / "montecarlo.json").write_text(json.dumps(summary, indent=1) + "\n")
    if not args.no_plots:
        plot_montecarlo(res, summary, rho, folder / "montecarlo_hist.png", folder / "montecarlo_sensitivity.png")
    samples_path = folder / f"montecarlo_samples.{args.format}"
    qs.write_table(res, samples_path)
    print(text.split("Sensitivity")[0].rstrip())
    print(f"wrote {folder / 'montecarlo.md'}, .json" + ("" if args.no_plots else ", _hist.png, _sensitivity.png")
          + f" and {samples_path.name}")
    return 0, summary


def cmd_montecarlo(args):
    return run_montecarlo(args)[0]


def add_options(p):
    add_payload_options(p, montecarlo=True)
    p.add_argument("--param", action="append", default=None, metavar="NAME=DIST:A:B",
                   help="a parameter's distribution: NAME=normal:MEAN:SD or NAME=uniform:LOW:HIGH, NAME an FMU "
                        "Real parameter or energy (J; v_start = sqrt(2 energy / m)) or drop_height (m; "
                        "v_start = sqrt(2 g H)); repeatable (default: none, at least one is needed)")
    p.add_argument("--samples", "-n", type=int, default=10000, metavar="N",
                   help="number of samples (default: 10000)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the samples; each parameter draws from its own stream of (S, its name) "
                        "(default: 0)")
    p.add_argument("--stop-time", type=float, default=None, metavar="S",
                   help="length of every run, s (default: the FMU's DefaultExperiment, 2 s)")
    p.add_argument("--format", choices=("parquet", "csv"), default="parquet",
                   help="the sample table's format: DIR/montecarlo_samples.parquet or .csv (default: parquet)")
    p.add_argument("--no-plots", action="store_true",
                   help="skip the histograms and the sensitivity plot (default: off, they are drawn)")
