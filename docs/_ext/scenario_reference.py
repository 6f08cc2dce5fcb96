"""``{scenario-reference}``: every key of the station's scenario file, with its type, unit, default and
meaning, generated from the dataclasses of :mod:`tensdrake.diagrams.scenario` when the site is built (so
the table cannot drift from the schema).

The meaning is the field's comment in the source (the comment on its line, continued on deeper-indented
comment lines below it, or a comment line just above it), else its entry under the class docstring's
``Attributes:``; the unit is the comment's leading unit (``s``,
``m/s``, ``N``, ...) or the field name's suffix (``_hz``, ``_N``, ``_m``, ...). Drake's own configs
(``MultibodyPlantConfig``, ``SimulatorConfig``) are listed with Drake's defaults and a pointer to Drake.
A union of dataclasses (a typed choice, written with a YAML tag such as ``!IffLoop``) lists each choice.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import io
import re
import textwrap
import tokenize
import types
import typing

from docutils import nodes
from docutils.parsers.rst import Directive

from tensdrake.diagrams.scenario import Scenario

UNITS = ("N s/m", "m/s", "rad/s", "V/N", "N m", "Hz", "deg", "rad", "J", "N", "m", "s", "kg")
SUFFIX_UNITS = {"_V_per_N": "V/N", "_hz": "Hz", "_N": "N", "_m": "m", "_deg": "deg", "_J": "J", "_s": "s",
                "frequency": "Hz"}
TIME_NAMES = ("period", "time", "duration", "start", "time_step", "sample_time", "filter_tau")


def field_comments(cls) -> dict[str, str]:
    """The source comment of each field of the dataclass ``cls`` (empty when it has none)."""
    try:
        src = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    comments: dict[int, tuple[int, str]] = {}          # row -> (column, text)
    code_rows: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = (tok.start[1], tok.string.lstrip("#").strip())
        elif tok.type not in (tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER):
            for row in range(tok.start[0], tok.end[0] + 1):
                code_rows.add(row)
    body = ast.parse(src).body[0].body
    out = {}
    for node in body:
        if not isinstance(node, ast.AnnAssign) or not isinstance(node.target, ast.Name):
            continue
        col = node.col_offset
        parts = [comments[r][1] for r in range(node.lineno, node.end_lineno + 1) if r in comments]
        row = node.end_lineno + 1
        while row in comments and row not in code_rows and comments[row][0] > col:
            parts.append(comments[row][1])
            row += 1
        if not parts:                                    # a comment block just above, at the field's indent
            row, above = node.lineno - 1, []
            while row in comments and row not in code_rows and comments[row][0] == col:
                above.insert(0, comments[row][1])
                row -= 1
            parts = above
        out[node.target.id] = " ".join(parts)
    return out


def docstring_attributes(cls) -> dict[str, str]:
    """The ``Attributes:`` section of a class docstring (Google style): name -> its text."""
    doc = inspect.getdoc(cls) or ""
    out, name, inside = {}, None, False
    for line in doc.splitlines():
        if line.strip() == "Attributes:":
            inside = True
            continue
        if not inside:
            continue
        if line and not line.startswith(" "):
            break
        m = re.match(r"^    (\w+)(?: \([^)]*\))?:\s*(.*)$", line)
        if m:
            name = m.group(1)
            out[name] = m.group(2).strip()
        elif name and line.strip():
            out[name] += " " + line.strip()
    return out


def unit_of(name: str, comment: str, kind: str) -> str:
    for u in UNITS:
        if re.match(rf"{re.escape(u)}(\b|$)(?![/^])", comment) and (len(comment) == len(u) or comment[len(u)] in " ,;:)"):
            return u
    for suffix, u in SUFFIX_UNITS.items():
        if name.endswith(suffix):
            return u
    if name.startswith("f_"):
        return "Hz"
    if kind == "float" and any(name == t or name.endswith("_" + t) for t in TIME_NAMES):
        return "s"
    return ""


def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is list:
        return f"list of {_type_name(typing.get_args(tp)[0])}"
    if tp is type(None):
        return "absent"
    return getattr(tp, "__name__", str(tp))


def _is_config(tp) -> bool:
    return dataclasses.is_dataclass(tp) or hasattr(tp, "__fields__")


def _fmt(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "absent"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        if value and all(isinstance(v, float) for v in value) and len(set(value)) == 1 and len(value) > 2:
            return f"[{value[0]:g}] x {len(value)}"
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def rows(cls, prefix: str = "", default=None, note: str = ""):
    """(key, type, unit, default, meaning) of every leaf field of ``cls``, nested blocks flattened."""
    if default is None:
        default = cls()
    if hasattr(cls, "__fields__") and not dataclasses.is_dataclass(cls):     # a Drake config
        for f in cls.__fields__:
            doc = (getattr(cls, f.name).__doc__ or "").strip()
            doc = "" if doc.startswith("(self)") else " ".join(doc.split()).split(". ")[0].replace("∷", "::")
            meaning = f"Drake's {cls.__name__}.{f.name}" + (f": {doc}" if doc else "")
            yield prefix + f.name, _type_name(f.type), unit_of(f.name, "", _type_name(f.type)), \
                _fmt(getattr(default, f.name)), meaning
        return
    hints = typing.get_type_hints(cls)
    comments = {**docstring_attributes(cls), **{k: v for k, v in field_comments(cls).items() if v}}
    for f in dataclasses.fields(cls):
        tp, key = hints[f.name], prefix + f.name
        value = getattr(default, f.name)
        comment = comments.get(f.name, "")
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        origin = typing.get_origin(tp)
        if _is_config(tp):
            if comment:
                yield key, "block", "", "", comment
            yield from rows(tp, key + ".", value)
        elif origin in (typing.Union, types.UnionType) and all(_is_config(a) for a in args):
            optional = type(None) in typing.get_args(tp)
            head = ("optional block (absent = off)" if optional else "one of the blocks below, by its YAML tag")
            yield key, " or ".join(_type_name(a) for a in typing.get_args(tp)), "", _fmt(value) if value is None \
                else f"!{type(value).__name__}", (comment + "; " if comment else "") + head
            for a in args:
                tag = "" if len(args) == 1 else f" (!{a.__name__})"
                inner = value if isinstance(value, a) else a()
                for r in rows(a, key + tag + ".", inner):
                    yield r
        elif origin is list and args and _is_config(args[0]):
            yield key, f"list of {args[0].__name__}", "", _fmt(value) if not value else f"{len(value)} items", comment
            yield from rows(args[0], key + "[].", args[0]())
        else:
            kind = _type_name(tp)
            yield key, kind, unit_of(f.name, comment, kind), _fmt(value), comment


def _cell(text: str, literal: bool = False):
    entry = nodes.entry()
    para = nodes.paragraph()
    if literal and text:
        para += nodes.literal(text=text)
    else:                                   # ``literal`` spans of a docstring as code
        for k, part in enumerate(text.split("``")):
            if part:
                para += nodes.literal(text=part) if k % 2 else nodes.Text(part)
    entry += para
    return entry


class ScenarioReference(Directive):
    has_content = False

    def run(self):

        table = nodes.table(classes=["scenario-reference", "colwidths-given"])
        group = nodes.tgroup(cols=5)
        table += group
        for width in (25, 10, 6, 12, 47):
            group += nodes.colspec(colwidth=width)
        head = nodes.thead()
        row = nodes.row()
        for title in ("key", "type", "unit", "default", "meaning"):
            row += _cell(title)
        head += row
        group += head
        body = nodes.tbody()
        for key, kind, unit, default, meaning in rows(Scenario):
            row = nodes.row()
            row += _cell(key, literal=True)
            row += _cell(kind)
            row += _cell(unit)
            row += _cell(default, literal=True)
            row += _cell(meaning)
            body += row
        group += body
        return [table]


def setup(app):
    app.add_directive("scenario-reference", ScenarioReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
