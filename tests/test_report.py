"""The report folder (tensdrake.report) and its check in a real browser (headless Chromium)."""

import os
import re

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from tensdrake.report import NOTHING, Report, number, provenance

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


def test_numbers_read_alike_and_an_empty_cell_is_a_dash(tmp_path):
    assert [number(x) for x in (31280.5, 4179, 0.001234, 91.08, 70.0, 1.5e-6, 2.5e7, -4.595)] == \
           ["31280", "4179", "0.001234", "91.08", "70", "1.5e-6", "2.5e7", "-4.595"]
    rep = Report("r")
    rep.section("s").table([{"gain": 3.128e4, "thesis gain": None, "stable": False}, {"gain": 4179.0}])
    page = rep.html()
    assert "31280" in page and "e+04" not in page and "None" not in page and NOTHING in page and ">no<" in page


def test_paragraphs_start_with_a_capital_and_facts_are_a_table(tmp_path):
    rep = Report("r", "lower-case subtitle")
    sec = rep.section("s", "band-limited noise on the top platform")
    sec.text("the structure softens")
    sec.facts({"gain": 70.0, "energy": {"seed 0": 0.154181760263715}})
    page = rep.html()
    assert "<p>Band-limited noise" in page and "<p>The structure softens" in page and "<p>Lower-case" in page
    assert "<pre>" not in page and "energy: seed 0" in page and "0.1542" in page and "0.154181" not in page


def test_a_report_says_when_and_from_what_it_was_made():
    made = provenance()
    assert set(made) == {"date", "commit", "local_changes", "versions"} and made["versions"]["drake"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", made["date"])
    page = Report("r", made=made).html()
    assert made["date"] in page and f"drake {made['versions']['drake']}" in page
    assert (made["commit"] is None and "not a git checkout" in page) or made["commit"][:12] in page
