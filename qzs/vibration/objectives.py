"""The vibration objective of a design study, and the Pareto table of two objectives.

The hook the design and optimisation studies call (SPEC 5.3):
- ``VibrationQuestion``: the floor (a PSD file or a flat band), the record length and
  seed, the objective (``SEAT`` or ``a_w_body``); ``record()`` synthesises the base
  record once, shared by every design, so that designs differ only by themselves;
- ``evaluate(question, fmu, designs, fixed)``: per design (a dict of parameters), the
  random run's values (random.json's fields) on that record;
- ``pareto_table(table, objectives)``: the table with a ``pareto`` column (non-dominated
  among the feasible rows, every objective minimised);
- ``write_pareto(table, objectives, out, marked)``: pareto.csv and pareto.png.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import pareto, plots, random as random_mod, signals, simulate

VIBRATION_OBJECTIVES = ("SEAT", "a_w_body")


@dataclass
class VibrationQuestion:
    objective: str
    duration: float
    psd: Path | None = None
    flat: tuple | None = None
    seed: int = 0

    def __post_init__(self):
        if self.objective not in VIBRATION_OBJECTIVES:
            raise ValueError(f"vibration objective must be one of {', '.join(VIBRATION_OBJECTIVES)}, "
                             f"not {self.objective!r}")
        if (self.psd is None) == (self.flat is None):
            raise ValueError(f"{self.objective} needs one of --vibration-psd FILE or --vibration-flat FMIN FMAX RMS")

    def record(self):
        """(t, a_base) of the floor, synthesised once (seeded)."""
        t, a, _ = random_mod.base_signal(self.duration, self.seed, psd=self.psd, flat=self.flat)
        return t, a

    def describe(self):
        floor = f"PSD {self.psd}" if self.psd is not None else \
            f"flat {self.flat[0]:g}-{self.flat[1]:g} Hz, {self.flat[2]:g} m/s2 r.m.s."
        return f"{self.objective} on a {self.duration:g} s floor record ({floor}, seed {self.seed})"


def evaluate(question, fmu, designs, fixed=None, backend="auto", record=None):
    """random.json's values of each design (a list of parameter dicts; `fixed` under
    each) on the question's floor record. Returns a list of dicts."""
    t, a = record if record is not None else question.record()
    dt = (t[-1] - t[0]) / (len(t) - 1)
    out = []
    for design in designs:
        params = dict(fixed or {})
        params.update(design)
        run = simulate.simulate_signal(fmu, params, dt, a, random_mod.SAMPLED + random_mod.RECORDS, backend)
        values = random_mod.evaluate(t, a, run)
        out.append(values)
    return out


def pareto_table(table, objectives, feasible="feasible"):
    """`table` (pandas) with a boolean ``pareto`` column: True for the feasible rows no
    other feasible row dominates (every objective minimised)."""
    table = table.copy()
    ok = table[feasible].to_numpy(dtype=bool) if feasible in table.columns else np.ones(len(table), bool)
    flags = np.zeros(len(table), dtype=bool)
    if ok.any():
        flags[np.flatnonzero(ok)] = pareto.pareto_flags(table.loc[ok, list(objectives)].to_numpy(dtype=float))
    table["pareto"] = flags
    return table


