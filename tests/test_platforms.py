"""The FMU's two binaries as a user's loader sees them, and the win64 one run.

- What a loader needs: binaries/linux64/QzsIsolator.so references no glibc symbol
  version above GLIBC_2.17 and links only the C runtime; binaries/win64/QzsIsolator.dll
  imports only system DLLs; both export exactly the fmi2 and fmi3 functions of
  src/fmi/exports.map (the one export list, see build.rs) and nothing else.
- The DLL run: tests/win64/fmi_master.c, a C master that drives an FMU binary through
  the FMI 2.0 C API, compiled with mingw-w64 and run under wine on the DLL, and
  compiled with the host's gcc and run on the .so. The default experiment and a
  base-excited case agree (x_max, x_min, x(2 s) to 1e-9 m, E_dissipated to 1e-6 J), and
  the master's calling-sequence and bad-input checks (a subset of
  tests/fmi_robustness.rs) pass on both.

Everything runs on the binaries inside target/fmu/QzsIsolator.fmu, extracted afresh.
The compiled masters, the wine prefix (WINEPREFIX) and the test-only
bcryptprimitives.dll shim live under target/win64-test/: nothing outside the repo.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import pytest

import qzs_harness as H

ROOT = H.REPO_ROOT
WORK = ROOT / "target" / "win64-test"
WINE = "/usr/lib/wine/wine64"
MINGW_GCC = "x86_64-w64-mingw32-gcc"
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"

# DLLs every Windows installation has (the system's, in System32). What Rust's std
# and mingw's C runtime import; api-ms-win-* are the API sets of Windows 7 and newer.
SYSTEM_DLLS = {
    "kernel32.dll", "ntdll.dll", "msvcrt.dll", "userenv.dll", "ws2_32.dll",
    "bcryptprimitives.dll", "bcrypt.dll", "advapi32.dll", "shell32.dll", "ole32.dll",
    "user32.dll", "secur32.dll", "crypt32.dll", "ucrtbase.dll",
}
# The C runtime of Linux: glibc's libraries and the dynamic loader. (libgcc_s is
# acceptable too, as the C runtime's unwinder; zig's link needs it not.)
C_RUNTIME = {"libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2", "librt.so.1",
             "ld-linux-x86-64.so.2", "libgcc_s.so.1"}

# Tolerances of the cross-platform comparison (issue 9): lengths and energy.
LENGTH_TOL = 1e-9  # m
ENERGY_TOL = 1e-6  # J


def exported_names_of_map() -> set[str]:
    """The names under `global:` in src/fmi/exports.map (as build.rs reads them)."""
    names, in_global = set(), False
    for line in (ROOT / "src" / "fmi" / "exports.map").read_text().splitlines():
        line = line.strip()
        if line.startswith("global:"):
            in_global = True
        elif line.startswith("local:"):
            in_global = False
        elif in_global and line.endswith(";"):
            names.add(line[:-1].strip())
    return names


def run(cmd, **kw) -> str:
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)
    return out.stdout


@pytest.fixture(scope="module")
def binaries(fmu_file):
    """The FMU's binaries, extracted from the archive into target/win64-test/fmu."""
    dest = WORK / "fmu"
    shutil.rmtree(dest, ignore_errors=True)
    dest.mkdir(parents=True)
    with zipfile.ZipFile(fmu_file) as z:
        names = z.namelist()
        for platform, file in (("linux64", "QzsIsolator.so"), ("win64", "QzsIsolator.dll")):
            entry = f"binaries/{platform}/{file}"
            assert entry in names, (
                f"{entry} missing from the FMU (was it built with --no-win64 / "
                "QZS_SKIP_WIN64=1? run ./build-fmu)")
            (dest / file).write_bytes(z.read(entry))
    return {"so": dest / "QzsIsolator.so", "dll": dest / "QzsIsolator.dll"}


# ---------------------------------------------------------------------------------
# What a user's loader sees
# ---------------------------------------------------------------------------------

def test_archive_holds_linux64_and_win64_and_no_test_shim(fmu_file):
    names = zipfile.ZipFile(fmu_file).namelist()
    binaries = sorted(n for n in names if n.startswith("binaries/"))
    assert binaries == ["binaries/linux64/QzsIsolator.so", "binaries/win64/QzsIsolator.dll"]
    assert not any("bcryptprimitives" in n.lower() for n in names)


