"""Multi-objective differential evolution with constraints: the Pareto search of
``qzs optimize`` with two objectives or more.

The algorithm is DEMO/parent (T. Robič and B. Filipič, "DEMO: Differential Evolution
for Multiobjective Optimization", EMO 2005, LNCS 3410, pp. 520-533), with Deb's
constraint domination (K. Deb, "An efficient constraint handling method for genetic
algorithms", CMAME 186, 2000) for the design's constraints:

- the population starts as a Latin hypercube over the box (scipy.stats.qmc, seeded),
  with the given initial points (the paper's design) in place of its first members;
- each generation makes one trial per member by DE/rand/1/bin (three other members
  a + F (b - c), binomial crossover with at least one component from the mutant), the
  mutation factor F drawn once per generation from ``mutation`` (scipy's dither) and a
  component outside the box redrawn uniformly inside it (as scipy's
  differential_evolution does); all trials are evaluated in one call;
- a trial that constraint-dominates its parent replaces it, one its parent
  constraint-dominates is dropped, and otherwise both stay; the population is then cut
  back to its size by non-dominated sorting and crowding distance (NSGA-II's
  truncation).

``a`` constraint-dominates ``b`` when ``a`` violates the constraints less, or when both
are feasible (violation 0) and ``a`` is no worse in every objective and better in one.
The objectives of an infeasible point are never compared, so the evaluation may leave
them NaN (and skip the costly ones). Every point evaluated is kept: the front a study
reports is the non-dominated set of all of them, not only of the last population.

scipy has no multi-objective optimiser; the field's Python library for one (pymoo)
would bring a dozen packages for these sixty lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.stats import qmc

from ..vibration import pareto

# f: (n, k) objectives, all minimised (NaN allowed where the violation is > 0);
# v: (n,) constraint violation, 0 when feasible.
Evaluation = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass
class Search:
    """Every point a search evaluated, in order, and what it cost."""
    x: np.ndarray  # (n, d)
    f: np.ndarray  # (n, k)
    violation: np.ndarray  # (n,)
    generations: int

    @property
    def evaluations(self) -> int:
        return len(self.x)

    def front(self) -> np.ndarray:
        """Indices of the feasible points no other feasible point dominates."""
        ok = np.flatnonzero(self.violation == 0)
        if len(ok) == 0:
            return ok
        return ok[pareto.pareto_flags(self.f[ok])]


def constraint_dominates(fa, va, fb, vb) -> bool:
    """Deb's rule: less violation wins; between feasible points, Pareto dominance."""
    if va > 0 or vb > 0:
        return bool(va < vb)
    return bool(np.all(fa <= fb) and np.any(fa < fb))


def order(f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Sort key of each point (smaller is better): the feasible points by their
    non-dominated front (0, 1, ...), the infeasible ones after all of them by violation."""
    key = np.empty(len(v))
    ok = v == 0
    fronts = pareto.ranks(f[ok]) if ok.any() else np.array([], dtype=int)
    key[ok] = fronts
    worst = fronts.max() + 1 if ok.any() else 0
    bad = np.flatnonzero(~ok)
    key[bad[np.argsort(v[bad], kind="stable")]] = worst + np.arange(len(bad))
    return key


def crowding_distance(f: np.ndarray) -> np.ndarray:
    """NSGA-II's crowding distance of the points of one front: per objective, the gap
    between the two neighbours over the objective's span, summed; inf at the ends."""
    n, k = f.shape
    distance = np.zeros(n)
    if n <= 2:
        return np.full(n, np.inf)
    for j in range(k):
        s = np.argsort(f[:, j], kind="stable")
        span = f[s[-1], j] - f[s[0], j]
        distance[s[0]] = distance[s[-1]] = np.inf
        if span > 0:
            distance[s[1:-1]] += (f[s[2:], j] - f[s[:-2], j]) / span
    return distance


def survivors(f: np.ndarray, v: np.ndarray, size: int) -> np.ndarray:
    """Indices of the `size` best points: whole fronts in order, the front that does not
    fit whole by crowding distance (the most isolated first)."""
    key = order(f, v)
    keep: list[int] = []
    for level in np.unique(key):
        members = np.flatnonzero(key == level)
        if len(keep) + len(members) <= size:
            keep.extend(members.tolist())
            continue
        if v[members[0]] == 0:
            crowd = crowding_distance(f[members])
            members = members[np.argsort(-crowd, kind="stable")]
        keep.extend(members[: size - len(keep)].tolist())
        break
    return np.array(keep, dtype=int)


def search(evaluate: Evaluation, bounds, pop_size: int, generations: int, seed: int | None = None,
           initial=(), mutation=(0.5, 1.0), recombination: float = 0.7) -> Search:
    """DEMO/parent over the box `bounds` [(lo, hi), ...]: `generations` generations of a
    population of `pop_size` (>= 4), `initial` points first. `evaluate(X)` gets an (n, d)
    array and returns (f (n, k), violation (n,))."""
    lo, hi = (np.array([b[i] for b in bounds], dtype=float) for i in (0, 1))
    d = len(lo)
    if pop_size < 4:
        raise ValueError(f"a population of {pop_size}: DE/rand/1 needs at least 4")
    rng = np.random.default_rng(seed)
    pop = lo + (hi - lo) * qmc.LatinHypercube(d=d, seed=rng).random(pop_size)
    for i, point in enumerate(list(initial)[:pop_size]):
        pop[i] = np.clip(np.asarray(point, dtype=float), lo, hi)
    f, v = evaluate(pop)
    # copies: the population's arrays change in place below, the record must not
    seen_x, seen_f, seen_v = [pop.copy()], [np.array(f, dtype=float)], [np.array(v, dtype=float)]
    f, v = np.array(f, dtype=float), np.array(v, dtype=float)
    for _ in range(generations):
        n = len(pop)
        factor = rng.uniform(*mutation)
        others = np.array([rng.choice(np.delete(np.arange(n), i), 3, replace=False) for i in range(n)])
        mutant = pop[others[:, 0]] + factor * (pop[others[:, 1]] - pop[others[:, 2]])
        cross = rng.random((n, d)) < recombination
        cross[np.arange(n), rng.integers(0, d, n)] = True
        trial = np.where(cross, mutant, pop)
        outside = (trial < lo) | (trial > hi)
        trial = np.where(outside, lo + (hi - lo) * rng.random((n, d)), trial)
        tf, tv = (np.array(a, dtype=float) for a in evaluate(trial))
        seen_x.append(trial)
        seen_f.append(tf)
        seen_v.append(tv)
        added = []
        for i in range(n):
            if constraint_dominates(tf[i], tv[i], f[i], v[i]):
                pop[i], f[i], v[i] = trial[i], tf[i], tv[i]
            elif not constraint_dominates(f[i], v[i], tf[i], tv[i]):
                added.append(i)
        if added:
            pop = np.vstack([pop, trial[added]])
            f = np.vstack([f, tf[added]])
            v = np.concatenate([v, tv[added]])
        if len(pop) > pop_size:
            keep = survivors(f, v, pop_size)
            pop, f, v = pop[keep], f[keep], v[keep]
    x_all, f_all, v_all = np.vstack(seen_x), np.vstack(seen_f), np.concatenate(seen_v)
    return Search(x_all, f_all, v_all, generations)
