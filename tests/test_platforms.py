"""The FMU's binaries, all five platforms, as a user's loader sees them, and those that
can run here run.

- What a loader needs (static checks of every binary):
  - linux64 and aarch64-linux: an ELF of their machine, no glibc symbol version above
    GLIBC_2.17, only the C runtime, unwind tables;
  - win64: only system DLLs, no link time or symbol table;
  - darwin (the universal darwin64 and the thin x86_64 and arm64 dylibs): Mach-O
    dylibs of their architecture and minimum macOS version (10.12, 11), only libSystem
    and their own @rpath install name, a valid ad-hoc code signature over every page,
    unwind sections, the universal file's slices equal to the thin files; and the
    darwin linker wrapper refuses an LLD too old to keep the unwind tables;
  - every one exports exactly the fmi2 and fmi3 functions of src/fmi/exports.map (the
    one export list, see build.rs) and nothing else, and holds no path of the machine
    that built it (the archives are the same bytes whoever builds them).
- The runs: tests/win64/fmi_master.c, a C master that drives an FMU binary through the
  FMI 2.0 C API, compiled with mingw-w64 and run under wine on the DLL, compiled with
  zig for aarch64 and run under qemu-aarch64 on the aarch64 .so, and compiled with the
  host's gcc and run on the linux64 .so. The default experiment and a base-excited case
  agree (aarch64: bit for bit, over the whole trajectory; wine: x_max, x_min, x(2 s) to
  1e-9 m, E_dissipated to 1e-6 J), and the master's calling-sequence and bad-input
  checks (a subset of tests/fmi_robustness.rs) pass on all three. The FMI 3.0 master
  (tests/win64/fmi3_master.c) likewise on aarch64 (the x86_64-windows run is in
  tests/test_fmu_fmi3.py). On aarch64 a test-only probe built like the FMU
  (tests/panic-probe) shows that a panic is caught at the C boundary.
- What cannot be done here: load the darwin binaries (no macOS): their checks are
  static only.

Everything runs on the binaries inside target/fmu/QzsIsolator.fmu and its FMI 3.0
twin, extracted afresh. The compiled masters, the wine prefix (WINEPREFIX), the
test-only bcryptprimitives.dll shim and the panic probe's driver live under
target/win64-test/ and target/aarch64-test/ (the probe itself under
target/cross/aarch64-linux/, beside the FMU's build, whose std it reuses): nothing
outside the repo.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import tomllib
import zipfile
from pathlib import Path

import fmpy
import pytest

import macho
from qzs import fmu as H

ROOT = H.REPO_ROOT
WORK = ROOT / "target" / "win64-test"
WORK_AARCH64 = ROOT / "target" / "aarch64-test"
# aarch64: qemu-user runs the binaries with the aarch64 glibc and loader of
# libc6-arm64-cross; zig (scripts/linkers, as for the FMU) compiles the C masters.
QEMU_AARCH64 = "qemu-aarch64"
AARCH64_SYSROOT = "/usr/aarch64-linux-gnu"
AARCH64_CC = ROOT / "scripts" / "linkers" / "aarch64-linux-zig-cc"
PANIC_PROBE = ROOT / "tests" / "panic-probe"
# The entries of the two archives, per platform (build-fmu).
FMI2_BINARIES = {
    "linux64": "binaries/linux64/QzsIsolator.so",
    "win64": "binaries/win64/QzsIsolator.dll",
    "aarch64-linux": "binaries/aarch64-linux/QzsIsolator.so",
    "darwin64": "binaries/darwin64/QzsIsolator.dylib",
    "aarch64-darwin": "binaries/aarch64-darwin/QzsIsolator.dylib",
}
FMI3_BINARIES = {
    "x86_64-linux": "binaries/x86_64-linux/QzsIsolator.so",
    "x86_64-windows": "binaries/x86_64-windows/QzsIsolator.dll",
    "aarch64-linux": "binaries/aarch64-linux/QzsIsolator.so",
    "x86_64-darwin": "binaries/x86_64-darwin/QzsIsolator.dylib",
    "aarch64-darwin": "binaries/aarch64-darwin/QzsIsolator.dylib",
}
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
             "ld-linux-x86-64.so.2", "ld-linux-aarch64.so.1", "libgcc_s.so.1"}
# ELF e_machine of each Linux binary.
EM_X86_64, EM_AARCH64 = 62, 183

# Tolerances of the cross-platform comparison: lengths and energy.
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


def fmi3_fmu(fmu_file) -> Path:
    return Path(fmu_file).parent / "fmi3" / "QzsIsolator.fmu"


@pytest.fixture(scope="module")
def binaries(fmu_file):
    """The FMU's binaries, extracted from the archive into target/win64-test/fmu, and
    the thin x86_64 dylib of the FMI 3.0 archive (its FMI 2.0 twin is universal)."""
    dest = WORK / "fmu"
    shutil.rmtree(dest, ignore_errors=True)
    dest.mkdir(parents=True)
    out = {}
    for archive, entries in ((fmu_file, FMI2_BINARIES),
                             (fmi3_fmu(fmu_file), {"x86_64-darwin": FMI3_BINARIES["x86_64-darwin"]})):
        with zipfile.ZipFile(archive) as z:
            names = z.namelist()
            for platform, entry in entries.items():
                assert entry in names, (
                    f"{entry} missing from {archive} (was it built with --no-win64, "
                    "--no-aarch64-linux or --no-darwin? run ./build-fmu)")
                path = dest / platform / Path(entry).name
                path.parent.mkdir()
                path.write_bytes(z.read(entry))
                out[platform] = path
    # The names the win64 tests have always used.
    out["so"], out["dll"] = out["linux64"], out["win64"]
    return out


# ---------------------------------------------------------------------------------
# What a user's loader sees
# ---------------------------------------------------------------------------------

def test_archive_holds_every_platform_and_no_test_file(fmu_file):
    names = zipfile.ZipFile(fmu_file).namelist()
    binaries = sorted(n for n in names if n.startswith("binaries/"))
    assert binaries == sorted(FMI2_BINARIES.values())
    assert not any("bcryptprimitives" in n.lower() or "probe" in n.lower() for n in names)


def test_fmi3_archive_holds_every_platform_under_its_fmi3_name(fmu_file):
    names = zipfile.ZipFile(fmi3_fmu(fmu_file)).namelist()
    assert sorted(n for n in names if n.startswith("binaries/")) == sorted(FMI3_BINARIES.values())


def test_ssp_embeds_the_fmu_with_every_platform(fmu_file):
    ssp = Path(fmu_file).with_suffix(".ssp")
    with zipfile.ZipFile(ssp) as z:
        inner = z.read("resources/QzsIsolator.fmu")
    assert inner == Path(fmu_file).read_bytes()
    with zipfile.ZipFile(ssp) as z, zipfile.ZipFile(z.open("resources/QzsIsolator.fmu")) as f:
        assert sorted(n for n in f.namelist() if n.startswith("binaries/")) == sorted(
            FMI2_BINARIES.values())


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


LINUX = pytest.mark.parametrize("platform", ["linux64", "aarch64-linux"])


def dynamic_exports(path: Path) -> set[str]:
    dynsym = run(["nm", "-D", "--defined-only", str(path)])
    return {line.split()[-1] for line in dynsym.splitlines() if line.strip()}


@LINUX
def test_linux_binary_is_a_shared_object_of_its_machine(binaries, platform):
    data = binaries[platform].read_bytes()
    assert data[:4] == b"\x7fELF"
    assert data[4] == 2 and data[5] == 1, "not a 64-bit little-endian ELF"
    e_type, e_machine = struct.unpack_from("<HH", data, 16)
    assert e_type == 3, "not a shared object (ET_DYN)"
    assert e_machine == {"linux64": EM_X86_64, "aarch64-linux": EM_AARCH64}[platform]


@LINUX
def test_linux_binary_needs_no_glibc_version_above_2_17(binaries, platform):
    table = run(["objdump", "-T", str(binaries[platform])])
    versions = set(re.findall(r"GLIBC_(\d+(?:\.\d+)*)", table))
    assert versions, "no versioned glibc symbols: not a glibc binary?"
    too_new = sorted(v for v in versions if tuple(map(int, v.split("."))) > (2, 17))
    assert not too_new, f"symbols need GLIBC_{too_new}: " + "\n".join(
        line for line in table.splitlines() if any(f"GLIBC_{v}" in line for v in too_new))


@LINUX
def test_linux_binary_links_only_the_c_runtime(binaries, platform):
    needed = re.findall(r"NEEDED\s+(\S+)", run(["objdump", "-p", str(binaries[platform])]))
    assert "libc.so.6" in needed
    assert set(needed) <= C_RUNTIME, needed


def test_linux64_exports_exactly_the_fmi2_functions(binaries):
    assert dynamic_exports(binaries["so"]) == exported_names_of_map()


def test_aarch64_linux_exports_exactly_what_linux64_exports(binaries):
    assert dynamic_exports(binaries["aarch64-linux"]) == dynamic_exports(binaries["so"])


@LINUX
def test_linux_binary_has_the_unwind_tables_a_caught_panic_needs(binaries, platform):
    """Without them a panic cannot unwind to the catch_unwind of the export: the
    program header the unwinder finds the tables by, the tables, and the landing pads'
    table (destructors run on the way)."""
    path = str(binaries[platform])
    segments = run(["readelf", "-lW", path])
    sections = set(re.findall(r"\]\s+(\.\S+)", run(["readelf", "-SW", path])))
    assert "GNU_EH_FRAME" in segments
    assert {".eh_frame", ".eh_frame_hdr", ".gcc_except_table"} <= sections, sorted(sections)


def test_no_binary_holds_a_path_of_the_machine_that_built_it(fmu_file):
    """The checkout, cargo's home (crates.io's sources, which std built from source
    uses too) and the home folder are the builder's; build-fmu remaps the first two
    (scripts/cargo-platform). A leftover path would make the bytes differ between
    builders. That the remapping is in effect shows in the DLL's std, which names its
    crates.io dependencies' sources (gimli's, in panic locations) under /cargo."""
    cargo_home = Path(os.environ.get("CARGO_HOME", Path.home() / ".cargo"))
    folders = (ROOT, ROOT.resolve(), cargo_home, cargo_home.resolve(), Path.home())
    builder = {f"{folder}/" for folder in folders} | {"/.cargo/registry/", "/.cargo/git/"}
    found = {}
    for archive, entries in ((fmu_file, FMI2_BINARIES), (fmi3_fmu(fmu_file), FMI3_BINARIES)):
        with zipfile.ZipFile(archive) as z:
            for entry in entries.values():
                data = z.read(entry)
                hits = sorted(p for p in builder if p.encode() in data)
                if hits:
                    found[entry] = hits
    assert not found, found
    with zipfile.ZipFile(fmu_file) as z:
        assert b"/cargo/registry/src/" in z.read(FMI2_BINARIES["win64"])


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
    assert exports == dynamic_exports(binaries["so"])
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


# ---------------------------------------------------------------------------------
# aarch64-linux under qemu, against linux64
# ---------------------------------------------------------------------------------

def aarch64_cc(*args: str) -> None:
    """zig's C compiler for aarch64 Linux, glibc 2.17 (the FMU's own linker wrapper)."""
    WORK_AARCH64.mkdir(parents=True, exist_ok=True)
    run([str(AARCH64_CC), "-O2", "-std=c11", "-Wall", "-Wextra", "-Werror", *args])


def qemu(*cmd: str, timeout: int = 600) -> subprocess.CompletedProcess:
    """A program for aarch64 under qemu-user, with the aarch64 glibc and loader."""
    return subprocess.run([QEMU_AARCH64, "-L", AARCH64_SYSROOT, *cmd], capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def aarch64_masters(binaries):
    """Both C masters compiled for aarch64 and for the host, and a runner that runs a
    master's command on aarch64-linux (under qemu) and on linux64 (natively)."""
    src = ROOT / "tests" / "win64"
    exes = {}
    for master in ("fmi_master", "fmi3_master"):
        exes[master] = WORK_AARCH64 / master
        aarch64_cc("-o", str(exes[master]), str(src / f"{master}.c"), "-ldl", "-lm")
        run(["gcc", "-O2", "-std=c11", "-Wall", "-Wextra", "-Werror",
             "-o", str(WORK_AARCH64 / f"{master}-x86_64"), str(src / f"{master}.c"), "-ldl",
             "-lm"])
    keys = {"fmi_master": H.model_description().guid,
            "fmi3_master": fmpy.read_model_description(
                str(fmi3_fmu(H.require_fmu()))).instantiationToken}

    def on(master: str, command: str) -> dict[str, tuple[int, str]]:
        arm = qemu(str(exes[master]), str(binaries["aarch64-linux"]), keys[master], command)
        x86 = subprocess.run([str(WORK_AARCH64 / f"{master}-x86_64"), str(binaries["linux64"]),
                              keys[master], command], capture_output=True, text=True,
                             timeout=300)
        return {"aarch64-linux": (arm.returncode, arm.stdout + arm.stderr),
                "linux64": (x86.returncode, x86.stdout + x86.stderr)}

    return on