def test_exports_map_lists_every_fmi2_and_fmi3_function_of_the_source():
    source = (ROOT / "src" / "fmi" / "exports.rs").read_text()
    defined = set(re.findall(
        r'#\[unsafe\(no_mangle\)\]\s*pub\s+(?:unsafe\s+)?extern\s+"C"\s+fn\s+(fmi2\w+)', source))
    assert len(defined) >= 34, sorted(defined)
    # FMI 3.0: all 75 functions of fmi3Functions.h; each export is in the compile-time
    # signature check (some are made by a macro, so the list is read from there).
    fmi3 = set(re.findall(r"^\s*(fmi3\w+): fmi3\w+TYPE,",
                          (ROOT / "src" / "fmi" / "fmi3" / "exports.rs").read_text(), re.M))
    assert len(fmi3) == 75, sorted(fmi3)
    assert exported_names_of_map() == defined | fmi3


def test_linux64_needs_no_glibc_version_above_2_17(binaries):
    table = run(["objdump", "-T", str(binaries["so"])])
    versions = set(re.findall(r"GLIBC_(\d+(?:\.\d+)*)", table))
    assert versions, "no versioned glibc symbols: not a glibc binary?"
    too_new = sorted(v for v in versions if tuple(map(int, v.split("."))) > (2, 17))
    assert not too_new, f"symbols need GLIBC_{too_new}: " + "\n".join(
        line for line in table.splitlines() if any(f"GLIBC_{v}" in line for v in too_new))


def test_linux64_links_only_the_c_runtime(binaries):
    needed = re.findall(r"NEEDED\s+(\S+)", run(["objdump", "-p", str(binaries["so"])]))
    assert "libc.so.6" in needed
    assert set(needed) <= C_RUNTIME, needed


def test_linux64_exports_exactly_the_fmi2_functions(binaries):
    dynsym = run(["nm", "-D", "--defined-only", str(binaries["so"])])
    exported = {line.split()[-1] for line in dynsym.splitlines() if line.strip()}
    assert exported == exported_names_of_map()


def pe_imports_and_exports(path: Path) -> tuple[list[str], set[str]]:
    dump = run([MINGW_OBJDUMP, "-p", str(path)])
    imports = re.findall(r"DLL Name: (\S+)", dump)
    table = dump.split("[Ordinal/Name Pointer] Table", 1)
    exports = set(re.findall(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", table[1], re.M)) if len(table) > 1 \
        else set()
    return imports, exports


def test_win64_imports_only_system_dlls(binaries):
    imports, _ = pe_imports_and_exports(binaries["dll"])
    lowered = {name.lower() for name in imports}
    assert "kernel32.dll" in lowered
    for runtime in ("libgcc_s_seh-1.dll", "libwinpthread-1.dll", "libstdc++-6.dll"):
        assert runtime not in lowered, f"the DLL needs {runtime}, which users do not have"
    foreign = sorted(n for n in lowered
                     if n not in SYSTEM_DLLS and not n.startswith("api-ms-win-"))
    assert not foreign, f"not system DLLs: {foreign} (all imports: {imports})"


def test_win64_exports_exactly_what_linux64_exports(binaries):
    _, exports = pe_imports_and_exports(binaries["dll"])
    dynsym = run(["nm", "-D", "--defined-only", str(binaries["so"])])
    linux = {line.split()[-1] for line in dynsym.splitlines() if line.strip()}
    assert exports == linux
    assert "callback_log" not in exports


def test_win64_dll_is_a_64_bit_pe_without_link_time_or_symbol_table(binaries):
    data = binaries["dll"].read_bytes()
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    assert data[pe:pe + 4] == b"PE\0\0"
    machine, _, timestamp, symbols_at, n_symbols = struct.unpack_from("<HHIII", data, pe + 4)
    assert machine == 0x8664, "not x86_64"
    # Either would make the bytes depend on when and where it was linked.
    assert timestamp == 0, "a link time in the PE header"
    assert (symbols_at, n_symbols) == (0, 0), "a COFF symbol table"


# ---------------------------------------------------------------------------------
# The DLL run under wine, against the .so
# ---------------------------------------------------------------------------------

def compile_masters() -> dict[str, Path]:
    """The C master for Windows (mingw) and for Linux (gcc), and the wine shim."""
    WORK.mkdir(parents=True, exist_ok=True)
    src = ROOT / "tests" / "win64"
    exe, native, shim = WORK / "fmi_master.exe", WORK / "fmi_master", WORK / "bcryptprimitives.dll"
    flags = ["-O2", "-std=c11", "-Wall", "-Wextra", "-Werror"]
    run([MINGW_GCC, *flags, "-o", str(exe), str(src / "fmi_master.c")])
    run(["gcc", *flags, "-o", str(native), str(src / "fmi_master.c"), "-ldl", "-lm"])
    # TEST ONLY: wine 8.0 has no bcryptprimitives.dll (real Windows has); the shim sits
    # next to the .exe, never in the FMU. See tests/win64/bcryptprimitives_shim.c.
    run([MINGW_GCC, "-O2", "-Wall", "-shared", "-o", str(shim),
         str(src / "bcryptprimitives_shim.c"), str(src / "bcryptprimitives_shim.def"),
         "-lbcrypt"])
    return {"exe": exe, "native": native}


def wine_env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        WINEPREFIX=str(WORK / "wineprefix"),  # self-contained, under target/
        WINEDEBUG="-all",                      # quiet
        WINEDLLOVERRIDES="mscoree,mshtml=",    # no Mono/Gecko installer at prefix creation
    )
    env.pop("DISPLAY", None)
    return env


def windows_path(path: Path) -> str:
    """wine's Z: drive is the Unix root."""
    return "Z:" + str(path.resolve()).replace("/", "\\")


@pytest.fixture(scope="module")
def master(binaries):
    exes = compile_masters()
    guid = H.model_description().guid
    env = wine_env()

    def on(platform: str, command: str, check: bool = True) -> tuple[int, str]:
        if platform == "win64":
            # The first start creates the wine prefix (tens of seconds, more on a busy
            # machine): a generous limit.
            cmd = [WINE, str(exes["exe"]), windows_path(binaries["dll"]), guid, command]
            p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900,
                               cwd=WORK)
        else:
            cmd = [str(exes["native"]), str(binaries["so"]), guid, command]
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if check:
            assert p.returncode == 0, f"{cmd} -> {p.returncode}\n{p.stdout}\n{p.stderr}"
        return p.returncode, p.stdout.replace("\r\n", "\n")

    yield on
    # wine's server lingers a few seconds after the last program; end this prefix's.
    subprocess.run(["/usr/lib/wine/wineserver", "-k"], env=env, capture_output=True, check=False)


