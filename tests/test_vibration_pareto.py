"""Non-dominated sorting (qzs.vibration.pareto) against the definition, pair by pair."""

from __future__ import annotations

import numpy as np

from qzs.vibration import pareto


def dominated_by_definition(values):
    """A row is dominated when some other row is <= in every objective and < in one."""
    n = len(values)
    out = []
    for i in range(n):
        out.append(any(all(values[j][k] <= values[i][k] for k in range(len(values[i])))
                       and any(values[j][k] < values[i][k] for k in range(len(values[i])))
                       for j in range(n) if j != i))
    return np.array(out)


def test_pareto_flags_are_the_non_dominated_rows():
    rng = np.random.default_rng(2)
    for n, k in [(1, 2), (7, 2), (60, 2), (40, 3)]:
        v = rng.uniform(size=(n, k)).round(2)  # rounding makes ties, which must not dominate
        np.testing.assert_array_equal(pareto.pareto_flags(v), ~dominated_by_definition(v.tolist()))


def test_duplicates_are_both_on_the_front_and_ranks_peel_fronts():
    v = np.array([[1.0, 2.0], [1.0, 2.0], [2.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    np.testing.assert_array_equal(pareto.pareto_flags(v), [True, True, True, False, False])
    np.testing.assert_array_equal(pareto.ranks(v), [0, 0, 0, 1, 2])
