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


def dump_dom(page: Path, size: str = "1280,1000") -> str:
    """The page's DOM after its load event (scripts run), in a window of ``size``
    (width,height in CSS pixels)."""
    return _run([f"--window-size={size}", "--dump-dom", page.resolve().as_uri()])


def screenshot(page: Path, png: Path, size: str = "1200,3000") -> Path:
    """Save a screenshot of ``page`` to ``png``."""
    _run([f"--screenshot={png.resolve()}", f"--window-size={size}", page.resolve().as_uri()])
    return png


def page_facts(page: Path, size: str = "1280,1000") -> dict[str, str]:
    """The ``data-*`` facts :data:`nseca.report.page_check.PAGE_CHECK_SCRIPT` records on
    ``<body>`` after load (images loaded, overflowing elements, sections with key tables)."""
    import re

    dom = dump_dom(page, size)
    body = re.search(r"<body([^>]*)>", dom)
    assert body is not None, f"no <body> in the DOM of {page}"
    return dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1)))


def visible_text(dom: str) -> str:
    """The text a reader sees of ``dom`` without opening anything: the page's text outside
    ``<details>`` (folded away), ``<code>``, ``<script>`` and ``<style>``, tags removed."""
    import html
    import re

    text = dom
    for tag in ("script", "style", "details", "code"):
        # innermost first, so nested elements of the same tag go too
        pattern = re.compile(rf"<{tag}\b[^>]*>(?:(?!<{tag}\b).)*?</{tag}>", re.S | re.I)
        while True:
            text, n = pattern.subn(" ", text)
            if not n:
                break
    return html.unescape(re.sub(r"<[^>]+>", " ", text))


def artifacts_dir(default: Path) -> Path:
    """Where a test keeps its screenshots: ``$NSECA_TEST_ARTIFACTS`` when set, else
    ``default`` (the test's ``tmp_path``); created if missing."""
    import os

    path = Path(os.environ.get("NSECA_TEST_ARTIFACTS") or default)
    path.mkdir(parents=True, exist_ok=True)
    return path
