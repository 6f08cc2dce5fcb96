"""The report folder (tensdrake.report) and its check in a real browser (headless Chromium)."""

import os
import re

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from tensdrake import browser
from tensdrake.report import Report

matplotlib.use("Agg")


def _report():
    rep = Report("test report", "a subtitle")
    sec = rep.section("Numbers", "intro text")
    sec.table([{"quantity": "error", "value": 1.23456e-3}, {"quantity": "gain", "value": 70}],
              units={"value": "SI"}, caption="a table")
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot(np.linspace(0, 1, 50), np.sin(np.linspace(0, 6, 50)), lw=4, color="red")
    ax.set_xlabel("time (s)")
    sec.figure(fig, "plot.png", "a red sine")
    sec.file("scenario.yaml", "a: 1\n")
    sec.text("a <note> & more", note=True)
    return rep


def test_folder_is_complete_offline_and_escaped(tmp_path):
    index = _report().write(tmp_path / "rep")
    page = index.read_text()
    assert sorted(p.name for p in index.parent.iterdir()) == ["index.html", "plot.png", "scenario.yaml"]
    assert "(SI)</th>" in page and "0.001235" in page and "&lt;note&gt; &amp; more" in page
    # offline: nothing is fetched from elsewhere (no http(s) in any src/href, no <script src>, no @import)
    assert not re.search(r'(src|href)="(https?:)?//', page) and "@import" not in page
    assert not any(s.startswith(".") for s in os.listdir(tmp_path))   # no temporary left behind


def test_an_interrupted_write_leaves_the_old_folder(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    _report().write(out)
    before = (out / "index.html").read_text()
    rep = _report()
    rep.section("broken").file("bad.bin", b"x")

    def boom(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(Report, "html", boom)
    with pytest.raises(OSError, match="disk full"):
        rep.write(out)
    assert (out / "index.html").read_text() == before and not (out / "bad.bin").exists()
    assert sorted(os.listdir(tmp_path)) == ["rep"]


def test_bad_names_are_refused(tmp_path):
    rep = Report("x")
    rep.section("a").file("same.txt", "1")
    rep.section("b").file("same.txt", "2")
    with pytest.raises(ValueError, match="same.txt"):
        rep.write(tmp_path / "r")
    fig = plt.figure()
    with pytest.raises(ValueError, match="png"):
        Report("y").section("c").figure(fig, "plot.svg", "svg")


def _need_browser():
    if browser.chromium() is None:
        msg = browser.INSTALL_HINT
        if os.environ.get("TENSDRAKE_REQUIRE_BROWSER") == "1":
            pytest.fail(msg)
        pytest.skip(msg)


def _pixels(png):
    from PIL import Image
    return np.asarray(Image.open(png).convert("RGB"), dtype=int)


def test_report_and_meshcat_replay_render_in_a_real_browser(tmp_path):
    """The page's figure and the replay's structure are drawn: red plot pixels on the page, and inside
    the replay strut (brown) and cable pixels that differ from Meshcat's grey background."""
    _need_browser()
    from pydrake.geometry import Meshcat, MeshcatParams

    from diagrams.simulation import simulate
    from tensdrake import catalog

    meshcat = Meshcat(MeshcatParams(port=0))
    simulate(catalog.load("manipulator"), 0.02, meshcat=meshcat, record=True, progress=False)
    rep = _report()
    rep.section("Replay").embed("replay.html", meshcat.StaticHtml(), "Meshcat replay")
    index = rep.write(tmp_path / "rep")

    page = _pixels(browser.screenshot(index, tmp_path / "page.png", 1000, 1400))
    red = (page[..., 0] > 180) & (page[..., 1] < 80) & (page[..., 2] < 80)
    assert red.sum() > 300, "the plot is not drawn"

    replay = _pixels(browser.screenshot(index.parent / "replay.html", tmp_path / "replay.png", 1000, 800))
    r, g, b = replay[..., 0], replay[..., 1], replay[..., 2]
    grey = (np.abs(r - g) < 12) & (np.abs(g - b) < 20)        # background gradient and platforms
    coloured = ~grey
    assert coloured.sum() > 2000, "no struts or cables drawn in the replay"
    h, w = coloured.shape
    ys, xs = np.nonzero(coloured)
    # the structure sits in the middle of the view (framed camera), not in a corner or a band
    assert 0.25 * w < xs.mean() < 0.75 * w and 0.2 * h < ys.mean() < 0.8 * h
    # ... and is seen whole: it spans a good part of the view in both directions
    assert np.ptp(xs) > 0.15 * w and np.ptp(ys) > 0.25 * h
