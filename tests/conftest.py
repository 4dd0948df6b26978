"""pytest configuration of the Python harness tests (they exercise the built FMU).

The FMU is target/fmu/QzsIsolator.fmu (or $QZS_FMU). Nothing is skipped: if the FMU is
missing, the session stops at once with a message telling how to build it.
"""

from __future__ import annotations

import pytest

from qzs import fmu as H


def pytest_sessionstart(session):
    path = H.fmu_path()
    if not path.exists():
        pytest.exit(f"FMU not found at {path}: run ./build-fmu first "
                    "(or set QZS_FMU to an existing QzsIsolator.fmu).", returncode=1)


@pytest.fixture(scope="session")
def fmu_file():
    return str(H.require_fmu())


@pytest.fixture(scope="module")
def fmu_copy(fmu_file, tmp_path_factory):
    """A private copy of the FMU: the one in target/ may be rebuilt while the tests run."""
    import shutil

    path = tmp_path_factory.mktemp("fmu") / "QzsIsolator.fmu"
    shutil.copyfile(fmu_file, path)
    return path


@pytest.fixture(scope="session")
def case2():
    """Default run (paper case 2), 2 s on a 1e-4 s grid, and its paper quantities."""
    res = H.simulate(stop_time=2.0, output_interval=1e-4)
    return res, H.paper_quantities(res)


@pytest.fixture(scope="session")
def case2_reference():
    from qzs.reference import reference_first_oscillation

    return H.reference_case2_quantities(reference_first_oscillation(stop_time=2.0)[0])


@pytest.fixture(scope="session")
def case1():
    sv = H.CASE1_START_VALUES
    res = H.simulate(sv, stop_time=2.0, output_interval=1e-4)
    return res, H.paper_quantities(res, sv)