@pytest.mark.parametrize("command", ["default", "base"])
def test_aarch64_linux_runs_bit_identical_to_linux64(aarch64_masters, command):
    """All 10 outputs after 2000 steps as IEEE-754 bits, and a hash of all of them at
    every step: the same on both machines, so no FMA contraction, libm or
    code-generation difference shows."""
    out = aarch64_masters("fmi_master", command)
    (code_a, arm), (code_x, x86) = out["aarch64-linux"], out["linux64"]
    assert code_a == 0 and code_x == 0, out
    assert arm == x86
    values = parse_run(arm)
    assert values["case"] == command and values["t"] == 2.0
    print(f"\n{command}: aarch64-linux = linux64: x_max {values['x_max']!r}, "
          f"x_min {values['x_min']!r}, trajectory_fnv1a {values['trajectory_fnv1a']}")
    if command == "default":
        assert values["x_max"] == pytest.approx(0.6999, abs=1e-3)


def test_aarch64_linux_passes_the_calling_sequence_and_bad_input_checks(aarch64_masters):
    out = aarch64_masters("fmi_master", "checks")
    (code_a, arm), (code_x, x86) = out["aarch64-linux"], out["linux64"]
    assert code_a == 0, arm
    assert "FAIL" not in arm
    assert len([line for line in arm.splitlines() if line.startswith("ok ")]) >= 15, arm
    assert (code_a, arm) == (code_x, x86), "the same checks, the same verdicts"


