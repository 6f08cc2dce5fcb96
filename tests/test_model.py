"""Every validation rule of tensdrake.model, each with one bad input, plus YAML round trips."""

import numpy as np
import pytest
import yaml

from tensdrake import catalog
from tensdrake.cable_law import rest_length_for_tension
from tensdrake.io import dump_yaml, load_yaml, save_yaml
from tensdrake.model import ModelError, Tensegrity


def base_dict():
    """A small valid structure (one strut on a ball joint, two cables to ground nodes), as plain data."""
    return {
        "name": "toy",
        "nodes": [{"name": "a", "position": [0, 0, 0]}, {"name": "b", "position": [0, 0, 1]},
                  {"name": "g1", "position": [1, 0, 0]}, {"name": "g2", "position": [-1, 0, 0]}],
        "struts": [{"name": "S1", "nodes": ["a", "b"], "diameter": 0.01, "density": 2700.0}],
        "cables": [{"name": "C1", "nodes": ["b", "g1"], "specific_stiffness": 1e3, "rest_length": 1.3},
                   {"name": "C2", "nodes": ["b", "g2"], "specific_stiffness": 1e3, "rest_length": 1.3}],
        "joints": [{"name": "J1", "kind": "ball", "child": "S1", "node": "a"}],
    }


def load(d):
    return Tensegrity.from_dict(d, source="toy.yaml")


def test_base_is_valid():
    m = load(base_dict())
    assert m.counts() == {"nodes": 4, "struts": 1, "cables": 2, "platforms": 0, "joints": 1, "dof": 3, "coordinates": 3}


def mutate(path, value):
    d = base_dict()
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return d


BAD = [
    # (what, mutated data, words the message must contain)
    ("unknown node in a cable", mutate(["cables", 0, "nodes"], ["b", "zz"]), ["cable 'C1'", "unknown node 'zz'"]),
    ("unknown node in a strut", mutate(["struts", 0, "nodes"], ["a", "q"]), ["strut 'S1'", "unknown node 'q'"]),
    ("unknown joint node", mutate(["joints", 0, "node"], "nope"), ["joint 'J1'", "unknown node 'nope'"]),
    ("duplicate node", mutate(["nodes", 1, "name"], "a"), ["node 'a'", "duplicate"]),
    ("duplicate cable (same nodes)", mutate(["cables", 1, "nodes"], ["g1", "b"]), ["cable 'C2'", "duplicates"]),
    ("duplicate element name", mutate(["cables", 1, "name"], "C1"), ["cable 'C1'", "duplicate element name"]),
    ("zero-length cable", mutate(["nodes", 2, "position"], [0, 0, 1]), ["cable 'C1'", "zero length"]),
    ("element joining a node to itself", mutate(["cables", 0, "nodes"], ["b", "b"]), ["cable 'C1'", "itself"]),
    ("cable joining the two ends of a strut", mutate(["cables", 0, "nodes"], ["a", "b"]),
     ["cable 'C1'", "two ends of strut 'S1'"]),
    ("non-positive stiffness", mutate(["cables", 0, "specific_stiffness"], 0.0), ["cable 'C1'", "stiffness", "positive"]),
    ("negative stiffness", mutate(["cables", 1, "specific_stiffness"], -5.0), ["cable 'C2'", "positive"]),
    ("non-positive strut mass", mutate(["struts", 0, "mass"], 0.0), ["strut 'S1'", "mass", "positive"]),
    ("non-positive density", mutate(["struts", 0, "density"], -1.0), ["strut 'S1'", "density", "positive"]),
    ("NaN coordinate", mutate(["nodes", 0, "position"], [float("nan"), 0, 0]), ["node 'a'", "finite"]),
    ("inf stiffness", mutate(["cables", 0, "specific_stiffness"], float("inf")), ["cable 'C1'", "finite"]),
    ("NaN rest length", mutate(["cables", 0, "rest_length"], float("nan")), ["cable 'C1'", "finite"]),
    ("strut with no support path", mutate(["joints"], []), ["strut 'S1'", "no support path"]),
    ("inconsistent strut length", mutate(["struts", 0, "length"], 1.2), ["strut 'S1'", "does not match", "1.2"]),
    ("negative damping", mutate(["cables", 0, "specific_damping"], -1.0), ["cable 'C1'", "damping"]),
    ("non-positive rest length", mutate(["cables", 0, "rest_length"], 0.0), ["cable 'C1'", "rest length"]),
    ("unknown actuation", mutate(["cables", 0, "actuation"], "winch"), ["cable 'C1'", "actuation"]),
    ("piezo without data", mutate(["cables", 0, "actuation"], "piezo"), ["cable 'C1'", "piezo"]),
    ("unknown joint kind", mutate(["joints", 0, "kind"], "hinge"), ["joint 'J1'", "kind"]),
    ("joint node not on the strut", mutate(["joints", 0, "node"], "g1"), ["joint 'J1'", "not an end of strut"]),
    ("unknown field", mutate(["cables", 0, "stiffnes"], 1.0), ["cable #1", "unknown field", "stiffnes"]),
    ("missing field", {k: v for k, v in base_dict().items() if k != "cables"}, ["missing top-level key 'cables'"]),
]


