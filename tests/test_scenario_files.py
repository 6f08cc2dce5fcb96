"""Scenario files a user writes by hand: each thing that can be wrong with one is one line naming the element
and what it must be (no traceback), and everything the package writes itself still loads."""

import dataclasses
import types
import typing

import pytest
import yaml

from tensdrake.diagrams.scenario import (
    Scenario,
    ScenarioError,
    assignments,
    changed,
    load_scenario,
    preset_names,
    preset_path,
    save_scenario,
    with_disturbance,
)
from tensdrake.documents import check, fields, parse
from tensdrake.systems.faults import CableSnap, Faults, SensorFault


@pytest.mark.parametrize("text, says", [
    ("ctc:\n  kp: fast\n", "ctc.kp must be a number, got 'fast'"),
    ("loop: !IffLoop\n  gains: seventy\n", "loop.gains must be a list such as [70.0], got 'seventy'"),
    ("loop: !IffLoop\n  gains: [70, fast]\n", "loop.gains[1] must be a number, got 'fast'"),
    ("loop: !IffLoop\n  cables: [7, 8.5]\n", "loop.cables[1] must be a whole number, got 8.5"),
    ("bilateral: maybe\n", "bilateral must be true or false, got 'maybe'"),
    ("structure: [manipulator]\n", "structure must be a word (text), got a list"),
    ("ctc: 300\n", "ctc must be a mapping of its settings (kp, ki, kd"),
    ("ctc:\n  kpp: 3\n", "'ctc.kpp' is no setting (the keys of ctc are kp, ki, kd,"),
    ("durations: 1\n", "'durations' is no setting (the keys are structure, bilateral, duration,"),
    ("plant:\n  time_step: soon\n", "plant.time_step must be a number, got 'soon'"),
    ("top_wrench:\n  pulse: {start: 0.1, amplitude: big}\n", "top_wrench.pulse.amplitude must be a number, got 'big'"),
    ("faults:\n  cable_snaps: [{cable: seven, time: 0.1}]\n", "faults.cable_snaps[0].cable must be a whole number"),
    ("structure: manipulator\nduration: [1,\n", "not valid YAML at line 3, column 1"),
    ("structure: manipulator\nctc:\n  kp: 300\n ki: 1\n", "not valid YAML at line 4"),
    ("", "holds no settings (empty, or only comments)"),
    ("# only a comment\n", "holds no settings"),
    ("- structure\n- manipulator\n", "expected a mapping of settings (key: value lines), got a list"),
])
def test_a_bad_scenario_file_is_one_line_naming_the_element(tmp_path, text, says):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(f))
    assert says in str(e.value) and "\n" not in str(e.value)
    assert str(f) in str(e.value)


def test_a_scenario_path_that_is_no_text_file(tmp_path):
    (tmp_path / "d.yaml").mkdir()
    (tmp_path / "b.yaml").write_bytes(b"\x00\xff\x00binary")
    (tmp_path / "l.yaml").write_bytes("duration: 1 \xb5s\n".encode("latin-1"))
    for name, says in (("d.yaml", "is a folder"), ("b.yaml", "is a binary file"), ("l.yaml", "is not UTF-8 text"),
                       ("missing.yaml", "does not exist")):
        with pytest.raises(ScenarioError, match=says):
            load_scenario(str(tmp_path / name))


def test_what_tensdrake_writes_passes_the_check(tmp_path):
    """No false alarm: the presets, and scenarios with disturbances and faults saved by the package."""
    for name in preset_names():
        check(parse(preset_path(name).read_text(), name), Scenario, name)
    s = with_disturbance(Scenario(controller="ctc+iff", faults=Faults(cable_snaps=[CableSnap(3, 0.2)],
                                                                      sensors=[SensorFault(7, 0.1, "noisy")])), "noise")
    for k, scenario in enumerate([Scenario(), s, with_disturbance(Scenario(), "pulse")]):
        text = save_scenario(scenario, tmp_path / f"{k}.yaml")
        assert save_scenario(load_scenario(str(tmp_path / f"{k}.yaml")), None) == text   # (Drake's structs have no ==)


def test_drake_accepts_what_the_check_accepts(tmp_path):
    # YAML 1.1 reads 1e-4 (no dot) as a string; Drake's loader takes it as a number, so does the check
    f = tmp_path / "s.yaml"
    f.write_text("plant:\n  time_step: 1e-4\nloop: !IffLoop\n  gains: [70]\nbilateral: false\n")
    s = load_scenario(str(f))
    assert s.plant.time_step == 1e-4 and s.loop.gains == [70.0] and s.bilateral is False


def _leaves(schema, prefix=()):
    """(path, type) of every leaf setting of the scenario schema, through nested and optional blocks."""
    for name, t in fields(schema).items():
        if typing.get_origin(t) in (typing.Union, types.UnionType):
            t = next(o for o in typing.get_args(t) if o is not type(None))
        if hasattr(t, "__fields__") or dataclasses.is_dataclass(t):
            yield from _leaves(t, prefix + (name,))
        else:
            yield prefix + (name,), t


WRONG = {float: "fast", int: "seven", bool: "maybe", str: [1, 2]}


def test_every_key_with_a_value_of_the_wrong_type_is_one_line_naming_it(tmp_path):
    leaves = list(_leaves(Scenario))
    assert len(leaves) > 80                                   # the whole schema, nested blocks included
    f = tmp_path / "s.yaml"
    for path, t in leaves:
        wrong = "seventy" if typing.get_origin(t) is list else WRONG[t]
        data = wrong
        for key in reversed(path):
            data = {key: data}
        f.write_text(yaml.safe_dump(data))
        with pytest.raises(ScenarioError) as e:
            load_scenario(str(f))
        assert ".".join(path) in str(e.value) and "\n" not in str(e.value), (path, str(e.value))


def test_cable_lists_take_ranges_as_on_the_command_line(tmp_path):
    """``cables: 7-12`` as the command line's ``--loop-cables 7-12``: in a file (a whole list, or ranges
    among numbers; also in one of several scenarios of a file), through ``with_`` and ``--set``."""
    f = tmp_path / "s.yaml"
    f.write_text("ctc:\n  cables: 1-6, 13-18\nloop: !IffLoop\n  cables: [7-9, 10, 11-12]\n  gains: [70]\n"
                 "piezo_cables: 7-12\n")
    s = load_scenario(str(f))
    assert s.ctc.cables == [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18] and s.piezo_cables == list(range(7, 13))
    assert s.loop.cables == list(range(7, 13)) and s.loop.gains == [70.0]
    f.write_text("a: &a {duration: 0.5}\nb: {<<: *a, ctc: {cables: 1-3}}\n")
    assert load_scenario(f"{f}:b").ctc.cables == [1, 2, 3] and load_scenario(f"{f}:b").duration == 0.5
    assert Scenario().with_(loop={"cables": "8-10"}).loop.cables == [8, 9, 10]
    assert changed(Scenario(), assignments(["ctc.cables=[1-2, 5]"]), "--set").ctc.cables == [1, 2, 5]
    f.write_text("loop: !IffLoop\n  cables: seven\n")
    with pytest.raises(ScenarioError, match=r"loop.cables must be a list such as \[7, 8, 9\] \(or a range: 7-12\)"):
        load_scenario(str(f))
