"""Headless screenshots of report pages and Meshcat replays (Debian's ``chromium``).

Used by the browser test of the report and to render the README's picture. The flags are those that
work on a machine without a display, GPU or outside network: software WebGL (SwiftShader) for
Meshcat's three.js, no background networking (its connections would be refused, many at a time), a
fresh profile per call, and a real-time cap on the page load (``--timeout``): the capture follows the
load event, after the pages' inline scripts have run and drawn a first frame.

Not ``--virtual-time-budget``: with it Chromium 150 hangs before the capture in about one call in ten
(virtual time never expires; a known Chromium behaviour), which failed CI once. A call that still
hangs is killed and retried with a fresh profile.
"""

from __future__ import annotations

import os
import shutil
import signal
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
               wait_ms: int = 15000, timeout_s: float = 180.0, attempts: int = 3) -> Path:
    """Render ``page`` (a local HTML file) headless and save a PNG of the first ``height`` pixels.

    ``wait_ms`` caps the page load in real time; ``timeout_s`` bounds all ``attempts`` together."""
    exe = chromium()
    if exe is None:
        raise BrowserError(INSTALL_HINT)
    if attempts < 1:
        raise ValueError(f"attempts must be >= 1, got {attempts}")
    page, png = Path(page).resolve(), Path(png).resolve()
    if not page.is_file():
        raise BrowserError(f"no such page: {page}")
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)             # a PNG left from an earlier call must not pass for this one
    for _ in range(attempts):
        with tempfile.TemporaryDirectory(prefix="tensdrake-chromium-") as profile:
            cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                   "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                   "--disable-sync", "--disable-quic", "--no-first-run", "--hide-scrollbars",
                   f"--user-data-dir={profile}", f"--window-size={width},{height}",
                   f"--timeout={wait_ms}", f"--screenshot={png}", page.as_uri()]
            # its own process group, so a hung call is killed with its renderer and GPU processes
            proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                    start_new_session=True)
            try:
                _, err = proc.communicate(timeout=timeout_s / attempts)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()                 # not communicate(): a survivor holding the pipe would block it
                proc.stderr.close()
                continue
        if png.is_file():
            return png
        raise BrowserError(f"chromium wrote no screenshot of {page.name} (exit {proc.returncode}): "
                           f"{err.strip().splitlines()[-1] if err.strip() else 'no message'}")
    raise BrowserError(f"chromium did not finish rendering {page.name}: {attempts} attempts of "
                       f"{timeout_s / attempts:.3g} s each hung")
