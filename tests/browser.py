"""Headless Chromium for tests: load a page, read its DOM after load, take a screenshot."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--virtual-time-budget=10000",
]


def chromium_path() -> str:
    """Path of the chromium binary; .ci/run installs it, so its absence is an error."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        raise RuntimeError("chromium not found: install Debian's 'chromium' (.ci/run does)")
    return path


def _run(args: list[str]) -> str:
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [chromium_path(), *_FLAGS, f"--user-data-dir={profile}", *args],
            capture_output=True, text=True, timeout=120, check=False,
        )
    if proc.returncode != 0:
        raise RuntimeError(f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return proc.stdout


def dump_dom(page: Path) -> str:
    """The page's DOM after its load event (scripts run)."""
    return _run(["--dump-dom", page.resolve().as_uri()])


def screenshot(page: Path, png: Path, size: str = "1200,3000") -> Path:
    """Save a screenshot of ``page`` to ``png``."""
    _run([f"--screenshot={png.resolve()}", f"--window-size={size}", page.resolve().as_uri()])
    return png
