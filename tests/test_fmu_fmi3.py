"""The FMI 3.0 archive (target/fmu/fmi3/QzsIsolator.fmu) through fmpy: valid, the
same interface as the FMI 2.0 one, and the same results in Co-Simulation (with and
without event mode and early return) and Model Exchange (CVode).

The archive holds the FMI 2.0 archive's binaries (one binary exports both symbol
sets), so the platform checks of tests/test_platforms.py hold for it as long as the
binaries are the same bytes; that is checked here.
"""

from __future__ import annotations

import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from qzs import fmu as H

FMU3 = H.REPO_ROOT / "target" / "fmu" / "fmi3" / "QzsIsolator.fmu"
OUT = ["x", "v", "x_max", "x_min", "E_dissipated", "stuck"]

# Paper case 2 (the defaults): the lower stop and the first upper stop of the
# independent solution (scipy DOP853 at rtol 1e-12, qzs/reference.py; the
# numbers tests/fmi_importer.rs holds the FMI 2.0 FMU to).
CASE2_X_MAX = 0.699922097718
CASE2_X_MIN = -0.110033788731
# The required bound for both interfaces.
CASE2_TOL = 2e-5


@pytest.fixture(scope="module")
def fmu3():
    assert FMU3.is_file(), f"{FMU3} missing: run ./build-fmu"
    return str(FMU3)


def run(fmu, **kw):
    return fmpy.simulate_fmu(fmu, stop_time=2.0, output=OUT, **kw)


def test_fmpy_validates_the_fmi3_archive_and_sees_the_fmi2_interface(fmu3, fmu_file):
    assert validate_fmu(fmu3) == []
    md3 = fmpy.read_model_description(fmu3)
    md2 = fmpy.read_model_description(fmu_file)
    assert md3.fmiVersion == "3.0"
    assert md3.modelExchange is not None and md3.coSimulation is not None
    cs = md3.coSimulation
    assert cs.hasEventMode and cs.providesIntermediateUpdate
    assert cs.mightReturnEarlyFromDoStep and cs.canReturnEarlyAfterIntermediateUpdate
    v3 = {v.name: v for v in md3.modelVariables}
    for v in md2.modelVariables:
        assert v.name in v3, v.name
        assert v3[v.name].valueReference == v.valueReference, v.name
        assert v3[v.name].causality == v.causality, v.name
    independent = [v.name for v in md3.modelVariables if v.causality == "independent"]
    assert independent == ["time"]
    assert len(md3.eventIndicators) == md2.numberOfEventIndicators
    assert [d.variable.name for d in md3.derivatives] == [
        d.variable.name for d in md2.derivatives]


def test_the_binaries_are_the_fmi2_archives(fmu3, fmu_file):
    # (x86_64-darwin is the x86_64 slice of FMI 2.0's universal darwin64: see
    # tests/test_platforms.py.)
    pairs = {"binaries/linux64/QzsIsolator.so": "binaries/x86_64-linux/QzsIsolator.so",
             "binaries/win64/QzsIsolator.dll": "binaries/x86_64-windows/QzsIsolator.dll",
             "binaries/aarch64-linux/QzsIsolator.so": "binaries/aarch64-linux/QzsIsolator.so",
             "binaries/aarch64-darwin/QzsIsolator.dylib":
                 "binaries/aarch64-darwin/QzsIsolator.dylib"}
    with zipfile.ZipFile(fmu_file) as z2, zipfile.ZipFile(fmu3) as z3:
        for name2, name3 in pairs.items():
            assert z2.read(name2) == z3.read(name3), name3


def test_co_simulation_and_cvode_reproduce_case_2(fmu3, fmu_file):
    # Measured: CS 1.4e-10 m from the reference (the integrator's tolerance 1e-8), the
    # same bits as the FMI 2.0 FMU; CVode (rtol 1e-8) 1.5e-7 m, its own error.
    cs2 = run(fmu_file)
    cs3 = run(fmu3)
    me3 = run(fmu3, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8,
              output_interval=1e-3)
    for key, ref in (("x_max", CASE2_X_MAX), ("x_min", CASE2_X_MIN)):
        assert cs3[key][-1] == cs2[key][-1], key
        assert abs(cs3[key][-1] - ref) < CASE2_TOL, key
        assert abs(me3[key][-1] - ref) < CASE2_TOL, key
    assert abs(me3["E_dissipated"][-1] - cs3["E_dissipated"][-1]) < 1e-2