def write_pareto(table, objectives, out, marked=None, swept=()):
    """pareto.csv (the feasible designs: swept parameters, the objectives at full
    precision, pareto true/false) and pareto.png (the front; `marked` = (x, y, label)).
    Returns the non-dominated rows."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x, y = objectives[:2]
    columns = [c for c in swept if c in table.columns] + [c for c in objectives] + ["pareto"]
    feasible = table[table["feasible"]] if "feasible" in table.columns else table
    rows = feasible[columns].copy()
    with open(out / "pareto.csv", "w") as fh:
        fh.write(", ".join(columns) + "\n")
        for _, r in rows.iterrows():
            fh.write(", ".join("true" if r[c] is True or r[c] is np.True_ else
                               "false" if r[c] is False or r[c] is np.False_ else repr(float(r[c]))
                               for c in columns) + "\n")
    plots.pareto(feasible, x, y, out / "pareto.png", marked=marked,
                 title=f"{x} against {y}: {int(feasible['pareto'].sum())} non-dominated of {len(feasible)} feasible")
    return feasible[feasible["pareto"]]


__all__ = ["VibrationQuestion", "evaluate", "pareto_table", "write_pareto", "signals"]


# ---------------------------------------------------------------------------
# The hook of `qzs design` (qzs/studies): options, objectives, the Pareto front
# ---------------------------------------------------------------------------

def add_options(p):
    """The vibration options of `qzs design` / `optimize`."""
    g = p.add_argument_group("vibration objective (SEAT or a_w_body, with --objective)")
    src = g.add_mutually_exclusive_group()
    src.add_argument("--vibration-psd", type=Path, default=None, metavar="FILE",
                     help="the floor: a CSV frequency_hz, psd (one-sided PSD of a_base, (m/s2)^2/Hz) (default: none)")
    src.add_argument("--vibration-flat", nargs=3, type=float, default=None, metavar=("FMIN", "FMAX", "RMS"),
                     help="the floor: a band-limited flat PSD (Hz, Hz, m/s2 r.m.s.) (default: none)")
    g.add_argument("--vibration-duration", type=float, default=60.0, metavar="S",
                   help="length of the floor record every design runs on, s (default: 60)")
    g.add_argument("--vibration-seed", type=int, default=0, metavar="N",
                   help="seed of the floor record's synthesis (default: 0)")


def resolve(args, impact_objectives, error=ValueError):
    """Splits the repeated --objective into the impact ones (args.objective becomes the
    first, default a_body_peak, as the single-objective study expects) and the vibration
    question (args.vibration, None without one); args.objectives lists them all, a
    vibration objective given alone being paired with a_body_peak."""
    given = args.objective if isinstance(args.objective, list) else ([args.objective] if args.objective else [])
    if len(set(given)) != len(given):
        raise error(f"--objective given twice: {' '.join(given)}")
    vib = [o for o in given if o in VIBRATION_OBJECTIVES]
    impact = [o for o in given if o not in VIBRATION_OBJECTIVES]
    unknown = [o for o in impact if o not in impact_objectives]
    if unknown:
        raise error(f"--objective {unknown[0]}: not one of {', '.join(sorted(impact_objectives))}, "
                    f"{', '.join(VIBRATION_OBJECTIVES)}")
    if len(vib) > 1:
        raise error("one vibration objective at a time (SEAT or a_w_body)")
    floor = args.vibration_psd is not None or args.vibration_flat is not None
    if vib and not floor:
        raise error(f"--objective {vib[0]} needs --vibration-psd FILE or --vibration-flat FMIN FMAX RMS")
    if floor and not vib:
        raise error("--vibration-psd / --vibration-flat without a vibration objective (--objective SEAT or "
                    "--objective a_w_body)")
    args.objectives = (impact or ["a_body_peak"]) + vib
    args.objective = impact[0] if impact else "a_body_peak"
    args.vibration = None
    if vib:
        try:
            args.vibration = VibrationQuestion(vib[0], args.vibration_duration, psd=args.vibration_psd,
                                               flat=tuple(args.vibration_flat) if args.vibration_flat else None,
                                               seed=args.vibration_seed)
            args.vibration.record()  # the floor's file and length checked before any run
        except (signals.InputError, ValueError) as e:
            # the floor's messages name random's options; here they are --vibration-*
            raise error(re.sub(r"(?<![\w-])--(duration|flat|psd|seed)\b", r"--vibration-\1", str(e))) from None
    return args


def check_settings(args, fixed, error=ValueError):
    """Before any run: the study's fixed settings can carry its vibration runs (no input
    they drive set, no base mass; simulate.start_values's rule), else `error`."""
    if args.vibration is None:
        return
    try:
        simulate.start_values(fixed)
    except signals.InputError as e:
        raise error(f"--objective {args.vibration.objective}: {e}") from None


def _one(job):
    fmu, params, dt, a, backend = job
    run = simulate.simulate_signal(fmu, params, dt, a, random_mod.SAMPLED + random_mod.RECORDS, backend)
    return run


