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


_PROBE = """<script>window.addEventListener('load', () => {
  const out = {width: document.documentElement.scrollWidth - window.innerWidth, images: [], scrolling: [], wide: []};
  for (const img of document.images) {
    const box = img.getBoundingClientRect();
    out.images.push([img.alt, img.naturalWidth, img.naturalHeight, box.width, box.height]);
  }
  for (const el of document.body.querySelectorAll('*')) {
    const style = getComputedStyle(el);
    const scrolls = ['auto', 'scroll'].includes(style.overflowY) || ['auto', 'scroll'].includes(style.overflowX);
    if (scrolls && (el.scrollHeight > el.clientHeight + 1 || el.scrollWidth > el.clientWidth + 1)) {
      out.scrolling.push([el.tagName, el.className, el.clientWidth, el.clientHeight, el.scrollWidth, el.scrollHeight]);
    }
    const box = el.getBoundingClientRect();
    if (box.right > window.innerWidth + 1) out.wide.push([el.tagName, el.className, Math.round(box.right)]);
  }
  document.body.setAttribute('data-layout', btoa(unescape(encodeURIComponent(JSON.stringify(out)))));
})</script></body>"""


def layout_in_chromium(page: Path, width: int = 1366) -> dict:
    """How headless chromium lays ``page`` out at ``width`` px: ``width`` the page's overflow
    beyond the window [px], ``images`` (alt, natural width, natural height, shown width, shown
    height) [px], ``scrolling`` the elements that scroll their content (tag, class, client and
    scroll sizes), ``wide`` the elements reaching past the window's right edge."""
    import base64
    import json

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "chromium is needed to check the report (.ci/run installs it)"
    ARTIFACTS.mkdir(exist_ok=True)
    probe = page.with_name("layout-probe.html")
    probe.write_text(page.read_text().replace("</body>", _PROBE))
    done = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                           "--disable-background-networking", "--disable-component-update", "--disable-sync",
                           "--hide-scrollbars", f"--user-data-dir={ARTIFACTS / 'chromium-profile'}",
                           f"--window-size={width},3000", "--virtual-time-budget=10000", "--dump-dom",
                           probe.as_uri()], capture_output=True, text=True, timeout=180, check=False)
    probe.unlink()
    found = re.search(r'data-layout="([^"]+)"', done.stdout)
    assert found, done.stderr[-2000:]
    return json.loads(base64.b64decode(found.group(1)).decode())
