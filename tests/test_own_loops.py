"""Loops, plants and disturbances that follow the structure (structures not in the catalog, tests/data):
the loops default to the structure's piezo cables, the disturbance is sized and timed from the command
line and acts on a named body where there is no platform, the plants take their bodies from the
structure, tune takes its operating points from a scenario's motion and its noise level from the
scenario."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.cli import main
from tensdrake.diagrams.equilibrium import settle
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.diagrams.vibration_plants import plant_bodies
from tensdrake.io import save_yaml

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

DATA = Path(__file__).parent / "data"
PRISM3, PLATED = DATA / "prism3.yaml", DATA / "prism4_plated.yaml"


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    folder = tmp_path_factory.mktemp("settled")
    out = {}
    for p in (PRISM3, PLATED):
        out[p.stem] = folder / p.name
        save_yaml(settle(catalog.load(str(p))).model, out[p.stem])
    return out


def test_iff_on_the_structures_own_piezo_cables_with_a_pulse_sized_for_it(settled, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["simulate", str(settled["prism4_plated"]), "--controller", "iff", "--gain", "46", "--disturbance",
                 "pulse", "--pulse-amplitude", "10", "--pulse-start", "0.05", "--pulse-duration", "0.02",
                 "--pulse-direction", "0,1,0", "--duration", "0.2", "--no-progress", "--out", str(out)]) == 0
    assert "warning" not in capsys.readouterr().err
    d = json.loads((out / "summary.json").read_text())
    assert d["bilateral"] is False and d["min_tension_N"] > 0 and d["stroke_saturations"] == 0
    assert d["iff_energy_J"] > 0
    ts = np.load(out / "timeseries.npz")
    assert list(ts["sensed_tensions.names"]) == ["C1", "C2", "C3", "C4"]       # the piezo verticals
    w = ts["top_wrench"]
    t = ts["t"]
    on, off = (t > 0.051) & (t < 0.069), (t < 0.049) | (t > 0.071)    # (played on the plant's step grid)
    assert np.allclose(w[on][:, 1], 10.0) and np.allclose(w[on][:, [0, 2, 3, 4, 5]], 0.0)
    assert np.allclose(w[off], 0.0, atol=1e-12)                       # as set, nowhere else


def test_a_disturbance_outside_the_run_is_said(settled, tmp_path, capsys):
    assert main(["simulate", str(settled["prism4_plated"]), "--disturbance", "pulse", "--duration", "0.1",
                 "--no-progress", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert "the force pulse starts at 0.5 s, after the run ends (0.1 s): the run has no pulse" in err
    assert main(["simulate", str(settled["prism4_plated"]), "--pulse-amplitude", "5", "--duration", "0.1",
                 "--no-progress", "--out", str(tmp_path / "p")]) == 2
    assert "this run has no pulse" in capsys.readouterr().err


def test_a_scenarios_own_pulse_is_reported_as_a_disturbance(settled, tmp_path, capsys):
    """A pulse written in the scenario file (no disturbance name): the run says it has one ('none' before)."""
    f = tmp_path / "own.yaml"
    f.write_text(f"structure: {settled['prism4_plated']}\nbilateral: false\nduration: 0.05\n"
                 "top_wrench: {pulse: {amplitude: 10.0, start: 0.01, duration: 0.01, direction: [1.0, 0.0, 0.0]}}\n")
    assert main(["simulate", str(settled["prism4_plated"]), "--scenario", str(f), "--no-progress",
                 "--out", str(tmp_path / "o")]) == 0
    assert "(none, disturbance custom)" in capsys.readouterr().out
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["disturbance"] == "custom"


def test_a_scenario_file_without_loop_cables_loops_on_the_structures_piezo_cables(settled, tmp_path, capsys):
    """loop: !IffLoop {gains: [...]} and no cables: the plated prism's four piezo verticals (the thesis's
    cables 7-12 before, 'cable 7 ... is not a piezo cable'); cables given are kept."""
    f = tmp_path / "own.yaml"
    f.write_text(f"structure: {settled['prism4_plated']}\nbilateral: false\nduration: 0.03\ncontroller: iff\n"
                 "loop: !IffLoop {gains: [46.2]}\nsensor: {start: settled}\n")
    assert main(["simulate", str(settled["prism4_plated"]), "--scenario", str(f), "--no-progress",
                 "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    ts = np.load(tmp_path / "o" / "timeseries.npz")
    assert list(ts["sensed_tensions.names"]) == ["C1", "C2", "C3", "C4"]
    f.write_text(f.read_text().replace("gains: [46.2]", "gains: [46.2], cables: [1, 2]"))
    assert load_scenario(str(f)).loop.cables == [1, 2]
    assert load_scenario("thesis").loop.cables == [7, 8, 9, 10, 11, 12]


def test_a_structure_without_platforms_is_disturbed_at_a_named_body(settled, tmp_path, capsys):
    assert main(["simulate", str(settled["prism3"]), "--disturbance", "pulse", "--duration", "0.1", "--no-progress",
                 "--out", str(tmp_path / "x")]) == 2
    assert "disturbed_body: one of S1, S2, S3" in capsys.readouterr().err
    f = tmp_path / "s.yaml"
    f.write_text(f"structure: {settled['prism3']}\nbilateral: false\nduration: 0.15\ncontroller: iff\n"
                 "disturbed_body: S1\nplant: {time_step: 2.0e-4}\nloop: !IffLoop {cables: [7, 8, 9], gains: [40.0]}\n"
                 "sensor: {start: settled}\n")
    assert main(["simulate", str(settled["prism3"]), "--scenario", str(f), "--disturbance", "pulse", "--pulse-amplitude",
                 "5", "--pulse-start", "0.02", "--pulse-duration", "0.01", "--no-progress", "--out", str(tmp_path / "y")]) == 0
    ts = np.load(tmp_path / "y" / "timeseries.npz")
    assert list(ts["body_velocity.names"])[:3] == ["S1.vx", "S1.vy", "S1.vz"]
    assert np.abs(ts["body_velocity"][:, :3]).max() > 1e-4           # the pulse moved it


def test_plants_take_their_bodies_from_the_structure():
    assert plant_bodies(catalog.load("manipulator")) == ("upper", "lower")
    assert plant_bodies(catalog.load("manipulator-3")) == ("top", "base")
    with pytest.raises(Exception, match="no platform on a free joint"):
        plant_bodies(catalog.load(str(PRISM3)))
    assert plant_bodies(catalog.load(str(PRISM3)), "S1") == ("S1", None)


def test_tune_on_a_strut_of_the_prism_and_with_the_scenarios_noise(settled, tmp_path, capsys):
    """The RMS stroke is linear in the noise's rms (a Lyapunov covariance): the scenario's noise at 1/1000 of
    Table 19's power gives 1/sqrt(1000) of its stroke, the same gains."""
    base = ["tune", str(settled["prism4_plated"]), "--hold", "model", "--plant", "pa2", "--json"]
    assert main(base) == 0
    thesis = json.loads(capsys.readouterr().out)
    f = tmp_path / "noise.yaml"
    f.write_text(f"structure: {settled['prism4_plated']}\ndisturbance: custom\n"
                 "top_wrench: {noise: {power: [2.0e-5, 2.0e-5, 2.0e-5, 2.0e-5, 2.0e-5, 2.0e-5], sample_time: 1.6e-5}}\n")
    assert main(base + ["--scenario", str(f)]) == 0
    mine = json.loads(capsys.readouterr().out)
    assert mine["gains"] == pytest.approx(thesis["gains"], rel=1e-6) and "noise" in mine
    assert mine["rms_stroke_um"] == pytest.approx(thesis["rms_stroke_um"] / np.sqrt(1000.0), rel=1e-6)
    assert main(["tune", str(settled["prism3"]), "--hold", "model", "--plant", "pa2", "--body", "S1", "--json"]) == 0
    p3 = json.loads(capsys.readouterr().out)
    assert p3["stable_at_all_operating_points"] and p3["hinf_closed_dB"] < p3["hinf_open_dB"] - 20