@pytest.mark.parametrize("command", ["plain", "events", "early", "checks"])
def test_aarch64_linux_runs_the_fmi3_functions_like_linux64(aarch64_masters, command):
    out = aarch64_masters("fmi3_master", command)
    assert out["aarch64-linux"][0] == 0, out["aarch64-linux"][1]
    assert out["aarch64-linux"] == out["linux64"]
    assert "FAIL" not in out["aarch64-linux"][1]


def test_panic_probe_is_built_with_the_fmus_release_profile():
    """The probe stands for the FMU only if it is compiled the same way: as a member of
    the FMU's workspace it has the workspace's profile, and it must have none of its
    own (cargo would ignore it, with a warning)."""
    fmu = tomllib.loads((ROOT / "Cargo.toml").read_text())
    probe = tomllib.loads((PANIC_PROBE / "Cargo.toml").read_text())
    assert "tests/panic-probe" in fmu["workspace"]["members"]
    assert "profile" not in probe and "workspace" not in probe
    assert fmu["profile"]["release"]["panic"] == "unwind"
    # With the FMU's crate types the probe shares its std (built from source): cargo
    # compiles a dependency of cdylibs only as bitcode, of an rlib also as machine code,
    # and those are two builds of std. (With another set the probe's build below
    # compiles std again for every target: minutes, not seconds.)
    assert probe["lib"]["crate-type"] == fmu["lib"]["crate-type"]


