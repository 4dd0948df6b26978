"""Reading the darwin FMU binaries (Mach-O) for tests/test_platforms.py, with no macOS
tool: the universal (fat) header, the load commands, the sections, and the ad-hoc code
signature, checked as macOS checks it before it maps code (on Apple silicon, no code
runs without a valid signature; a change to the file after linking breaks it).
llvm-objdump reads the export trie (see the test)."""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass, field

MH_MAGIC_64 = 0xFEEDFACF
FAT_MAGIC = 0xCAFEBABE
CPU_TYPE_X86_64 = 0x01000007
CPU_TYPE_ARM64 = 0x0100000C
MH_DYLIB = 6

LC_SEGMENT_64 = 0x19
LC_ID_DYLIB = 0x0D
LC_LOAD_DYLIB = 0x0C
LC_LOAD_WEAK_DYLIB = 0x80000018
LC_REEXPORT_DYLIB = 0x8000001F
LC_LAZY_LOAD_DYLIB = 0x20
LC_LOAD_UPWARD_DYLIB = 0x80000023
LC_CODE_SIGNATURE = 0x1D
LC_VERSION_MIN_MACOSX = 0x24
LC_BUILD_VERSION = 0x32
LC_RPATH = 0x8000001C
DYLIB_COMMANDS = {LC_LOAD_DYLIB, LC_LOAD_WEAK_DYLIB, LC_REEXPORT_DYLIB, LC_LAZY_LOAD_DYLIB,
                  LC_LOAD_UPWARD_DYLIB}
PLATFORM_MACOS = 1

CSMAGIC_EMBEDDED_SIGNATURE = 0xFADE0CC0
CSMAGIC_CODEDIRECTORY = 0xFADE0C02
CS_ADHOC = 0x2
CS_HASHTYPE_SHA256 = 2


def version(packed: int) -> tuple[int, int, int]:
    """A Mach-O version number, xxxx.yy.zz in nibbles."""
    return packed >> 16, (packed >> 8) & 0xFF, packed & 0xFF


def fat_slices(data: bytes) -> list[tuple[int, int, int, int]]:
    """(cputype, offset, size, align) of each slice of a universal file."""
    magic, n = struct.unpack_from(">II", data, 0)
    assert magic == FAT_MAGIC, "not a universal Mach-O"
    slices = []
    for i in range(n):
        cputype, _, offset, size, align = struct.unpack_from(">iIIII", data, 8 + 20 * i)
        slices.append((cputype, offset, size, align))
    return slices


@dataclass
class Thin:
    """A thin 64-bit Mach-O file."""
    cputype: int
    filetype: int
    flags: int
    id_dylib: str | None = None
    dylibs: list[str] = field(default_factory=list)
    rpaths: list[str] = field(default_factory=list)
    sections: set[tuple[str, str]] = field(default_factory=set)
    segment_aligns: list[tuple[str, int, int]] = field(default_factory=list)  # name, vmaddr, fileoff
    min_macos: tuple[int, int, int] | None = None
    sdk: tuple[int, int, int] | None = None
    platform: int | None = None
    code_signature: tuple[int, int] | None = None  # dataoff, datasize


def cstring(data: bytes, at: int) -> str:
    return data[at:data.index(b"\0", at)].decode()


def parse(data: bytes) -> Thin:
    magic, cputype, _, filetype, ncmds, _, flags = struct.unpack_from("<IiIIIII", data, 0)
    assert magic == MH_MAGIC_64, "not a thin 64-bit little-endian Mach-O"
    thin = Thin(cputype, filetype, flags)
    off = 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, off)
        if cmd == LC_SEGMENT_64:
            segname = data[off + 8:off + 24].rstrip(b"\0").decode()
            vmaddr, _, fileoff, _, _, _, nsects, _ = struct.unpack_from("<QQQQiiII", data, off + 24)
            thin.segment_aligns.append((segname, vmaddr, fileoff))
            for k in range(nsects):
                s = off + 72 + 80 * k
                sectname = data[s:s + 16].rstrip(b"\0").decode()
                thin.sections.add((data[s + 16:s + 32].rstrip(b"\0").decode(), sectname))
        elif cmd == LC_ID_DYLIB:
            thin.id_dylib = cstring(data, off + struct.unpack_from("<I", data, off + 8)[0])
        elif cmd in DYLIB_COMMANDS:
            thin.dylibs.append(cstring(data, off + struct.unpack_from("<I", data, off + 8)[0]))
        elif cmd == LC_RPATH:
            thin.rpaths.append(cstring(data, off + struct.unpack_from("<I", data, off + 8)[0]))
        elif cmd == LC_BUILD_VERSION:
            platform, minos, sdk = struct.unpack_from("<III", data, off + 8)
            thin.platform, thin.min_macos, thin.sdk = platform, version(minos), version(sdk)
        elif cmd == LC_VERSION_MIN_MACOSX:
            minos, sdk = struct.unpack_from("<II", data, off + 8)
            thin.platform, thin.min_macos, thin.sdk = PLATFORM_MACOS, version(minos), version(sdk)
        elif cmd == LC_CODE_SIGNATURE:
            thin.code_signature = struct.unpack_from("<II", data, off + 8)
        off += size
    return thin


def check_signature(data: bytes) -> str:
    """'ok (...)' if the embedded signature's CodeDirectory hashes every page of the
    file up to its code limit correctly (SHA-256), else what is wrong."""
    sig = parse(data).code_signature
    if sig is None:
        return "no LC_CODE_SIGNATURE"
    base = sig[0]
    magic, _, count = struct.unpack_from(">III", data, base)
    if magic != CSMAGIC_EMBEDDED_SIGNATURE:
        return "no embedded signature SuperBlob"
    for i in range(count):
        _, blob = struct.unpack_from(">II", data, base + 12 + 8 * i)
        cd = base + blob
        if struct.unpack_from(">I", data, cd)[0] != CSMAGIC_CODEDIRECTORY:
            continue
        (_, _, _, flags, hash_off, _, _, n_code, code_limit, hash_size, hash_type, _,
         page_log) = struct.unpack_from(">IIIIIIIIIBBBB", data, cd)
        if hash_type != CS_HASHTYPE_SHA256:
            return f"hash type {hash_type}, not SHA-256"
        page = 1 << page_log
        if code_limit != base or n_code != -(-code_limit // page):
            return f"the CodeDirectory covers {n_code} pages up to {code_limit}, not the file up to its signature at {base}"
        for k in range(n_code):
            chunk = data[k * page:min((k + 1) * page, code_limit)]
            want = data[cd + hash_off + k * hash_size:cd + hash_off + (k + 1) * hash_size]
            if hashlib.sha256(chunk).digest()[:hash_size] != want:
                return f"page {k} hash mismatch"
        kind = "ad-hoc" if flags & CS_ADHOC else "signed"
        return f"ok ({kind}, {n_code} pages of {page} bytes)"
    return "no CodeDirectory"