def test_multi_gain_and_robustness_on_four_loops(settled, capsys):
    """One gain per loop on the plated prism's four verticals, and the single law on the structure with the
    cables' stiffness and the masses +-20 % (each at its own equilibrium: a prestressed structure keeps its
    tensions, heavier bodies sag)."""
    base = ["tune", str(settled["prism4_plated"]), "--hold", "model", "--plant", "pa2", "--json"]
    assert main(base + ["--law", "multi"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["gains"]) == 4 and d["stable_at_all_operating_points"]
    assert main(base + ["--robustness"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [r["case"] for r in d["robustness"]] == ["cable stiffness x0.8", "cable stiffness x1.2", "masses x0.8",
                                                    "masses x1.2"]
    assert all(r["stable_at_all_operating_points"] for r in d["robustness"])
    assert main(base[:-1] + ["--robustness"]) == 0              # and said in the text (it was not)
    text = capsys.readouterr().out
    assert all(f"{r['case']}: stable, {r['hinf_closed_dB']:.2f} dB" in text for r in d["robustness"])
    # a heavier structure moves less under the same wrench: the closed-loop norm falls with the masses
    h = [r["hinf_closed_dB"] for r in d["robustness"]]
    assert h[3] < d["hinf_closed_dB"] < h[2]


def test_tune_on_an_unsettled_structure_says_settle_it_first(capsys):
    """The plated prism as written (not at its equilibrium): the held pose is refused in the words and with
    the tolerance placement uses, and the way on is named ('hold = statics' and 'check its rest lengths'
    for --hold model before)."""
    assert main(["tune", str(PLATED), "--hold", "model", "--plant", "pa2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "its rest lengths do not hold the operating point at rest" in err[0]
    assert "above the 9.81e-06" in err[0] and "settle it first: `tensdrake settle" in err[0]


def test_the_rms_stroke_is_read_against_the_structures_own_piezo_range(settled, tmp_path, capsys):
    """Stacks of +-30 um on the plated prism: the RMS stroke is set beside their range (the thesis's +-60 um
    was printed for every structure)."""

    model = catalog.load(str(settled["prism4_plated"]))
    short = tuple(replace(c, piezo=replace(c.piezo, stroke_min=-30e-6, stroke_max=30e-6)) if c.piezo else c
                  for c in model.cables)
    f = tmp_path / "short.yaml"
    save_yaml(replace(model, cables=short), f)
    assert main(["tune", str(f), "--hold", "model", "--plant", "pa2"]) == 0
    assert "the piezo's range is +-30 um" in capsys.readouterr().out


def test_compare_on_four_loops_has_no_thesis_columns(settled, capsys):
    """Every law side by side on the plated prism's four loops (it compared with the thesis's six gains and
    crashed), and no thesis figures beside a structure that is not the thesis's."""
    base = ["tune", str(settled["prism4_plated"]), "--hold", "model", "--plant", "pa2"]
    assert main(base + ["--compare", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    laws = {(r["law"], r["search"]): r for r in d["laws"]}
    assert len(laws[("multi", "nelder-mead")]["gains"]) == 4 and len(laws[("central", "lq")]["gains"]) == 16
    assert all(r["stable_at_all_operating_points"] for r in d["laws"] if r["feasible"])
    assert not d.get("thesis_attenuation_dB")
    assert main(base) == 0
    assert "thesis" not in capsys.readouterr().out.lower()


def test_loops_on_chosen_cables_under_noise_sized_and_timed_for_the_structure(settled, tmp_path, capsys):
    """simulate and tune --loop-cables on the prism's top ring (stacks moved there), the noise's rms and
    start from the command line: the loops sense those cables, the noise starts when asked with the power
    asked (rms^2 x its sample time; the plant sees it averaged over its step, std = rms sqrt(sample time /
    step), within 15 % over 1 s of samples), and tune tunes three loops on the same cables."""
    out = tmp_path / "o"
    assert main(["simulate", str(settled["prism3"]), "--controller", "iff", "--gain", "40", "--loop-cables", "4,5,6",
                 "--set", "disturbed_body=S1", "--disturbance", "noise-top", "--noise-rms", "0.1",
                 "--noise-start", "0.05", "--duration", "0.3", "--no-progress", "--out", str(out)]) == 0
    capsys.readouterr()
    d = json.loads((out / "summary.json").read_text())
    ts = np.load(out / "timeseries.npz")
    assert list(ts["sensed_tensions.names"]) == ["C4", "C5", "C6"] and d["min_tension_N"] > 0
    t, w = ts["t"], ts["top_wrench"]
    assert np.all(w[t < 0.049] == 0.0) and np.all(w[t > 0.051].std(axis=0) > 0)
    sample, step = 1.6e-5, d["time_step_s"]
    expected = 0.1 * np.sqrt(sample / step)
    assert w[t > 0.051].std(axis=0) == pytest.approx(np.full(6, expected), rel=0.15)
    assert main(["tune", str(settled["prism3"]), "--hold", "model", "--plant", "pa2", "--body", "S1",
                 "--loop-cables", "4,5,6", "--law", "multi", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["active_cables"] == ["C4", "C5", "C6"] and len(r["gains"]) == 3 and r["stable_at_all_operating_points"]