def vibration_values(question, fmu, designs, fixed, workers=1, backend="auto"):
    """random.json's values of each design (parameter dicts over `fixed`) on the
    question's floor record, in `workers` processes."""
    t, a = question.record()
    dt = (t[-1] - t[0]) / (len(t) - 1)
    rows = [{**simulate.start_values(fixed), **d} for d in designs]
    if simulate.resolve_backend(backend) == "batch":
        # the batch runner releases the GIL for its call: threads share the cores
        from concurrent.futures import ThreadPoolExecutor

        size = max(1, min(simulate.BATCH_ROWS, -(-len(rows) // max(1, workers))))
        chunks = [rows[i:i + size] for i in range(0, len(rows), size)]
        names = random_mod.SAMPLED + random_mod.RECORDS
        with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
            parts = list(pool.map(lambda c: simulate.simulate_signals(fmu, c, dt, a, names), chunks))
        return [random_mod.evaluate(t, a, r) for part in parts for r in part]
    jobs = [(str(fmu), r, dt, a, backend) for r in rows]
    if workers > 1 and len(jobs) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            runs = list(pool.map(_one, jobs))
    else:
        runs = [_one(j) for j in jobs]
    return [random_mod.evaluate(t, a, r) for r in runs]


def extend_designs(args, q, fmu, res, designs, objectives_table):
    """The per-design table with a column per objective of args.objectives: an impact
    objective's worst case over the cases (its column of the row table), the vibration
    objective of each feasible design and of the paper's design (NaN for the others), and
    ``pareto`` (among the feasible ones)."""
    import pandas as pd

    designs = designs.copy()
    for name in args.objectives:
        if name in VIBRATION_OBJECTIVES:
            continue
        column = objectives_table[name][0]
        values = pd.to_numeric(res[column], errors="coerce").where(res["status"] == "ok")
        designs[name] = values.groupby(res["design"]).max().reindex(designs["design"]).to_numpy(dtype=float)
    if args.vibration is not None:
        name = args.vibration.objective
        # the feasible designs, and the paper's design to mark it even when infeasible
        feasible = designs["feasible"].to_numpy(dtype=bool).copy()
        paper = paper_design(q, designs)
        if paper is not None:
            feasible[designs.index.get_loc(paper.name)] = True
        params = [dict(b0=float(r.b0), x_star=float(r.x_star), c_v=float(r.c_v))
                  for r in designs[feasible].itertuples()]
        values = vibration_values(args.vibration, fmu, params, q.fixed, workers=max(1, int(args.workers or 1)))
        column = np.full(len(designs), np.nan)
        column[feasible] = [v[name] for v in values]
        designs[name] = column
        designs["vibration_in_valid_range"] = pd.array([pd.NA] * len(designs), dtype="boolean")
        designs.loc[feasible, "vibration_in_valid_range"] = [v["in_valid_range"] for v in values]
    if len(args.objectives) > 1:
        ok = designs["feasible"] & designs[list(args.objectives)].notna().all(axis=1)
        designs = pareto_table(designs.assign(_ok=ok), args.objectives, feasible="_ok").drop(columns="_ok")
    return designs


def paper_design(q, designs, atol=1e-9):
    """The row of `designs` that is the (scaled) paper design q.base, or None."""
    base = q.base
    match = ((designs["b0"] - base["b0"]).abs() <= atol * max(1.0, base["b0"])) & \
            ((designs["x_star"] - base["x_star"]).abs() <= atol * max(1.0, base["x_star"])) & \
            ((designs["c_v"] - base.get("c_v", 0.0)).abs() <= atol * max(1.0, base.get("c_v", 0.0)))
    return designs[match].iloc[0] if match.any() else None


def write_front(args, q, designs, folder, reference=None):
    """With two objectives or more: pareto.csv, pareto.png (the paper's design marked: its
    grid row, or `reference`, its row evaluated apart when it is not on the grid), and the
    non-dominated designs printed. Returns them (or None)."""
    if len(args.objectives) < 2:
        return None
    x, y = args.objectives[0], args.objectives[1]
    paper = paper_design(q, designs)
    on_grid = paper is not None
    if not on_grid:
        paper = reference
    marked = None
    if paper is not None and not np.isnan(paper[x]) and not np.isnan(paper[y]):
        why = "" if paper["feasible"] else f" (infeasible: {paper['infeasible_reason']})"
        where = "" if on_grid else ", not on the grid"
        marked = (paper[x], paper[y], f"the paper's design (scaled{where}): b0 {paper['b0']:.5g} N, "
                                      f"x_star {paper['x_star']:.4g} m{why}")
    table = designs[designs["feasible"] & designs[list(args.objectives)].notna().all(axis=1)]
    front = write_pareto(table.assign(feasible=True), list(args.objectives), folder, marked=marked,
                         swept=("b0", "x_star", "c_v"))
    front = front.sort_values(x)
    print(f"\nPareto front ({', '.join(args.objectives)}, all minimised): {len(front)} non-dominated of "
          f"{len(table)} feasible designs" + (f"; {args.vibration.describe()}" if args.vibration else ""))
    for r in front.itertuples():
        print(f"  b0 {r.b0:10.5g} N  x_star {r.x_star:8.4g} m  c_v {r.c_v:8.4g} N.s/m  "
              + "  ".join(f"{n} {getattr(r, n):.6g}" for n in args.objectives))
    if paper is not None:
        if not paper["feasible"]:
            state = f"infeasible: {paper['infeasible_reason']}"
        elif on_grid:
            state = "on the front" if bool(paper.get("pareto", False)) else "dominated"
        else:
            beaten = pareto.dominated_by([[paper[n] for n in args.objectives]],
                                         front[list(args.objectives)].to_numpy(dtype=float))[0]
            state = "dominated by the grid's front" if beaten else "not dominated by the grid's front"
        print(f"  the paper's design (scaled{'' if on_grid else ', not on the grid'}): "
              + "  ".join(f"{n} {paper[n]:.6g}" for n in args.objectives) + f"  ({state})")
    print(f"wrote {folder / 'pareto.csv'} and pareto.png")
    return front
