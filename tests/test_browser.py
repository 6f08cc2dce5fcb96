"""The screenshot helper survives a Chromium that hangs (it did once in CI) and says when it cannot.

A stand-in "chromium" script plays the browser, so these run without one and cannot hang the suite.
"""

import stat

import pytest

from tensdrake import browser


def _fake_chromium(tmp_path, body):
    exe = tmp_path / "fake-chromium"
    exe.write_text("#!/bin/sh\n" + body)
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return exe


# the first call hangs, the next one writes the --screenshot= file as Chromium does
HANG_ONCE = """
for a in "$@"; do case "$a" in --screenshot=*) out="${a#--screenshot=}";; esac; done
if [ ! -e "$MARK" ]; then touch "$MARK"; sleep 30; fi
printf 'png' > "$out"
"""


def test_a_hung_call_is_killed_and_retried(tmp_path, monkeypatch):
    monkeypatch.setenv("TENSDRAKE_CHROMIUM", str(_fake_chromium(tmp_path, HANG_ONCE)))
    monkeypatch.setenv("MARK", str(tmp_path / "hung-once"))
    page = tmp_path / "p.html"
    page.write_text("<html></html>")
    png = browser.screenshot(page, tmp_path / "p.png", timeout_s=6.0, attempts=3)
    assert png.read_text() == "png" and (tmp_path / "hung-once").exists()


def test_always_hanging_and_no_screenshot_are_named(tmp_path, monkeypatch):
    page = tmp_path / "p.html"
    page.write_text("<html></html>")
    monkeypatch.setenv("TENSDRAKE_CHROMIUM", str(_fake_chromium(tmp_path, "sleep 30\n")))
    with pytest.raises(browser.BrowserError, match=r"p\.html: 2 attempts of 0\.5 s each hung"):
        browser.screenshot(page, tmp_path / "p.png", timeout_s=1.0, attempts=2)
    # a screenshot left by an earlier call does not pass for this one
    (tmp_path / "p.png").write_text("old")
    monkeypatch.setenv("TENSDRAKE_CHROMIUM", str(_fake_chromium(tmp_path, "echo 'no GL' >&2; exit 3\n")))
    with pytest.raises(browser.BrowserError, match=r"no screenshot of p\.html \(exit 3\): no GL"):
        browser.screenshot(page, tmp_path / "p.png", timeout_s=5.0)
    assert not (tmp_path / "p.png").exists()
    with pytest.raises(browser.BrowserError, match="no such page"):
        browser.screenshot(tmp_path / "missing.html", tmp_path / "p.png")
