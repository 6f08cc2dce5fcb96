"""Scenario mechanics as Drake's LoadScenario has them: a file, then a YAML string over it; several
scenarios in one file sharing keys through YAML anchors; every key of Drake's MultibodyPlantConfig
applied to the station's plant."""

import pytest
from pydrake.geometry import HydroelasticContactRepresentation
from pydrake.multibody.plant import ContactModel, DiscreteContactApproximation, MultibodyPlantConfig

from tensdrake.control.registry import DvfLoop, IffLoop
from tensdrake.diagrams.scenario import Scenario, ScenarioError, load_scenario, save_scenario
from tensdrake.diagrams.station import build_station

TWO = """\
thesis: &thesis
  structure: manipulator
  controller: ctc+iff
  duration: 0.5
  loop: !IffLoop
    gains: [70.0]
    cables: [7, 8, 9, 10, 11, 12]
  piezo:
    half_range: 6.0e-5
unlimited:
  <<: *thesis
  piezo:
    half_range: 0.0
  note: the same without the stroke limit
"""


def test_data_over_a_file_changes_only_its_keys(tmp_path):
    base = load_scenario("thesis")
    s = load_scenario("thesis", data="duration: 0.6\nloop: {gains: [120.0]}\nctc: {kp: 500.0}")
    assert s.duration == 0.6 and s.ctc.kp == 500.0 and s.ctc.cables == base.ctc.cables
    assert s.loop == IffLoop(gains=[120.0], cables=base.loop.cables)          # the law kept, its other keys too
    assert s.sensor == base.sensor and s.controller == base.controller
    d = load_scenario("thesis", data="controller: ctc+dvf\nloop: !DvfLoop {gains: [2000.0]}")
    assert d.loop == DvfLoop(gains=[2000.0])
    # data alone, over the defaults
    assert load_scenario(data="duration: 0.25").duration == 0.25 == load_scenario(data="duration: 0.25",
                                                                                   defaults=Scenario()).duration
    with pytest.raises(ScenarioError, match="'no_such_key' is no setting"):
        load_scenario("thesis", data="no_such_key: 1")


def test_several_scenarios_in_one_file_share_keys_by_anchors(tmp_path):
    f = tmp_path / "two.yaml"
    f.write_text(TWO)
    a, b = load_scenario(str(f), name="thesis"), load_scenario(f"{f}:unlimited")
    assert a.piezo.half_range == 6e-5 and b.piezo.half_range == 0.0
    assert a.loop == b.loop == IffLoop() and a.duration == b.duration == 0.5 and b.note.startswith("the same")
    with pytest.raises(ScenarioError, match="holds no scenario named 'other' \\(it holds thesis, unlimited\\)"):
        load_scenario(str(f), name="other")
    # a whole run's scenario.yaml still loads without a name
    g = tmp_path / "one.yaml"
    save_scenario(a, g)
    assert save_scenario(load_scenario(str(g)), None) == save_scenario(a, None)


def test_every_key_of_the_plant_config_reaches_the_plant():
    cfg = MultibodyPlantConfig(time_step=2e-4, use_sampled_output_ports=False, penetration_allowance=2e-3,
                               stiction_tolerance=3e-4, contact_model="point", discrete_contact_approximation="sap",
                               sap_near_rigid_threshold=0.5, contact_surface_representation="triangle",
                               adjacent_bodies_collision_filters=False)
    plant = build_station(Scenario(duration=0.01, plant=cfg)).plant
    assert plant.time_step() == 2e-4
    assert plant.get_contact_model() == ContactModel.kPoint
    assert plant.get_discrete_contact_approximation() == DiscreteContactApproximation.kSap
    assert plant.get_sap_near_rigid_threshold() == 0.5
    assert plant.get_contact_surface_representation() == HydroelasticContactRepresentation.kTriangle
    assert plant.get_adjacent_bodies_collision_filters() is False
    # (penetration_allowance and stiction_tolerance act on point contact, which no structure here has;
    # pydrake 1.58 has no getter for them: ApplyMultibodyPlantConfig sets them with the others)


@pytest.mark.parametrize("key, value, says", [
    ("contact_model", "magic", "plant.contact_model 'magic': use one of 'point'"),
    ("discrete_contact_approximation", "fast", "plant.discrete_contact_approximation 'fast'"),
    ("penetration_allowance", 0.0, "plant.penetration_allowance (m) must be positive"),
])
def test_a_bad_plant_key_is_one_line(key, value, says):
    cfg = MultibodyPlantConfig(time_step=1e-4)
    setattr(cfg, key, value)
    with pytest.raises(ScenarioError, match=says.replace("(", "\\(").replace(")", "\\)")):
        build_station(Scenario(duration=0.01, plant=cfg))
