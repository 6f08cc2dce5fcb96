"""The loop-law registry: a new decentralised law is its maths and one registry entry, and then runs
through the station (``tensdrake simulate``), the tuner (``tensdrake tune``, alone and in the comparison)
and their reports. The law here is Preumont's leaky IFF, C0 = g / (k_s (s + a)): the integrator of IFF
with a leak a = 2 pi f_leak (the stroke no longer drifts on a static force)."""

import json
from dataclasses import dataclass, field

import control
import numpy as np
import pytest

from tensdrake.cli import main
from tensdrake.control import registry, tuning
from tensdrake.diagrams import scenario as scen

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

# ---- the new law: its maths ---------------------------------------------------------------------

def leaky_iff(gains, normalisers, cables, leak_hz):
    """u_i = g_i / (k_i (s + a)) y_i, a = 2 pi leak_hz; at a = 0 the matrices of IFF itself."""
    k = np.asarray(normalisers, float)
    g = np.broadcast_to(np.asarray(gains, float), k.shape)
    n, a = k.size, 2 * np.pi * leak_hz
    return control.ss(-a * np.eye(n), np.diag(g / k), np.eye(n), np.zeros((n, n)),
                      inputs=[f"y_{c}" for c in cables], outputs=[f"u_{c}" for c in cables],
                      states=[f"liff_{c}" for c in cables], name="LIFF")


# ---- ... and its one registry entry: settings, station law, gain search --------------------------

@dataclass
class LeakyIffLoop:
    gains: list[float] = field(default_factory=lambda: [70.0])
    cables: list[int] = field(default_factory=lambda: list(registry.THESIS_IFF_CABLES))
    leak_hz: float = 0.5


class LeakyIFF(tuning.Law):
    name, units, n_params = "liff", "m/s", 1

    def _law(self, p):
        return leaky_iff(p[0], [self.problem.normaliser] * len(self.cables), self.cables, LeakyIffLoop.leak_hz)


LAW = registry.LoopLaw("liff", LeakyIffLoop,
                       lambda cfg, cables: leaky_iff(cfg.gains, cables.specific_stiffness, cables.names, cfg.leak_hz),
                       {"liff": LeakyIFF}, "m/s", "leaky IFF, C0 = g / (k_s (s + a))")


@pytest.fixture
def leaky():
    registry.register(LAW)
    yield LAW
    registry.unregister(LAW.name)


@pytest.fixture(scope="module")
def plant_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("tune") / "pa2.npz"
    assert main(["plant", "manipulator", "--plant", "pa2", "--times", "0.5,1.0", "--out", str(path)]) == 0
    return str(path)


def test_the_maths_is_the_leaky_integrator():
    """The frequency response against g / (k (s + a)) written out, at three frequencies (1e-12)."""
    K = leaky_iff([3.0, 5.0], [2.0, 4.0], ["a", "b"], 0.5)
    for f in (0.1, 1.0, 30.0):
        s = 2j * np.pi * f
        assert np.allclose(np.diag(K(s)), [3.0 / (2.0 * (s + np.pi)), 5.0 / (4.0 * (s + np.pi))], rtol=1e-12)


def test_every_reader_of_the_laws_sees_the_new_one(leaky, tmp_path):
    assert "ctc+liff" in scen.controllers() and "liff" in registry.family_names()
    assert tuning.LAWS["liff"] is LeakyIFF
    assert LeakyIffLoop in registry.config_types()
    # the scenario schema takes it as a tagged choice, both ways
    s = scen.with_controller(scen.load_scenario("thesis"), "ctc+liff")
    assert isinstance(s.loop, LeakyIffLoop) and s.loop.cables == registry.THESIS_IFF_CABLES
    text = scen.save_scenario(s, None)
    assert "loop: !LeakyIffLoop" in text
    (tmp_path / "s.yaml").write_text(text.replace("leak_hz: 0.5", "leak_hz: 2.0"))
    assert scen.load_scenario(str(tmp_path / "s.yaml")).loop == LeakyIffLoop(leak_hz=2.0)


