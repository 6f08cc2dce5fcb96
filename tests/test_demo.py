"""The main job: `tensdrake demo --quick` writes the report, and a real browser draws it."""

import json
import os
import re

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from tensdrake import browser
from tensdrake.cli import main

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

LEGENDS_OVER_AXES = []      # (figure title or axes label, legend texts) of a legend drawn over an axes


def _legends_over_axes(fig):
    """The legends of ``fig`` whose box overlaps an axes' plotting area (they may cover a curve)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [*fig.legends, *(a.get_legend() for a in fig.axes if a.get_legend() is not None)]
    return [(fig.axes[0].get_ylabel() if fig.axes else "", [t.get_text() for t in leg.get_texts()])
            for leg in legends if any(leg.get_window_extent(renderer).overlaps(a.get_window_extent(renderer))
                                      for a in fig.axes)]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "report"
    save = Figure.savefig

    def checked(fig, *a, **kw):
        LEGENDS_OVER_AXES.extend(_legends_over_axes(fig))
        return save(fig, *a, **kw)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", checked)
        assert main(["demo", "--quick", "--no-progress", "--json", "--out", str(out)]) == 0
    return out


def test_report_folder_holds_the_figures_and_their_settings(demo):
    names = set(os.listdir(demo))
    assert {"index.html", "figures.json", "replay.html", "singular_values_open_loop.png", "tracking.png",
            "singular_values_closed_loop.png", "scenario_tracking.yaml"} <= names
    fig = json.loads((demo / "figures.json").read_text())
    # the CTC alone in feedback on all 18 cables (the run the thesis preset replays) tracks the first
    # quarter of the motion to well under a millimetre (the whole trajectory: 0.01 mm), and the tracked run
    # moved (the motion starts at 0.5 s)
    assert fig["tracking"]["ctc"]["cables"] == list(range(1, 19))
    assert 1e-8 < fig["tracking"]["max_tracking_error_m"] < 1e-3
    # the thesis's search returns an unstable loop, the default one a stable loop with the high-pass
    tuned = {(t["plant"], t["as_thesis"]): t for t in fig["tuning"]}
    assert not tuned[("pa1", True)]["stable"] and tuned[("pa1", False)]["stable"]
    assert tuned[("pa1", False)]["attenuation_dB"]["mode1"] > 20.0
    # open against closed loop under the Table 19 noise: Table 20's layout, the thesis's numbers beside
    att = fig["attenuation_noise"]
    assert set(att["attenuation_percent"]) == {"x", "y", "z"}
    assert att["thesis_percent"]["x"]["u"] == 88.6
    assert all(np.isfinite(att["attenuation_percent"][a][w]) for a in "xyz" for w in ("u", "u_dot", "phi", "phi_dot"))
    assert any(n.startswith("deviation_") for n in names) and any(n.startswith("iff_power_") for n in names)
    # the thesis's open-loop norms (ch. 8.1), also at two operating points (0.5 s, T/2 = 1 s hold the peaks)
    assert fig["pa1_hinf_dB"] == pytest.approx(91.0, abs=0.5)
    assert fig["pa2_hinf_dB"] == pytest.approx(14.6, abs=0.2)
    assert fig["structure"]["compressive_cables_at_home"] == [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18]
    page = (demo / "index.html").read_text()
    assert "versions" in page and "drake" in page


def test_the_page_reads_as_a_finished_report(demo):
    """No raw JSON, no 'None', no spread of a single seed, captions that are sentences, paragraphs that
    start with a capital, one number format, and when and from what it was made (page and figures.json)."""
    page = (demo / "index.html").read_text()
    assert "<pre>" not in page and "None" not in page and "+- 0.0" not in page and "\u00b1 0.0" not in page
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page)
    assert captions and all(c[:1].isupper() and " " in c for c in captions)
    assert not any(re.fullmatch(r"[a-z ]+", c) for c in captions)               # not a file stem
    for p in re.findall(r"<p[^>]*>(.*?)</p>", page):
        if not p.startswith("<a "):
            assert not p[:1].islower(), p[:60]
    cells = re.findall(r"<td>([^<]*)</td>", page)
    assert not [c for c in cells if re.search(r"\de(\+|-0)", c)]      # %g style (3.128e+04 beside 4179)
    made = json.loads((demo / "figures.json").read_text())["made"]
    assert made["date"] in page and made["versions"]["tensdrake"] and "commit" in made
    # every plot's legend beside or below its axes, over no curve
    assert LEGENDS_OVER_AXES == []


def _need_browser():
    if browser.chromium() is None:
        if os.environ.get("TENSDRAKE_REQUIRE_BROWSER") == "1":
            pytest.fail(browser.INSTALL_HINT)
        pytest.skip(browser.INSTALL_HINT)


def _pixels(png):
    return np.asarray(Image.open(png).convert("RGB"), dtype=int)


def test_page_and_replay_are_drawn_in_headless_chromium(demo, tmp_path):
    """Screenshots: the page shows its plots (matplotlib's blue lines), the replay shows the structure
    (coloured struts and cables, not only Meshcat's grey) in the middle of the view, seen whole."""
    _need_browser()
    page = _pixels(browser.screenshot(demo / "index.html", tmp_path / "page.png", 1100, 2400))
    mpl_blue = (np.abs(page[..., 0] - 31) < 30) & (np.abs(page[..., 1] - 119) < 30) & (page[..., 2] > 150)
    assert mpl_blue.sum() > 500, "no plot lines on the page"

    replay = _pixels(browser.screenshot(demo / "replay.html", tmp_path / "replay.png", 1000, 800))
    r, g, b = replay[..., 0], replay[..., 1], replay[..., 2]
    coloured = ~((np.abs(r - g) < 12) & (np.abs(g - b) < 20))      # grey: background and platforms
    coloured[:40] = False                                           # Meshcat's "Open Controls" bar
    assert coloured.sum() > 2000, "no struts or cables drawn in the replay"
    h, w = coloured.shape
    ys, xs = np.nonzero(coloured)
    assert 0.25 * w < xs.mean() < 0.75 * w and 0.2 * h < ys.mean() < 0.8 * h
    assert np.ptp(xs) > 0.15 * w and np.ptp(ys) > 0.25 * h
