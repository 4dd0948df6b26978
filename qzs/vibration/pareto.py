"""Non-dominated sorting of designs with several objectives, all minimised.

A design dominates another when it is no worse in every objective and better in at
least one; the Pareto front is the set of designs no other design dominates.
"""

from __future__ import annotations

import numpy as np


def dominated_by(values, others):
    """For each row of `values`, True when a row of `others` dominates it (both (n, k)
    arrays of the same objectives, all minimised)."""
    if len(values) == 0 or len(others) == 0:
        return np.zeros(len(values), dtype=bool)
    v = np.asarray(values, dtype=float).reshape(len(values), -1)
    o = np.asarray(others, dtype=float).reshape(len(others), -1)
    no_worse = np.all(o[:, None, :] <= v[None, :, :], axis=2)  # [j, i]: others j no worse than values i
    better = np.any(o[:, None, :] < v[None, :, :], axis=2)
    return np.any(no_worse & better, axis=0)


def dominated_by_any(values):
    """For each row of the (n, k) array `values`, True when another row dominates it."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError("values must be a 2-D array (designs x objectives)")
    if np.isnan(v).any():
        raise ValueError("objective values must not be NaN (leave infeasible designs out)")
    return dominated_by(v, v)  # (a row never dominates itself)


def pareto_flags(values):
    """True for the non-dominated rows (the Pareto front)."""
    return ~dominated_by_any(values)


def ranks(values):
    """Non-dominated sorting: 0 for the front, 1 for the front of the rest, and so on."""
    v = np.asarray(values, dtype=float)
    rank = np.full(len(v), -1)
    left = np.arange(len(v))
    level = 0
    while len(left):
        front = pareto_flags(v[left])
        rank[left[front]] = level
        left = left[~front]
        level += 1
    return rank
