"""Writing a structure: the shipped template and `export`, the schema reference generated from the model,
`settle` (a hand-written structure moved to its static equilibrium), `statics` on the settled pose, the
cables no motion lengthens (flagged, left out of placement), `formfind` for a user's connectivity and the
generators' piezo cables and 4-strut stages. On structures not in the catalog (tests/data)."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tensdrake import catalog, schema, statics
from tensdrake.cli import main
from tensdrake.diagrams.equilibrium import settle, solve_equilibrium
from tensdrake.formfinding import form_find, prism_equilibrium, prism_positions
from tensdrake.io import parse_yaml
from tensdrake.kinematics import Kinematics
from tensdrake.model import Tensegrity

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

DATA = Path(__file__).parent / "data"
PRISM3, PLATED = DATA / "prism3.yaml", DATA / "prism4_plated.yaml"


def test_the_test_prism_is_the_shipped_template(capsys):
    assert PRISM3.read_text() == schema.template_text()
    assert main(["export", "template"]) == 0
    assert capsys.readouterr().out == schema.template_text()


def test_export_round_trips_a_catalog_structure(tmp_path, capsys):
    for name in ("manipulator", "tower-2:struts=4,piezo=vertical"):
        assert main(["export", name]) == 0
        back = Tensegrity.from_dict(parse_yaml(capsys.readouterr().out))
        assert back.to_dict() == catalog.load(name).to_dict()
    assert main(["export", "manipulator-prestressed", "--out", str(tmp_path / "m.yaml")]) == 0
    assert catalog.load(str(tmp_path / "m.yaml")).to_dict() == catalog.load("manipulator-prestressed").to_dict()


def test_the_schema_reference_is_current_and_complete():
    """Every field of every element is in the reference with a meaning; docs/structure_schema.md is what
    `python -m tensdrake.schema --update` writes."""
    for name, _, _ in schema.ELEMENTS:
        rows = schema.fields_of(name)
        assert rows and all(r["meaning"] for r in rows), [r["key"] for r in rows if not r["meaning"]]
    assert schema.DOC.read_text() == schema.markdown() + "\n"
    cable = {r["key"]: r for r in schema.fields_of("Cable")}
    assert (cable["specific_stiffness"]["unit"], cable["specific_damping"]["default"]) == ("N", "0")
    assert cable["actuation"]["default"] == "`passive`" and cable["nodes"]["default"] == "required"


@pytest.fixture(scope="module")
def settled():
    return {p.stem: settle(catalog.load(str(p))) for p in (PRISM3, PLATED)}


def test_settle_finds_the_equilibrium_the_first_order_sag_predicts(settled):
    """The settled pose is where the nonlinear static solve stops; the sag agrees with the first-order
    estimate m K^-1 m^T Q of the prestress-stiffened mechanism (statics.unheld_explanation) within 15 %
    (the estimate is linear in a sag that changes the geometry)."""
    for stem, s in settled.items():
        model = catalog.load(str(DATA / f"{stem}.yaml"))
        estimate = statics.unheld_explanation(model)["sag_estimate_m"]
        assert 0.2e-3 < s.displacement < 10e-3 and s.displacement == pytest.approx(estimate, rel=0.15)
        again = solve_equilibrium(s.model)       # from the settled file: it stays where it is
        moved = Kinematics(s.model).node_positions(again.q) - s.model.positions()
        assert np.abs(moved).max() < 1e-9 and s.slack_cables == []


def test_cli_settle_then_statics_holds_the_settled_pose(tmp_path, capsys):
    out = tmp_path / "settled.yaml"
    assert main(["settle", str(PRISM3), "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["relative_residual"] <= d["tolerance"] == 1e-9
    assert main(["statics", str(out), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st["held"] and st["feasible"] and st["unheld"] is None and st["mechanisms"] == 0
    assert main(["statics", str(PRISM3), "--pose", "settled", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["held"] and again["settled_displacement_m"] == pytest.approx(d["displacement_m"], rel=1e-9)


def test_modes_of_the_settled_prism_agree_with_the_nodal_fem(tmp_path, capsys):
    """The settled prism's modes by Drake's linearisation (rigid struts on ball joints) and by the nodal FEM
    (a second formulation: elastic bars, consistent masses): the cable modes agree within 0.1 % (strut
    spin and axial stiffness are what differ); the prestress-held mechanism mode is the multibody's lowest,
    lower in it because its struts' compression softens it (the FEM, as the thesis's, leaves that out)."""
    out = tmp_path / "settled.yaml"
    assert main(["settle", str(PRISM3), "--out", str(out)]) == 0
    capsys.readouterr()
    f = {}
    for model in ("multibody", "fem"):
        assert main(["modes", str(out), "--model", model, "--json"]) == 0
        f[model] = json.loads(capsys.readouterr().out)["frequencies_Hz"]
    assert len(f["multibody"]) == 6 and f["multibody"][1:6] == pytest.approx(f["fem"][1:6], rel=1e-3)
    assert 5.0 < f["multibody"][0] < f["fem"][0] < f["fem"][1] / 10


def test_statics_explains_why_a_prestress_held_prism_is_not_feasible_and_flags_ground_cables(capsys):
    assert main(["statics", str(PRISM3), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert not d["held"] and d["unheld"]["prestress_stable"] and d["unheld"]["mechanisms"] == 1
    assert d["ground_cables"] == {"1": "both ends fixed to the ground", "2": "both ends fixed to the ground",
                                  "3": "both ends fixed to the ground"}
    # the independent truth: those cables' rows of the length Jacobian vanish (no motion lengthens them)
    kin = Kinematics(catalog.load(str(PRISM3)))
    J = kin.cable_jacobian(kin.q0)
    assert np.abs(J[:3]).max() == 0.0 and np.linalg.norm(J[3:], axis=1).min() > 0.1
    assert main(["statics", str(PRISM3)]) == 0
    text = capsys.readouterr().out
    assert "what was solved" in text and "tensdrake settle" in text and "cables C1, C2, C3: both ends fixed" in text


def test_placement_leaves_fixed_cables_out_and_asks_for_a_settled_structure(tmp_path, capsys):
    assert main(["place", str(PRISM3), "--criterion", "degc", "--n", "all", "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert [r["n"] for r in records] == list(range(1, 7))        # 9 cables, 3 of them fixed
    assert all(not {"C1", "C2", "C3"} & set(r["cables"]) for r in records)
    assert all(set(r["cable_numbers"]) <= set(range(4, 10)) for r in records)
    assert main(["place", str(PLATED), "--criterion", "degc", "--n", "4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "above the 1e-06" in err[0] and "tensdrake settle" in err[0]


def test_tower_without_piezo_cables_is_placed_after_settling_not_aborted(tmp_path, capsys):
    """tower-3 has no piezo cable (the linearisation's stroke inputs are empty) and is not an equilibrium
    as generated: one line, then placement on the settled tower."""
    assert main(["place", "tower-3", "--criterion", "degc", "--n", "3"]) == 2
    assert "settle it first" in capsys.readouterr().err
    out = tmp_path / "t3.yaml"
    assert main(["settle", "tower-3", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["place", str(out), "--criterion", "degc", "--n", "3", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert len(r["cables"]) == 3 and r["proven_optimal"]


def test_formfind_recovers_the_regular_prism_from_a_distorted_one(tmp_path, capsys):
    """The force densities of the prism's self-stress (strut -1, rings 1/sqrt(3), verticals 1) on a top
    ring distorted by up to 20 mm (no net shift: a shift is a free direction of those densities, kept)
    give back the regular prism of tensdrake.formfinding.prism_positions to the file's 6 digits."""
    m = catalog.load(str(PRISM3))
    eq = prism_equilibrium(3)
    x = m.positions()
    x[3:] += np.array([[0.02, -0.01, 0.01], [-0.01, 0.02, -0.005], [-0.01, -0.01, -0.005]])
    bent = replace(m, nodes=tuple(replace(n, position=tuple(p)) for n, p in zip(m.nodes, x)),
                   cables=tuple(replace(c, prestress=None, rest_length=None) for c in m.cables))
    q = {"strut": -1.0, "top": eq.force_densities["top"], "ground": eq.force_densities["bottom"],
         "vertical": eq.force_densities["vertical"]}
    r = form_find(bent, q, prestress=100.0)
    assert np.abs(r.model.positions() - prism_positions(3, eq.twist, 0.25, 0.4)).max() < 1e-6
    assert r.forces["S1"] == pytest.approx(-100.0) and r.forces["C7"] == pytest.approx(67.041, abs=1e-3)
    assert main(["formfind", str(PLATED), "--out", str(tmp_path / "x.yaml")]) == 2
    assert "pin-jointed" in capsys.readouterr().err


def test_generators_take_piezo_cables_and_four_strut_stages():
    m = catalog.load("tower-2:struts=4,piezo=vertical 1")
    assert len(m.struts) == 8 and [c.name for c in m.cables if c.actuation == "piezo"] == ["C1", "C3", "C5", "C7"]
    assert {c.group for c in m.cables if c.piezo} == {"vertical 1"}
    m = catalog.load("manipulator-3:piezo=1-3+C7")
    assert [c.name for c in m.cables if c.piezo] == ["C1", "C2", "C3", "C7"]
    with pytest.raises(Exception, match="names no cable"):
        catalog.load("tower-2:piezo=spokes")