def test_simulate_runs_the_new_law_and_writes_it_in_its_scenario(leaky, tmp_path, capsys):
    """Through the station: a run of ctc+liff completes, its scenario.yaml names the law and reproduces the
    run; at leak 0 the law is IFF's own matrices, so the run equals the ctc+iff run bit for bit."""
    argv = ["simulate", "manipulator", "--preset", "thesis", "--duration", "0.02", "--no-progress", "--json"]
    assert main(argv + ["--controller", "ctc+liff", "--out", str(tmp_path / "a")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["controller"] == "ctc+liff" and d.get("complete", True)
    text = (tmp_path / "a" / "scenario.yaml").read_text()
    assert "loop: !LeakyIffLoop" in text and "leak_hz: 0.5" in text
    (tmp_path / "zero.yaml").write_text(text.replace("leak_hz: 0.5", "leak_hz: 0.0"))
    assert main(argv[:2] + ["--scenario", str(tmp_path / "zero.yaml"), "--duration", "0.02", "--no-progress",
                            "--json", "--out", str(tmp_path / "b")]) == 0
    assert main(argv + ["--controller", "ctc+iff", "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    b, c = np.load(tmp_path / "b" / "timeseries.npz"), np.load(tmp_path / "c" / "timeseries.npz")
    for key in ("q", "tensions", "strokes"):
        assert np.array_equal(b[key], c[key]), key
    a = np.load(tmp_path / "a" / "timeseries.npz")
    assert not np.array_equal(a["strokes"], c["strokes"])      # the leak changes the strokes


def test_tune_tunes_it_alone_and_in_the_comparison(leaky, plant_file, capsys, tmp_path):
    """Through the tuner: its search alone (a stable optimum with the force high-pass, its report, the
    scenario that runs it), and a row of the comparison of every law."""
    out = tmp_path / "tuned.yaml"
    assert main(["tune", "manipulator", "--plant", "pa2", "--plants", plant_file, "--law", "liff", "--with-highpass",
                 "--scenario-out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["law"] == "liff" and d["gain_units"] == "m/s" and d["feasible"]
    assert d["stable_at_all_operating_points"] and d["hinf_closed_dB"] < d["hinf_open_dB"]
    tuned = scen.load_scenario(str(out))
    assert tuned.controller == "ctc+liff" and tuned.loop == LeakyIffLoop(gains=d["gains"])
    assert main(["tune", "manipulator", "--plant", "pa2", "--plants", plant_file, "--compare", "--with-highpass",
                 "--json"]) == 0
    rows = {r["law"]: r for r in json.loads(capsys.readouterr().out)["laws"] if r["search"] != "thesis"}
    assert list(rows) == ["single", "multi", "dvf", "ppf", "central", "siff", "liff"]
    assert rows["liff"]["gains"] == pytest.approx(d["gains"], rel=1e-9)


def test_names_are_checked_when_a_law_registers():
    with pytest.raises(ValueError, match="taken"):
        registry.register(registry.LoopLaw("iff", LeakyIffLoop, leaky_iff, {"x": LeakyIFF}, "m/s", ""))
    with pytest.raises(ValueError, match="must be new"):
        registry.register(registry.LoopLaw("other", LeakyIffLoop, leaky_iff, {"single": LeakyIFF}, "m/s", ""))
    with pytest.raises(ValueError, match="another law's config"):
        registry.register(registry.LoopLaw("other", registry.IffLoop, leaky_iff, {"y": LeakyIFF}, "m/s", ""))
    assert registry.names() == ["iff", "dvf", "ppf", "central", "siff"]


def test_the_flat_loop_settings_of_earlier_files_are_read_with_a_note(tmp_path, capsys):
    """An untagged loop mapping is the earlier flat form: read as the controller's law, with a one-line
    note on the command line."""
    text = scen.save_scenario(scen.load_scenario("thesis"), None).replace("loop: !IffLoop", "loop:")
    text = text.replace("controller: ctc+iff", "controller: ctc+dvf").replace("  normaliser: k_s\n", "").replace(
        "  convention: dissipative\n", "  dvf_bandwidth_hz: 300.0\n")
    (tmp_path / "old.yaml").write_text(text)
    with pytest.warns(FutureWarning, match="read as the dvf law's"):
        s = scen.load_scenario(str(tmp_path / "old.yaml"))
    assert s.loop == registry.DvfLoop(gains=[70.0], cables=registry.THESIS_IFF_CABLES, bandwidth_hz=300.0)
    assert main(["simulate", "manipulator", "--scenario", str(tmp_path / "old.yaml"), "--duration", "0.002",
                 "--no-progress", "--json", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if "flat loop settings" in line]
    assert len(notes) == 1 and notes[0].startswith("tensdrake simulate: note: ")
    assert "loop: !DvfLoop" in (tmp_path / "o" / "scenario.yaml").read_text()


def test_a_controller_and_settings_of_different_laws_are_refused():
    with pytest.raises(ValueError, match="runs the dvf law, but loop holds the iff law's settings"):
        scen.check_scenario(scen.Scenario(controller="ctc+dvf"))


def test_loop_keys_changed_by_name_stay_the_laws_own(recwarn):
    """``with_(loop={...})`` and ``--set loop.KEY=...`` change the scenario's own law's settings (an
    untagged mapping would otherwise be the earlier flat form, every other key at its default)."""
    s = scen.load_scenario("thesis").with_(loop={"cables": [7, 8, 9], "convention": "thesis"})
    s = s.with_(loop={"gains": [120.0]})
    assert s.loop == registry.IffLoop(gains=[120.0], cables=[7, 8, 9], convention="thesis")
    d = scen.with_controller(s, "ctc+dvf").with_(loop={"bandwidth_hz": 300.0})
    assert d.loop == registry.DvfLoop(cables=[7, 8, 9], bandwidth_hz=300.0)
    assert not [w for w in recwarn if "flat loop settings" in str(w.message)]
