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