def test_aarch64_linux_catches_a_panic_at_the_c_boundary():
    """No call a host can make panics the FMU (tests/fmi_robustness.rs), so the
    test-only probe (tests/panic-probe) panics on purpose below an `extern "C"`
    function that catches it, as the FMU's exports do (src/fmi/exports.rs, whose own
    tests prove that catch on the host). Built by scripts/cargo-platform like the FMU
    (the same std, flags, linker and profile, in the FMU's build folder: only the
    probe itself is compiled, in seconds) and run under
    qemu: each panic is caught with its message, and every frame's destructor runs.
    A binary without working unwinding aborts instead."""
    # The three std-from-source platforms as build-fmu builds them, in one cargo run:
    # asked for alone, aarch64-linux's std would be compiled again (another fingerprint).
    built = subprocess.run([str(ROOT / "scripts" / "cargo-platform"), "win64", "aarch64-linux",
                            "darwin", "--package", "panic_probe"],
                           capture_output=True, text=True, timeout=1800)
    assert built.returncode == 0, built.stderr[-4000:]
    lib = (ROOT / "target" / "cross" / "aarch64-linux" / "aarch64-unknown-linux-gnu" / "release"
           / "libpanic_probe.so")
    sections = run(["readelf", "-SW", str(lib)])
    assert ".eh_frame" in sections and ".gcc_except_table" in sections
    driver = WORK_AARCH64 / "panic_probe_driver"
    aarch64_cc("-o", str(driver), str(PANIC_PROBE / "driver.c"), "-ldl")
    p = qemu(str(driver), str(lib))
    print(f"\n{p.stdout}")
    assert p.returncode == 0, f"{p.returncode}\n{p.stdout}\n{p.stderr}"
    assert "caught 3 of 3" in p.stdout
    # std's panic hook ran too (its message on stderr), with the remapped source path.
    assert p.stderr.count("injected panic at depth 0, value 0.5") == 3, p.stderr
    assert "panicked at tests/panic-probe/src/lib.rs" in p.stderr, p.stderr