def test_event_mode_and_early_return_change_nothing_but_where_the_master_looks(fmu3):
    plain = run(fmu3)
    early = run(fmu3, use_event_mode=True, early_return_allowed=True)
    events = run(fmu3, use_event_mode=True)
    for res in (early, events):
        assert res["x_max"][-1] == plain["x_max"][-1]
        assert res["x_min"][-1] == plain["x_min"][-1]
    # Early return: fmpy records the step's end at each event, off the output grid
    # (fmpy's default interval for 2 s: 2 ms), so there are more samples.
    grid = np.round(plain["time"] / 2e-3)
    assert np.allclose(plain["time"], grid * 2e-3)
    off_grid = early["time"][~np.isclose(early["time"] / 2e-3, np.round(early["time"] / 2e-3))]
    # Case 2's 7 events in 2 s (kinks and stops), each sampled twice by fmpy: after
    # the step that returned early and after the event handling.
    assert len(np.unique(off_grid)) == 7, off_grid
    # Each of them is an event of the trajectory: x_star crossings and stops.
    x_at = np.interp(off_grid, early["time"], early["x"])
    v_at = np.interp(off_grid, early["time"], early["v"])
    at_event = np.isclose(x_at, 0.35, atol=1e-9) | np.isclose(x_at, 0.0, atol=1e-9) | (v_at == 0.0)
    assert at_event.all(), list(zip(off_grid, x_at, v_at))


# ---------------------------------------------------------------------------------
# The x86_64-windows binary run under wine through the FMI 3.0 functions
# ---------------------------------------------------------------------------------

def test_x86_64_windows_runs_the_fmi3_functions_like_x86_64_linux(fmu3):
    """tests/win64/fmi3_master.c (an FMI 3.0 C master) on the DLL under wine and on
    the .so: the default run in the three modes, the same bits on both platforms and
    in every mode, and the same refusals. The wine setup is tests/test_platforms.py's."""
    import subprocess

    import test_platforms as P

    work = P.WORK / "fmi3"
    work.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu3) as z:
        so, dll = work / "QzsIsolator.so", work / "QzsIsolator.dll"
        so.write_bytes(z.read("binaries/x86_64-linux/QzsIsolator.so"))
        dll.write_bytes(z.read("binaries/x86_64-windows/QzsIsolator.dll"))
    P.compile_masters()  # the wine shim (bcryptprimitives.dll) next to the masters
    src = H.REPO_ROOT / "tests" / "win64" / "fmi3_master.c"
    exe, native = P.WORK / "fmi3_master.exe", P.WORK / "fmi3_master"
    flags = ["-O2", "-std=c11", "-Wall", "-Wextra", "-Werror"]
    P.run([P.MINGW_GCC, *flags, "-o", str(exe), str(src)])
    P.run(["gcc", *flags, "-o", str(native), str(src), "-ldl", "-lm"])
    token = fmpy.read_model_description(fmu3).instantiationToken
    env = P.wine_env()

    def on(platform, command):
        if platform == "windows":
            cmd = [P.WINE, str(exe), P.windows_path(dll), token, command]
            p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900,
                               cwd=P.WORK)
        else:
            cmd = [str(native), str(so), token, command]
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, f"{cmd} -> {p.returncode}\n{p.stdout}\n{p.stderr}"
        return p.stdout.replace("\r\n", "\n")

    try:
        runs = {(platform, mode): on(platform, mode)
                for platform in ("linux", "windows") for mode in ("plain", "events", "early")}
        checks = {platform: on(platform, "checks") for platform in ("linux", "windows")}
    finally:
        subprocess.run(["/usr/lib/wine/wineserver", "-k"], env=env, capture_output=True,
                       check=False)
    values = {k: P.parse_run(v) for k, v in runs.items()}
    reference = values[("linux", "plain")]
    assert abs(reference["x_max"] - CASE2_X_MAX) < CASE2_TOL
    for key, v in values.items():
        for name in ("t", "x_max", "x_min", "x", "E_dissipated"):
            assert v[name] == reference[name], (key, name)
    # The FMU handles the events of case 2 inside the step: event mode is never asked
    # for (eventHandlingNeeded false, FMI 3.0.2 section 4.2.1); early return stops at each.
    assert values[("windows", "events")]["events"] == values[("linux", "events")]["events"] == "0"
    assert int(values[("windows", "early")]["early_returns"]) >= 4
    assert checks["windows"] == checks["linux"] and "FAIL" not in checks["linux"]


def test_documentation_names_the_fmi3_platforms_and_token(fmu3):
    html = zipfile.ZipFile(fmu3).read("documentation/index.html").decode()
    token = fmpy.read_model_description(fmu3).instantiationToken
    assert "An FMI 3.0 model" in html and f"instantiationToken <code>{token}</code>" in html
    for entry in ("binaries/x86_64-linux/QzsIsolator.so",
                  "binaries/x86_64-windows/QzsIsolator.dll",
                  "binaries/aarch64-linux/QzsIsolator.so",
                  "binaries/x86_64-darwin/QzsIsolator.dylib",
                  "binaries/aarch64-darwin/QzsIsolator.dylib", "event_indicator_0"):
        assert entry in html
    assert "linux64" not in html and "win64" not in html and "fmi2" not in html
    assert "darwin64" not in html and "universal" not in html
