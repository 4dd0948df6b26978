"""Force coupling through a stiff mount, in fmpy and in libcosim (examples/coupling_demo.py).

The isolator on a 50 kg base (m_base > 0), the mount (k = 2e6 N/m, c = 8000 N.s/m) and a
ground velocity half-sine of 1 m/s over 100 ms; explicit masters at 1 ms that compute
F_ext from x_base and v_base and hold it over the step.
"""

from __future__ import annotations

import numpy as np
import pytest

from example_scripts import load

D = load("coupling_demo")


@pytest.fixture(scope="module")
def result():
    return D.compare()


def test_the_masters_reproduce_the_exact_held_force_coupling(result):
    # The same coupling solved by scipy (DOP853, rtol 1e-12) instead of the FMU: the
    # difference is the FMU's own error. Measured: 1.5e-11 m (fmpy, tolerance 1e-10),
    # 7.5e-10 m (libcosim, the FMU's default tolerance 1e-8). Bound: 1e-5 m.
    assert result["fmpy_vs_held"] < 1e-5, result["fmpy_vs_held"]
    assert result["libcosim_vs_held"] < 1e-5, result["libcosim_vs_held"]


def test_the_explicit_coupling_is_stable_and_matches_the_monolithic_solution(result):
    # The two-mass system with mount and ground as one ODE: the physical answer. The
    # 1 ms held force costs 8.2e-4 m (measured); bound 1e-3 m. Stable: the base ends at
    # the ground's final position (2 V T / pi up), the body on its isolator.
    assert result["fmpy_vs_monolithic"] < 1e-3, result["fmpy_vs_monolithic"]
    assert abs(result["xb_fmpy"][-1] + 2 * D.GROUND_V * D.GROUND_T / np.pi) < 5e-3
    assert result["x_max"] > 0.5, "the 2000 J impact compresses the isolator"
    # The coupling error is real (a test that can fail): the held force is not exact.
    assert result["held_vs_monolithic"] > 1e-4


def test_a_softer_mount_makes_the_held_force_coupling_worse():
    # c = 2000 N.s/m (damping ratio 0.1): the 1 ms held force alone costs ~4e-3 m.
    held, mono = D.held_force_exact(c=2000.0), D.monolithic(c=2000.0)
    error = float(np.max(np.abs(D.relative_and_base(held)[0] - D.relative_and_base(mono)[0])))
    assert 2e-3 < error < 1e-2, error
