"""``make test``'s browser step (scripts/ensure_browser.sh: headless Chromium and pdftoppm):
present → nothing to do; missing and no way to install them → one line saying what to
install, exit 1 (make stops there)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "ensure_browser.sh"
BASH = shutil.which("bash")


def _bin_with(tmp_path: Path, *tools: str) -> Path:
    """A PATH folder holding only ``tools`` (links to the real ones)."""
    d = tmp_path / "bin"
    d.mkdir()
    for t in tools:
        real = shutil.which(t)
        assert real is not None, f"{t} not found"
        (d / t).symlink_to(real)
    return d


def test_missing_browser_without_apt_is_one_line(tmp_path):
    path = _bin_with(tmp_path, "id")
    proc = subprocess.run([BASH, str(SCRIPT)], env={"PATH": str(path)}, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "chromium" in lines[0] and "install" in lines[0]
    assert proc.stdout == ""


def _fake(path: Path, name: str) -> None:
    fake = path / name
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)


def test_present_browser_is_left_alone(tmp_path):
    path = _bin_with(tmp_path, "id")
    _fake(path, "chromium")
    _fake(path, "pdftoppm")
    proc = subprocess.run([BASH, str(SCRIPT)], env={"PATH": str(path)}, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout == "" and proc.stderr == ""


def test_missing_pdftoppm_without_apt_is_one_line(tmp_path):
    path = _bin_with(tmp_path, "id")
    _fake(path, "chromium")
    proc = subprocess.run([BASH, str(SCRIPT)], env={"PATH": str(path)}, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1 and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "poppler-utils" in lines[0] and "install" in lines[0]
    assert "apt-get install poppler-utils" in lines[0]