# ---------------------------------------------------------------------------------
# darwin, statically (no macOS here to load them)
# ---------------------------------------------------------------------------------

DARWIN = pytest.mark.parametrize("platform", ["x86_64-darwin", "aarch64-darwin"])
# What each thin dylib must be: CPU type and minimum macOS (rustc's defaults).
DARWIN_ARCH = {"x86_64-darwin": (macho.CPU_TYPE_X86_64, (10, 12, 0)),
               "aarch64-darwin": (macho.CPU_TYPE_ARM64, (11, 0, 0))}


@DARWIN
def test_darwin_binary_is_a_dylib_of_its_architecture_and_macos_version(binaries, platform):
    thin = macho.parse(binaries[platform].read_bytes())
    cputype, min_macos = DARWIN_ARCH[platform]
    assert thin.cputype == cputype
    assert thin.filetype == macho.MH_DYLIB
    assert thin.platform == macho.PLATFORM_MACOS
    assert thin.min_macos == min_macos


def test_darwin64_is_the_universal_file_of_the_two_thin_dylibs(binaries):
    data = binaries["darwin64"].read_bytes()
    slices = macho.fat_slices(data)
    assert [cputype for cputype, *_ in slices] == [macho.CPU_TYPE_X86_64, macho.CPU_TYPE_ARM64]
    for (cputype, offset, size, align), platform in zip(slices, ["x86_64-darwin",
                                                                 "aarch64-darwin"]):
        # Each slice at its page size (4 KiB, 16 KiB), and byte for byte the thin file,
        # so its signature holds inside the universal file too.
        assert align == (12 if cputype == macho.CPU_TYPE_X86_64 else 14)
        assert offset % (1 << align) == 0
        assert data[offset:offset + size] == binaries[platform].read_bytes(), platform