@pytest.mark.parametrize("what,data,words", BAD, ids=[b[0] for b in BAD])
def test_rule_rejects_bad_input(what, data, words):
    with pytest.raises(ModelError) as err:
        load(data)
    for w in words:
        assert w in str(err.value), (what, str(err.value))


def test_piezo_rest_length_must_fit():
    d = base_dict()
    d["cables"][0].update(actuation="piezo", piezo={"stiffness": 1e7, "rest_length": 1.5,
                                                    "stroke_min": -1e-4, "stroke_max": 1e-4})
    with pytest.raises(ModelError, match="must exceed the piezo"):
        load(d)
    d["cables"][0]["piezo"]["rest_length"] = 0.06
    d["cables"][0]["piezo"]["stroke_min"] = 2e-4
    with pytest.raises(ModelError, match="stroke_min must be below stroke_max"):
        load(d)


def test_joint_loop_and_double_parent():
    d = base_dict()
    d["nodes"].append({"name": "c", "position": [0, 1, 1]})
    d["struts"].append({"name": "S2", "nodes": ["b", "c"], "diameter": 0.01, "density": 2700.0})
    d["joints"] = [{"name": "J1", "kind": "ball", "child": "S1", "parent": "S2", "node": "b"},
                   {"name": "J2", "kind": "ball", "child": "S2", "parent": "S1", "node": "b"}]
    with pytest.raises(ModelError, match="no support path"):
        load(d)
    d["joints"] = [{"name": "J1", "kind": "ball", "child": "S1", "node": "a"},
                   {"name": "J2", "kind": "ball", "child": "S1", "node": "b"}]
    with pytest.raises(ModelError, match="already has a parent joint"):
        load(d)


def test_error_names_source_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nnodes: [\n")
    with pytest.raises(ModelError, match="bad.yaml: not valid YAML"):
        load_yaml(p)
    with pytest.raises(ModelError, match="no such file"):
        catalog.load(str(tmp_path / "missing.yaml"))


@pytest.mark.parametrize("name", ["planar", "s3-simplex", "tower", "manipulator"])
def test_yaml_round_trip_is_exact(name, tmp_path):
    m = catalog.load(name)
    p = tmp_path / f"{name}.yaml"
    save_yaml(m, p)
    m2 = load_yaml(p)
    assert m2 == m
    assert dump_yaml(m2) == dump_yaml(m)
    # a user-written file works wherever a catalog name does
    assert catalog.load(str(p)) == m


def test_hand_written_yaml_with_defaults(tmp_path):
    p = tmp_path / "toy.yaml"
    p.write_text(yaml.safe_dump(base_dict()))
    m = catalog.load(str(p))
    assert m.cables[0].actuation == "passive" and m.gravity == (0.0, 0.0, -9.80665)


def test_with_rest_lengths_checks_count():
    m = catalog.load("tower")
    with pytest.raises(ModelError, match="15 cables"):
        m.with_rest_lengths([1.0, 2.0])
    m2 = m.with_rest_lengths(np.full(15, 0.2))
    assert all(c.rest_length == 0.2 for c in m2.cables)


def test_prestress_gives_the_rest_length_and_round_trips(tmp_path):
    """A cable given by its prestress: the rest length is eq. 9.30 at the model configuration, and the
    YAML round trip keeps both (they agree); a disagreeing pair is refused."""
    d = base_dict()
    del d["cables"][0]["rest_length"]
    d["cables"][0]["prestress"] = 50.0
    m = load(d)
    L = float(np.sqrt(2.0))
    assert m.cables[0].rest_length == pytest.approx(rest_length_for_tension(50.0, L, 1e3), rel=1e-15)
    # the law at that rest length pulls the prestress back
    assert 1e3 * (L - m.cables[0].rest_length) / m.cables[0].rest_length == pytest.approx(50.0, rel=1e-12)
    p = tmp_path / "p.yaml"
    save_yaml(m, p)
    assert load_yaml(p) == m
    d["cables"][0]["rest_length"] = 1.3
    with pytest.raises(ModelError, match="cable 'C1': rest length .* and prestress 50.0 N disagree"):
        load(d)
    d["cables"][0]["rest_length"] = None
    d["cables"][0]["prestress"] = float("nan")
    with pytest.raises(ModelError, match="cable 'C1' prestress must be finite"):
        load(d)
    # moving the nodes keeps the rest lengths and drops the (old) prestress
    m2 = m.with_positions(m.positions() * 1.01)
    assert m2.cables[0].prestress is None and m2.cables[0].rest_length == m.cables[0].rest_length
