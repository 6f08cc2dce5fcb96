"""The objects a user of the Python API meets first say what each field and argument means (and its unit):
every dataclass field under ``Attributes:``, every parameter under ``Args:``."""

import dataclasses
import inspect
import re
import textwrap
import types
import typing

import pytest

from tensdrake import documents
from tensdrake.control import registry
from tensdrake.diagrams.experiments.run import RunResult, run
from tensdrake.diagrams.scenario import CentralLoop, CtcConfig, DvfLoop, FlatLoopConfig, IffLoop, PpfLoop, Scenario
from tensdrake.diagrams.station import build_station


def _section(doc: str, name: str) -> set[str]:
    """The entry names of a Google-style section: the lines indented under ``name:`` up to the next
    line indented as the header."""
    lines = textwrap.dedent("\n".join(doc.splitlines()[1:])).splitlines()
    start = next(k for k, line in enumerate(lines) if line.strip() == f"{name}:")
    indent = len(lines[start]) - len(lines[start].lstrip())
    out = set()
    for line in lines[start + 1:]:
        if line.strip() and len(line) - len(line.lstrip()) <= indent:
            break
        m = re.match(rf"^\s{{{indent + 4}}}(\**\w+)(?: \([^)]*\))?:", line)
        if m:
            out.add(m.group(1).lstrip("*"))
    return out


@pytest.mark.parametrize("cls", [Scenario, IffLoop, DvfLoop, PpfLoop, CentralLoop, FlatLoopConfig, CtcConfig, RunResult,
                                 *registry.config_types()], ids=lambda c: c.__name__)
def test_every_field_is_described(cls):
    assert _section(cls.__doc__, "Attributes") >= {f.name for f in dataclasses.fields(cls)}


@pytest.mark.parametrize("fn", [build_station, run, Scenario.with_])
def test_every_argument_is_described(fn):
    params = {p for p in inspect.signature(fn).parameters if p != "self"}
    assert _section(fn.__doc__, "Args") == params and "Returns:" in fn.__doc__


def _blocks(schema, seen):
    """Every dataclass a scenario file can hold, nested and optional blocks and every loop law included."""

    if schema in seen or not dataclasses.is_dataclass(schema):
        return
    seen.add(schema)
    for t in documents.fields(schema).values():
        origin, args = typing.get_origin(t), typing.get_args(t)
        for x in (args if origin in (typing.Union, types.UnionType, list) else (t,)):
            _blocks(x, seen)


def test_every_block_of_a_scenario_file_is_described():
    seen: set = set()
    _blocks(Scenario, seen)
    assert len(seen) > 15
    for cls in seen:
        assert _section(cls.__doc__ or "", "Attributes") >= {f.name for f in dataclasses.fields(cls)}, cls.__name__
