"""experiment attenuation on a scenario file of a structure not in the catalog: its closed loop against
the same without its loop law, the disturbance its own (sized for it), the performance output its
disturbed body; an axis the disturbance does not excite is "not excited", not -2.75e8 %."""

import json
from pathlib import Path

import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.cli import main
from tensdrake.diagrams.equilibrium import settle
from tensdrake.diagrams.experiments import attenuation as at
from tensdrake.io import save_yaml
from tensdrake.sweep import SerialExecutor

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

DATA = Path(__file__).parent / "data"


def test_an_axis_the_disturbance_does_not_excite_has_no_number():
    t = np.linspace(0.0, 1.0, 1001)
    x = np.sin(40 * t)
    open_dev = np.c_[x, 1e-4 * x, 0 * x]           # y: power 1e-8 of x's (below the 1e-4 floor), z: none
    closed_dev = np.c_[0.5 * x, 1e-3 * x, 0 * x]
    att = at.relative_power_attenuation(open_dev, closed_dev, t)
    assert att[0] == pytest.approx(75.0) and np.isnan(att[1]) and np.isnan(att[2])
    just = at.relative_power_attenuation(np.c_[x, 0.02 * x], np.c_[x, 0.01 * x], t)   # 4e-4 of x's: excited
    assert just[1] == pytest.approx(75.0)


@pytest.fixture(scope="module")
def plated_scenario(tmp_path_factory):
    folder = tmp_path_factory.mktemp("att")
    save_yaml(settle(catalog.load(str(DATA / "prism4_plated.yaml"))).model, folder / "plated.yaml")
    f = folder / "plated_iff.yaml"
    f.write_text("structure: plated.yaml\nbilateral: false\nduration: 0.2\ncontroller: iff\n"
                 "plant: {time_step: 2.0e-4}\nloop: !IffLoop {cables: [1, 2, 3, 4], gains: [46.2]}\n"
                 "sensor: {start: settled}\n"
                 "top_wrench: {pulse: {amplitude: 10.0, start: 0.03, duration: 0.02, direction: [1.0, 0.0, 0.0]}}\n")
    return f


def test_attenuation_of_the_plated_prisms_own_pulse(plated_scenario):
    r = at.experiment("scenario", str(plated_scenario), executor=SerialExecutor(), progress=False)
    assert [c.controller for c in (x["case"] for x in r["runs"])] == ["none", "iff", "none", "iff"]
    assert r["valid"] and r["thesis_percent"] is None and r["window_from_s"] == pytest.approx(0.05)
    x = r["attenuation_percent"]["x"]
    assert x["u"] > 30 and x["u_dot"] > 30            # IFF on the verticals damps the plate's sway
    assert r["attenuation_percent"]["y"]["u"] is None  # a pulse along x: y not excited
    assert all(e > 0 for e in r["iff_energy_J"])
    assert any("not excited" in w for w in r["warnings"])


def test_cli_attenuation_takes_a_scenario_file(plated_scenario, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["experiment", "attenuation", "--scenario", str(plated_scenario), "--workers", "1", "--json",
                 "--out", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["disturbance"] == "scenario" and d["attenuation_percent"]["x"]["u"] > 30
    assert (out / "attenuation.json").exists() and (out / "cable_forces_scenario_plated_iff.png").exists()
    assert main(["experiment", "attenuation", "--out", str(tmp_path / "p")]) == 2
    assert "--disturbance: noise or pulse" in capsys.readouterr().err


def test_attenuation_of_the_template_prism_pulsed_on_a_strut(tmp_path, capsys):
    """The template prism has no platform: its scenario names the strut the pulse acts on, whose pose is
    the performance output. The pulse rings the prestress-held mechanism mode (12.1 Hz, damping 4e-5),
    which the piezo verticals barely reach: the tuned loop's 36 dB at that peak is a closed-loop damping of
    only ~0.003 (tune says so), and the station's attenuation is the small positive figure that damping
    predicts for a free decay over the window, 1 - (1 - exp(-2 zeta w L)) / (2 zeta w L) (the force
    high-pass and the loop's delay only lower it), with energy taken out and no warning of energy put in."""
    save_yaml(settle(catalog.load(str(DATA / "prism3.yaml"))).model, tmp_path / "prism3.yaml")
    assert main(["tune", str(tmp_path / "prism3.yaml"), "--hold", "model", "--plant", "pa2", "--body", "S1",
                 "--json"]) == 0
    tuned = json.loads(capsys.readouterr().out)
    mode1 = tuned["per_operating_point"][0]["lowest_modes"][0]
    assert mode1["open_Hz"] == pytest.approx(12.1, abs=0.1) and mode1["open_damping"] < 1e-4
    zeta, w = mode1["closed_damping"], 2 * np.pi * mode1["closed_Hz"]
    assert 1e-3 < zeta < 1e-2
    f = tmp_path / "prism3_iff.yaml"
    f.write_text("structure: prism3.yaml\nbilateral: false\nduration: 0.2\ncontroller: iff\ndisturbed_body: S1\n"
                 f"plant: {{time_step: 2.0e-4}}\nloop: !IffLoop {{gains: [{tuned['gains'][0]:.4f}]}}\n"
                 "sensor: {start: settled}\n"
                 "top_wrench: {pulse: {amplitude: 0.5, start: 0.03, duration: 0.01, direction: [1.0, 0.0, 0.0]}}\n")
    r = at.experiment("scenario", str(f), executor=SerialExecutor(), progress=False)
    assert r["valid"] and r["thesis_percent"] is None
    x = 2 * zeta * w * (0.2 - r["window_from_s"])
    predicted = 100 * (1 - (1 - np.exp(-x)) / x)
    assert 0 < r["attenuation_percent"]["x"]["u"] <= predicted
    assert all(e > 0 for e in r["iff_energy_J"]) and not any("put energy into" in w for w in r["warnings"])
