"""Hand-written YAML as a new user writes it: exponent notation read as numbers, and every wrong type
refused with one line naming the element and the fix (CLI: stderr, exit code 2, no traceback)."""

import pytest

from tensdrake.cli import main
from tensdrake.io import load_yaml

TOY = """\
name: toy
nodes:
  - {{name: a, position: [0, 0, 0]}}
  - {{name: b, position: [0, 0, 1]}}
  - {{name: g1, position: [1, 0, 0]}}
  - {{name: g2, position: [-1, 0, 0]}}
struts:
  - {{name: S1, nodes: [a, b], diameter: {diameter}, mass: {mass}}}
cables:
  - {{name: C1, nodes: [b, g1], specific_stiffness: {k}, rest_length: {L0}}}
  - {{name: C2, nodes: [b, g2], specific_stiffness: 1.0e+5, rest_length: 1.3}}
joints:
  - {{name: J1, kind: ball, child: S1, node: a}}
"""
GOOD = dict(diameter="1e-2", mass="1e3", k="1e5", L0="14e-1")


def write(tmp_path, text, name="toy.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_exponent_notation_without_a_dot_is_a_number(tmp_path):
    m = load_yaml(write(tmp_path, TOY.format(**GOOD)))
    assert m.struts[0].diameter == 0.01 and m.struts[0].mass == 1000.0
    assert m.cables[0].specific_stiffness == 1e5 and m.cables[0].rest_length == 1.4
    assert main(["info", str(tmp_path / "toy.yaml"), "--json"]) == 0


BAD = [
    ("a word for a number", dict(mass='"heavy"'), ["strut #1 (S1)", "mass must be a number (kg)", "'heavy'"]),
    ("a list for a number", dict(diameter="[0.01]"), ["strut #1 (S1)", "diameter must be a number (m)",
                                                      "write diameter: 0.01"]),
    ("a boolean for a number", dict(mass="true"), ["strut #1 (S1)", "mass", "True (a boolean)"]),
    ("a quoted number", dict(k='"1e5"'), ["cable #1 (C1)", "specific_stiffness must be a number (N)",
                                          "remove the quotes"]),
    ("a mapping for a number", dict(L0="{value: 1.4}"), ["cable #1 (C1)", "rest_length must be a number (m)"]),
]


@pytest.mark.parametrize("what,change,words", BAD, ids=[b[0] for b in BAD])
def test_a_wrong_type_is_one_line_naming_the_element(tmp_path, capsys, what, change, words):
    p = write(tmp_path, TOY.format(**{**GOOD, **change}))
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and str(p) in err
    for w in words:
        assert w in err, (what, err)


@pytest.mark.parametrize("text,words", [
    ("name: toy\nnodes: 5\nstruts: []\ncables: []\n", ["nodes (one mapping per node) must be a list", "5"]),
    ("name: toy\nnodes: [{name: a, position: [0, 0]}]\nstruts: []\ncables: []\n",
     ["node #1", "position must be a list of 3 numbers (m)"]),
    ("name: toy\nnodes: [a, b]\nstruts: []\ncables: []\n", ["node #1", "expected a mapping", "'a'"]),
    ("name: toy\nnodes: [{name: a, position: [0, 0, 0]}]\nstruts: {S1: 1}\ncables: []\n",
     ["struts (one mapping per strut) must be a list"]),
    ("name: toy\nnodes: [{name: a, position: [0, 0, 0]}]\nstruts: [{name: S1, nodes: a, diameter: 1, mass: 1}]\n"
     "cables: []\n", ["strut #1 (S1)", "nodes must be a list of 2 node names"]),
    ("name: toy\nplanar: 1\nnodes: [{name: a, position: [0, 0, 0]}]\nstruts: []\ncables: []\n",
     ["planar must be true or false"]),
    ("name: toy\ngravity: -9.81\nnodes: [{name: a, position: [0, 0, 0]}]\nstruts: []\ncables: []\n",
     ["gravity must be a list of 3 numbers (m/s^2)"]),
    ("- just\n- a list\n", ["a tensegrity file holds a mapping", "a list"]),
])
def test_wrong_structure_of_the_file(tmp_path, capsys, text, words):
    p = write(tmp_path, text)
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    for w in words:
        assert w in err, err


def test_a_binary_file_is_not_yaml(tmp_path, capsys):
    p = tmp_path / "model.yaml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe")
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a text file" in err and "UnicodeDecodeError" not in err


def test_numeric_node_names_stay_names(tmp_path):
    """`name: 7` and `nodes: [7, 8]` (unquoted) are the node names '7' and '8', as in the thesis tower."""
    text = TOY.format(**GOOD).replace("name: a,", "name: 7,").replace("[a, b]", "[7, b]").replace("node: a", "node: 7")
    m = load_yaml(write(tmp_path, text))
    assert m.nodes[0].name == "7" and m.struts[0].nodes == ("7", "b") and m.joints[0].node == "7"
