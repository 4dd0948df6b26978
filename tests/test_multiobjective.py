"""The Pareto search of `qzs optimize` (qzs/studies/multiobjective.py), on test problems
whose Pareto fronts are known in closed form. No FMU needed.

- ZDT1 with two variables (E. Zitzler, K. Deb, L. Thiele, "Comparison of Multiobjective
  Evolutionary Algorithms: Empirical Results", Evolutionary Computation 8(2), 2000):
  f1 = x1, g = 1 + 9 x2, f2 = g (1 - sqrt(f1 / g)) on [0, 1]^2; the Pareto-optimal set is
  x2 = 0, the front f2 = 1 - sqrt(f1), 0 <= f1 <= 1.
- Schaffer's problem with a constraint: f1 = x^2, f2 = (x - 2)^2 on [-5, 5]; its
  Pareto-optimal set is 0 <= x <= 2, and with the constraint x <= 1.5 it is 0 <= x <= 1.5.
"""

from __future__ import annotations

import numpy as np
import pytest

from qzs.studies import multiobjective as mo


def zdt1(x):
    f1 = x[:, 0]
    g = 1 + 9 * x[:, 1]
    return np.column_stack([f1, g * (1 - np.sqrt(f1 / g))]), np.zeros(len(x))


def constrained_schaffer(x):
    v = np.maximum(0.0, x[:, 0] - 1.5)
    f = np.column_stack([x[:, 0] ** 2, (x[:, 0] - 2) ** 2])
    f[v > 0] = np.nan  # an infeasible point's objectives are never compared
    return f, v


def test_zdt1_front_is_found_along_its_whole_length():
    found = mo.search(zdt1, [(0, 1), (0, 1)], pop_size=30, generations=60, seed=1)
    assert found.evaluations == 30 * 61
    front = found.f[found.front()]
    # every front point near the true front (measured 0.004 at 60 generations: the
    # archive keeps early points no later one dominates), and the front spans f1 0..1
    gap = front[:, 1] - (1 - np.sqrt(front[:, 0]))
    assert np.all(gap >= -1e-12) and np.max(gap) < 0.02
    assert front[:, 0].min() < 0.01 and front[:, 0].max() > 0.98
    # spread: no stretch of f1 wider than 0.1 without a front point
    assert np.max(np.diff(np.sort(front[:, 0]))) < 0.1


def test_constraint_keeps_the_front_in_the_feasible_part_of_the_pareto_set():
    found = mo.search(constrained_schaffer, [(-5, 5)], pop_size=20, generations=40, seed=2)
    x = found.x[found.front(), 0]
    assert np.all(found.violation[found.front()] == 0)
    assert x.min() >= -0.02 and x.max() <= 1.5  # the Pareto set cut by x <= 1.5
    assert x.min() < 0.02 and x.max() > 1.48
    # an initial point is evaluated first and kept in the record
    again = mo.search(constrained_schaffer, [(-5, 5)], pop_size=20, generations=1, seed=2, initial=[[7.0]])
    assert again.x[0, 0] == 5.0  # clipped into the box


def test_search_is_seeded():
    a = mo.search(zdt1, [(0, 1), (0, 1)], pop_size=8, generations=5, seed=3)
    b = mo.search(zdt1, [(0, 1), (0, 1)], pop_size=8, generations=5, seed=3)
    c = mo.search(zdt1, [(0, 1), (0, 1)], pop_size=8, generations=5, seed=4)
    assert np.array_equal(a.x, b.x) and not np.array_equal(a.x, c.x)


def test_constraint_domination_and_crowding_follow_their_definitions():
    f = np.array([1.0, 2.0])
    assert mo.constraint_dominates(np.array([np.nan, np.nan]), 0.5, f, 1.0)  # less violation wins
    assert not mo.constraint_dominates(f, 1.0, f, 0.0)  # an infeasible never beats a feasible
    assert mo.constraint_dominates(np.array([1.0, 1.0]), 0.0, f, 0.0)
    assert not mo.constraint_dominates(f, 0.0, f, 0.0)  # equal: neither
    # evenly spaced points on a line: inner crowding distance 2 * (1/4) per objective = 1
    pts = np.column_stack([np.linspace(0, 1, 5), np.linspace(1, 0, 5)])
    d = mo.crowding_distance(pts)
    assert np.isinf(d[0]) and np.isinf(d[-1]) and d[1:-1] == pytest.approx([1.0, 1.0, 1.0])
    # survivors: the feasible front first, then by violation
    f2 = np.array([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0], [np.nan, np.nan], [np.nan, np.nan]])
    v2 = np.array([0.0, 0.0, 0.0, 3.0, 1.0])
    assert list(mo.survivors(f2, v2, 4)) == [0, 1, 2, 4]
    with pytest.raises(ValueError, match="at least 4"):
        mo.search(zdt1, [(0, 1), (0, 1)], pop_size=3, generations=1)
