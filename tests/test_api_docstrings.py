"""The objects a user of the Python API meets first say what each field and argument means (and its unit):
every dataclass field under ``Attributes:``, every parameter under ``Args:``."""

import dataclasses
import inspect
import re

import pytest

from tensdrake.diagrams.experiments.run import RunResult, run
from tensdrake.diagrams.scenario import CentralLoop, CtcConfig, DvfLoop, FlatLoopConfig, IffLoop, PpfLoop, Scenario
from tensdrake.diagrams.station import build_station


def _section(doc: str, name: str) -> set[str]:
    """The entry names of a Google-style section: the lines indented under ``name:`` up to the next
    line indented as the header."""
    import textwrap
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


@pytest.mark.parametrize("cls", [Scenario, IffLoop, DvfLoop, PpfLoop, CentralLoop, FlatLoopConfig, CtcConfig, RunResult])
def test_every_field_is_described(cls):
    assert _section(cls.__doc__, "Attributes") >= {f.name for f in dataclasses.fields(cls)}


@pytest.mark.parametrize("fn", [build_station, run, Scenario.with_])
def test_every_argument_is_described(fn):
    params = {p for p in inspect.signature(fn).parameters if p != "self"}
    assert _section(fn.__doc__, "Args") == params and "Returns:" in fn.__doc__