def parse_run(text: str) -> dict[str, float | str]:
    """`name hexbits decimal` lines as floats from their exact bits; others verbatim."""
    values: dict[str, float | str] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 3 and re.fullmatch(r"[0-9a-f]{16}", parts[1]):
            values[parts[0]] = struct.unpack("<d", bytes.fromhex(parts[1])[::-1])[0]
        elif len(parts) == 2:
            values[parts[0]] = parts[1]
    return values


def compare_runs(command: str, master) -> tuple[dict, dict]:
    _, linux_out = master("linux64", command)
    _, windows_out = master("win64", command)
    linux, windows = parse_run(linux_out), parse_run(windows_out)
    assert linux["case"] == windows["case"] == command
    assert linux["t"] == windows["t"] == 2.0
    for name in ("x_max", "x_min", "x"):
        assert abs(windows[name] - linux[name]) <= LENGTH_TOL, (name, windows[name], linux[name])
    assert abs(windows["E_dissipated"] - linux["E_dissipated"]) <= ENERGY_TOL
    assert windows["stuck"] == linux["stuck"]
    print(f"\n{command}: win64 vs linux64:")
    for name in ("x_max", "x_min", "x", "E_dissipated", "a_body_peak", "F_base_peak"):
        print(f"  {name:13s} {windows[name]:.17e} {linux[name]:.17e} "
              f"diff {windows[name] - linux[name]:.3e}")
    print(f"  whole trajectory bit-identical: "
          f"{windows['trajectory_fnv1a'] == linux['trajectory_fnv1a']}")
    return linux, windows


def test_win64_default_experiment_matches_linux64(master):
    linux, windows = compare_runs("default", master)
    # The paper's case 2 (SPEC 4): the body stops at about 0.70 m.
    assert windows["x_max"] == pytest.approx(0.6999, abs=1e-3)
    assert windows["E_dissipated"] > 1000.0


def test_win64_base_excited_case_matches_linux64(master):
    linux, windows = compare_runs("base", master)
    # The half-sine shock moves the body from rest: it slides and dissipates energy.
    assert windows["x_max"] > 0.05 and windows["E_dissipated"] > 10.0


def test_win64_passes_the_calling_sequence_and_bad_input_checks(master):
    code_l, linux = master("linux64", "checks", check=False)
    code_w, windows = master("win64", "checks", check=False)
    assert code_l == 0, linux
    assert code_w == 0, windows
    names = [line.split()[1] for line in windows.splitlines() if line.startswith("ok ")]
    assert len(names) >= 15, windows
    assert "FAIL" not in windows
    assert windows == linux, "the same checks, the same verdicts, on both platforms"


def test_documentation_lists_the_platforms(fmu_file):
    html = zipfile.ZipFile(fmu_file).read("documentation/index.html").decode()
    for entry in ("binaries/linux64/QzsIsolator.so", "binaries/win64/QzsIsolator.dll",
                  "darwin64"):
        assert entry in html
