"""Which FMU the tools open by default: one rule (qzs.fmu.fmu_path) for every command."""

from __future__ import annotations

from qzs import fmu as H
from qzs import sweep as qs


def test_the_full_archive_then_the_host_only_one(tmp_path, monkeypatch):
    """$QZS_FMU first; else ./build-fmu's archive; else, when only scripts/paper has
    run, its host-only archive; with neither, the full archive's path (whose absence
    the tools then report)."""
    full, host = tmp_path / "QzsIsolator.fmu", tmp_path / "host-only" / "QzsIsolator.fmu"
    monkeypatch.setattr(H, "DEFAULT_FMU", full)
    monkeypatch.setattr(H, "HOST_ONLY_FMU", host)
    monkeypatch.delenv("QZS_FMU", raising=False)
    assert H.fmu_path() == full == qs.default_fmu()
    host.parent.mkdir()
    host.write_bytes(b"")
    assert H.fmu_path() == host == qs.default_fmu()
    full.write_bytes(b"")
    assert H.fmu_path() == full == qs.default_fmu()
    monkeypatch.setenv("QZS_FMU", str(tmp_path / "mine.fmu"))
    assert H.fmu_path() == (tmp_path / "mine.fmu").resolve() == qs.default_fmu()
