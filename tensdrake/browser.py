"""Headless screenshots of report pages and Meshcat replays (Debian's ``chromium``).

Used by the browser test of the report and to render the README's picture. The flags are those that
work on a machine without a display, GPU or outside network: software WebGL (SwiftShader) for
Meshcat's three.js, no background networking (its connections would be refused, many at a time), a
fresh profile per call, and a virtual time budget so the page's scripts run before the capture.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

INSTALL_HINT = ("headless Chromium is needed: on Debian/Ubuntu `sudo apt-get install chromium` "
                "(make install does it when run as root), or set TENSDRAKE_CHROMIUM=/path/to/chromium")


class BrowserError(RuntimeError):
    pass


def chromium() -> str | None:
    """The Chromium executable: $TENSDRAKE_CHROMIUM, else chromium / chromium-browser on PATH."""
    env = os.environ.get("TENSDRAKE_CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def screenshot(page: str | os.PathLike, png: str | os.PathLike, width: int = 1100, height: int = 900,
               wait_ms: int = 15000, timeout_s: float = 180.0) -> Path:
    """Render ``page`` (a local HTML file) headless and save a PNG of the first ``height`` pixels."""
    exe = chromium()
    if exe is None:
        raise BrowserError(INSTALL_HINT)
    page, png = Path(page).resolve(), Path(png).resolve()
    if not page.is_file():
        raise BrowserError(f"no such page: {page}")
    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="tensdrake-chromium-") as profile:
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
               "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
               "--disable-sync", "--disable-quic", "--no-first-run", "--hide-scrollbars",
               f"--user-data-dir={profile}", f"--window-size={width},{height}",
               f"--virtual-time-budget={wait_ms}", f"--screenshot={png}", page.as_uri()]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise BrowserError(f"chromium did not finish rendering {page.name} in {timeout_s:.0f} s") from None
    if not png.is_file():
        raise BrowserError(f"chromium wrote no screenshot of {page.name} (exit {r.returncode}): "
                           f"{r.stderr.strip().splitlines()[-1] if r.stderr.strip() else 'no message'}")
    return png
