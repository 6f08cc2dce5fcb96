"""The public API's docstrings: one style (Google, as napoleon renders it on the documentation site).

Every public function and class of the modules of the API reference (docs/api/*.md) has a docstring
(``MAX_UNDOCUMENTED``, now 0, only falls), and in them each public
function and method with parameters names every one of them under ``Args:`` (and no other), and one that
returns a value has a ``Returns:`` section; a class's docstring names its constructor's parameters under
``Args:`` (a dataclass: its fields, under ``Args:`` or ``Attributes:``), unless its ``__init__`` has a docstring of its own that does; every
public method and property has a docstring (methods a library adds, such as Drake's scalar conversions, aside;
a Drake TemplateSystem's constructor is its ``_construct``). A module added to the reference is held to the
same from then on.
"""

import ast
import dataclasses
import importlib
import importlib.util
import inspect
import re
import textwrap
from pathlib import Path

import pytest

from tensdrake.diagrams.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
API_MODULES = sorted(m for page in (ROOT / "docs" / "api").glob("*.md")
                     for m in re.findall(r"automodule:: (\S+)", page.read_text()))
GOOGLE = API_MODULES     # every module of the API reference is written that way
SECTION = re.compile(r"^(Args|Arguments|Parameters|Returns|Yields|Raises|Attributes|Examples?|Notes?|Warning|See Also):\s*$")


def public_objects(module):
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            yield name, obj


def sections(doc: str) -> dict[str, list[str]]:
    """Google-style sections of a docstring: name -> its lines (dedented)."""
    out, current = {}, None
    for line in textwrap.dedent("\n".join(doc.splitlines()[1:])).splitlines():
        m = SECTION.match(line)
        if m:
            current = m.group(1)
            out[current] = []
        elif current and (line.startswith((" ", "\t")) or not line.strip()):
            out[current].append(line)
        else:
            current = None
    return out


def documented_args(lines: list[str]) -> list[str]:
    entries = textwrap.dedent("\n".join(lines)).splitlines()
    return [m.group(1).lstrip("*") for line in entries if (m := re.match(r"^(\**\w+)(?: \([^)]*\))?:", line))]


def returns_value(fn) -> bool:
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError, SyntaxError):
        return False
    node = tree.body[0]
    if getattr(node, "returns", None) is not None:
        return not (isinstance(node.returns, ast.Constant) and node.returns.value is None)

    def own(n):     # return statements of this function, not of nested ones
        for child in ast.iter_child_nodes(n):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue
            yield child
            yield from own(child)
    return any(isinstance(n, ast.Return) and n.value is not None and
               not (isinstance(n.value, ast.Constant) and n.value.value is None) for n in own(node))


def check_function(fn, where: str, doc: str | None = None) -> list[str]:
    doc = (inspect.getdoc(fn) or "") if doc is None else doc
    problems = []
    params = [p for p in inspect.signature(fn).parameters.values() if p.name not in ("self", "cls")]
    sec = sections(doc)
    names = [p.name for p in params]
    if names:
        got = documented_args(sec.get("Args", []))
        if sorted(got) != sorted(names):
            problems.append(f"{where}: Args: {got} but the parameters are {names}")
    if returns_value(fn) and "Returns" not in sec and "Yields" not in sec and not inspect.isclass(fn):
        problems.append(f"{where}: returns a value but has no Returns: section")
    return problems


MAX_UNDOCUMENTED = 0


def undocumented(name: str) -> list[str]:
    module = importlib.import_module(name)
    return [f"{name}.{n}" for n, obj in public_objects(module) if not inspect.getdoc(obj)]


def test_public_objects_have_docstrings():
    missing = [m for name in API_MODULES for m in undocumented(name)]
    assert not [m for m in missing if m.rsplit(".", 1)[0] in GOOGLE], missing
    assert len(missing) <= MAX_UNDOCUMENTED, f"{len(missing)} public objects without a docstring: {missing}"


@pytest.mark.parametrize("name", GOOGLE)
def test_google_style(name):
    module = importlib.import_module(name)
    problems = []
    for n, obj in public_objects(module):
        if inspect.isfunction(obj):
            problems += check_function(obj, f"{name}.{n}")
        else:
            problems += check_class(obj, f"{name}.{n}")
    assert not problems, "\n".join(problems)


def check_class(cls, where: str) -> list[str]:
    problems = []
    init = vars(cls).get("__init__")
    if (inspect.isfunction(init) and init.__module__ != cls.__module__
            and inspect.isfunction(vars(cls).get("_construct"))):
        init = vars(cls)["_construct"]   # a Drake TemplateSystem: _construct takes the constructor's arguments
    if inspect.isfunction(init):     # its own constructor (a dataclass's generated one too)
        own = init.__doc__           # not inspect.getdoc: that would fall back on object.__init__'s
        doc = inspect.getdoc(cls) or ""
        if dataclasses.is_dataclass(cls) and "Args" not in sections(doc):
            # a settings dataclass lists its fields under Attributes: (what the scenario reference reads)
            doc = re.sub(r"^(\s*)Attributes:", r"\1Args:", doc, flags=re.M)
        problems += check_function(init, f"{where}.__init__" if own else where, None if own else doc)
    for m, member in vars(cls).items():
        if m.startswith("_"):
            continue
        fn = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
        if getattr(fn, "__module__", cls.__module__) != cls.__module__:
            continue                     # added by a library (Drake's scalar conversions), not written here
        if isinstance(fn, property):
            if not (fn.fget and fn.fget.__doc__):
                problems.append(f"{where}.{m}: a public property without a docstring")
        elif inspect.isfunction(fn):
            if not fn.__doc__:
                problems.append(f"{where}.{m}: a public method without a docstring")
            else:
                problems += check_function(fn, f"{where}.{m}")
    return problems


def test_google_modules_are_documented():
    assert set(GOOGLE) <= set(API_MODULES)


def test_every_scenario_key_has_a_meaning():
    """The scenario reference (docs/_ext/scenario_reference.py) takes each key's meaning from its field's
    comment or its class's ``Attributes:``; a key with neither would show an empty cell."""
    spec = importlib.util.spec_from_file_location("scenario_reference", ROOT / "docs" / "_ext" / "scenario_reference.py")
    reference = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(reference)
    empty = [key for key, _, _, _, meaning in reference.rows(Scenario) if not meaning.strip()]
    assert not empty, (f"scenario keys without a meaning: {empty} (describe each under its class's Attributes: "
                       f"or in a comment on its field)")
