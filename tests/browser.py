"""Rendering a report in headless Chromium (Debian's ``chromium``) at a laptop's width."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
"""Where the screenshots are left for a person to look at (ignored by git)."""


def render_in_chromium(page: Path, shot_name: str) -> str:
    """Render ``page`` in headless chromium at 1366 px: a screenshot in tests/artifacts, no console
    error, and the page no wider than the window; returns the page's text."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "chromium is needed to check the report (.ci/run installs it)"
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / shot_name
    shot.unlink(missing_ok=True)
    common = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
              f"--user-data-dir={ARTIFACTS / 'chromium-profile'}", "--enable-logging=stderr", "--v=0",
              "--window-size=1366,3000"]
    done = subprocess.run([*common, f"--screenshot={shot}", page.as_uri()], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert shot.exists() and shot.stat().st_size > 20_000
    page_errors = [line for line in done.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    assert not page_errors, page_errors
    # the page's width beyond the window, measured by the browser once everything is laid out
    probe = page.with_name("overflow-probe.html")
    probe.write_text(page.read_text().replace("</body>", (
        "<script>window.addEventListener('load', () => document.body.setAttribute('data-overflow',"
        " String(document.documentElement.scrollWidth - window.innerWidth)))</script></body>")))
    dom = subprocess.run([*common, "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()], capture_output=True,
                         text=True, timeout=120, check=False)
    probe.unlink()
    found = re.search(r'data-overflow="(-?\d+)"', dom.stdout)
    assert found, dom.stderr[-2000:]
    assert int(found.group(1)) <= 0, f"the page is {found.group(1)} px wider than a 1366 px window"
    return page.read_text()