@DARWIN
def test_darwin_binary_exports_exactly_the_fmi_functions(binaries, platform):
    trie = run(["llvm-objdump", "--macho", "--exports-trie", str(binaries[platform])])
    exported = set(re.findall(r"^\s*0x[0-9A-Fa-f]+\s+(\S+)", trie, re.M))
    assert exported == {f"_{name}" for name in exported_names_of_map()}
    assert "_callback_log" not in exported


@DARWIN
def test_darwin_binary_links_only_libsystem_and_names_itself_by_rpath(binaries, platform):
    thin = macho.parse(binaries[platform].read_bytes())
    assert thin.id_dylib == "@rpath/QzsIsolator.dylib"
    assert thin.dylibs == ["/usr/lib/libSystem.B.dylib"]
    assert thin.rpaths == []
    # Two-level namespace: every import is bound to libSystem, and all resolved at link.
    assert thin.flags & 0x1 and thin.flags & 0x80, "not MH_NOUNDEFS | MH_TWOLEVEL"
    undefined = run(["llvm-nm", "-m", "--undefined-only", str(binaries[platform])])
    imports = [line for line in undefined.splitlines() if line.strip()]
    assert imports
    assert all(line.endswith("(from libSystem)") for line in imports), [
        line for line in imports if not line.endswith("(from libSystem)")]


@DARWIN
def test_darwin_binary_has_a_valid_ad_hoc_signature_over_every_page(binaries, platform):
    verdict = macho.check_signature(binaries[platform].read_bytes())
    assert verdict.startswith("ok (ad-hoc"), verdict


def test_the_signature_check_catches_a_changed_byte(binaries):
    data = bytearray(binaries["aarch64-darwin"].read_bytes())
    data[0x4000 + 100] ^= 0x01  # in the code, past the headers: page 4 of 4 KiB
    assert macho.check_signature(bytes(data)) == "page 4 hash mismatch"


@DARWIN
def test_darwin_binary_has_the_unwind_tables_a_caught_panic_needs(binaries, platform):
    """The tables (__eh_frame; Apple's compact __unwind_info), the landing pads'
    (__gcc_except_tab), and the unwinder imported from libSystem. LLD 14 linked the
    dylib but dropped the first two (see the next test)."""
    thin = macho.parse(binaries[platform].read_bytes())
    assert {("__TEXT", "__eh_frame"), ("__TEXT", "__gcc_except_tab"),
            ("__TEXT", "__unwind_info")} <= thin.sections, sorted(thin.sections)
    undefined = run(["llvm-nm", "--undefined-only", str(binaries[platform])])
    assert "__Unwind_RaiseException" in undefined
    page = 1 << (14 if platform == "aarch64-darwin" else 12)
    assert all(fileoff % page == 0 for _, _, fileoff in thin.segment_aligns), thin.segment_aligns


@pytest.mark.parametrize("major", [14, 15])
def test_darwin_linker_refuses_an_lld_older_than_15(tmp_path, major):
    """scripts/linkers/darwin-ld64 with a stand-in LLD that only says its version:
    14 is refused before linking, 15 is run (here: it prints its arguments)."""
    fake = tmp_path / "ld64.lld"
    fake.write_text("#!/bin/sh\n"
                    f'if [ "$1" = --version ]; then echo "LLD {major}.0.6 (compatible with GNU linkers)"; '
                    'else echo "linked: $*"; fi\n')
    fake.chmod(0o755)
    p = subprocess.run([str(ROOT / "scripts" / "linkers" / "darwin-ld64"),
                        "-mmacosx-version-min=11.0", "-dynamiclib", "-o", str(tmp_path / "out")],
                       capture_output=True, text=True, env={**os.environ, "LD64_LLD": str(fake)})
    if major < 15:
        assert p.returncode == 1 and "LLD 15 or newer is" in p.stderr, p
        assert "linked" not in p.stdout
    else:
        assert p.returncode == 0, p
        assert "linked: -platform_version macos 11.0" in p.stdout and "-dylib" in p.stdout


def test_documentation_lists_the_platforms(fmu_file):
    html = zipfile.ZipFile(fmu_file).read("documentation/index.html").decode()
    for entry in FMI2_BINARIES.values():
        assert entry in html
