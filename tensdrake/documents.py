"""Files a user hands to tensdrake, read with a message a person can act on: text (a missing file, a folder,
binary bytes), npz archives (empty, truncated, another format, a missing array), and typed YAML checked
against its schema with the element's path, what it must be and what it is.

Drake's typed loader (``pydrake.common.yaml.yaml_load_typed``) names no path ("could not convert string to
float: 's'" for ``gains: seventy``, whose letters it iterates); :func:`check` walks the parsed document
against the same schema first (dataclasses, Drake's bound structs with ``__fields__``, ``list``, ``dict``,
``Optional``/``Union`` with ``!Tag`` variants) and accepts what that loader accepts, and one thing more: a
list of whole numbers (every one a list of cables) may be written with ranges, ``cables: 7-12`` or
``[1-6, 13-18]``, which :func:`check` returns expanded.

    text = read_text(path, "scenario")                 # missing, a folder, binary: one line
    doc = check(parse(text, where), Scenario, where)    # truncated YAML, a wrong type, an unknown key: one line
    data = read_npz(path, "--plants", ("A_0",), "the plant file of `tensdrake plant --out`")
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
import zipfile
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_data

from .errors import TensdrakeError


class DocumentError(TensdrakeError):
    """A file that is not the document it should be; the message names the file, the element and the fix."""


def read_text(path, what: str, kind: str = "a YAML file") -> str:
    """The text of ``path``: a missing file, a folder, or bytes that are no text are one line each.

    Args:
        path: the file.
        what: what the file is, for the message (``scenario``, ...).
        kind: what it should be, for the message.

    Returns:
        The text (UTF-8).

    Raises:
        DocumentError: a folder, a missing or unreadable file, binary bytes, or text that is not UTF-8.
    """
    p = Path(path)
    if p.is_dir():
        raise DocumentError(f"{what} {str(p)!r} is a folder, not {kind}")
    if not p.exists():
        raise DocumentError(f"{what} file {str(p)!r} does not exist")
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise DocumentError(f"{what} {str(p)!r} cannot be read ({e.strerror or e})") from None
    if b"\0" in raw:
        raise DocumentError(f"{what} {str(p)!r} is a binary file, not {kind}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise DocumentError(f"{what} {str(p)!r} is not UTF-8 text (byte {e.start}), not {kind}") from None


def read_npz(path, what: str, arrays: tuple[str, ...] = (), kind: str = "an .npz archive") -> dict:
    """The arrays of the npz archive ``path`` (numbers and text only, never pickled objects), every name in
    ``arrays`` among them. ``kind`` says what the file should be, e.g. "the timeseries.npz of `tensdrake
    simulate`".

    Args:
        path: the file.
        what: what the file is, for the message.
        arrays: the names of the arrays it must hold.
        kind: what it should be, for the message.

    Returns:
        Array name -> array.

    Raises:
        DocumentError: a folder, a missing or unreadable file, not an npz archive, or a missing array.
    """

    p = Path(path)
    if p.is_dir():
        raise DocumentError(f"{what} {str(p)!r} is a folder, not {kind}")
    if not p.exists():
        raise DocumentError(f"{what} {str(p)!r} does not exist (expected {kind})")
    try:
        with np.load(p, allow_pickle=False) as d:
            if not hasattr(d, "files"):
                raise ValueError("a single array")
            data = {k: d[k] for k in d.files}
    except OSError as e:
        raise DocumentError(f"{what} {str(p)!r} cannot be read ({e.strerror or e})") from None
    except (ValueError, EOFError, zipfile.BadZipFile, KeyError):
        raise DocumentError(f"{what} {str(p)!r} is not {kind} (empty, truncated or another format)") from None
    missing = [a for a in arrays if a not in data]
    if missing:
        raise DocumentError(f"{what} {str(p)!r} has no {', '.join(repr(a) for a in missing)} array: not {kind}")
    return data


def parse(text: str, where: str):
    """The YAML document as plain data, with Drake's ``_tag`` for ``!Variant`` tags. A document that does
    not parse (truncated, hand-edited) is one line naming the line and column.

    Args:
        text: the YAML text.
        where: the document's name, for the message.

    Returns:
        The parsed data.

    Raises:
        DocumentError: the text does not parse.
    """
    try:
        return yaml_load_data(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise DocumentError(f"{where}: not valid YAML{at} ({problem}): is the file complete?") from None


def check(data, schema, where: str) -> dict:
    """``data`` (a parsed document) as ``schema`` takes it, cable ranges expanded (``7-12`` -> [7, ..., 12]).

    Args:
        data: the parsed document.
        schema: a dataclass or a Drake struct bound with ``__fields__``.
        where: the document's name, for the message.

    Returns:
        The data, cable ranges written out.

    Raises:
        DocumentError: Naming the first element ``schema`` cannot take: a root that is no mapping, an
            unknown key, a value of the wrong type.
    """
    if data is None:
        raise DocumentError(f"{where} holds no settings (empty, or only comments): give at least one key, "
                            f"e.g. {next(iter(fields(schema)))}: ...")
    if not isinstance(data, dict):
        raise DocumentError(f"{where}: expected a mapping of settings (key: value lines), got {_shown(data)}")
    return _check_mapping(data, schema, "", where)


def fields(schema) -> dict[str, object]:
    """{name: type} of a dataclass or of a Drake struct bound with ``__fields__``.

    Args:
        schema: the class.

    Returns:
        Field name -> its type.
    """
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    return {f.name: f.type for f in schema.__fields__}


def _check_mapping(data: dict, schema, path: str, where: str) -> dict:
    known = fields(schema)
    out = {}
    for key, value in data.items():
        if key != "_tag" and key not in known:
            raise DocumentError(f"{where}: {path + str(key)!r} is no setting (the keys{' of ' + path[:-1] if path else ''} "
                                f"are {', '.join(known)})")
        out[key] = value if key == "_tag" else _check_value(value, known[key], path + str(key), where)
    return out


def _is_struct(schema) -> bool:
    return dataclasses.is_dataclass(schema) or hasattr(schema, "__fields__")


def _check_value(value, schema, path: str, where: str):
    """``value`` as ``schema`` takes it (cable ranges expanded), or a DocumentError naming ``path``."""
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        return _check_union(value, args, path, where)
    if schema is float or schema is int:
        _check_number(value, schema, path, where)
    elif schema is bool:
        if not (isinstance(value, bool) or value in ("true", "false")):
            raise DocumentError(f"{where}: {path} must be true or false, got {_shown(value)}")
    elif schema is str:
        if not isinstance(value, str):
            raise DocumentError(f"{where}: {path} must be a word (text), got {_shown(value)}")
    elif origin is list or getattr(schema, "__name__", "") == "ndarray":
        item = args[0] if args else float
        if item is int:
            value = _ranges_expanded(value)
        if not isinstance(value, list):
            raise DocumentError(f"{where}: {path} must be a list such as {_example(item)}, got {_shown(value)}")
        return [_check_value(v, item, f"{path}[{k}]", where) for k, v in enumerate(value)]
    elif origin is dict:
        if not isinstance(value, dict):
            raise DocumentError(f"{where}: {path} must be a mapping (key: value), got {_shown(value)}")
        return {k: _check_value(v, args[1], f"{path}.{k}", where) for k, v in value.items()}
    elif _is_struct(schema):
        if not isinstance(value, dict):
            raise DocumentError(f"{where}: {path} must be a mapping of its settings ({', '.join(fields(schema))}), "
                                f"got {_shown(value)}")
        return _check_mapping(value, schema, path + ".", where)
    return value


_RANGE = re.compile(r"\s*(\d+)\s*-\s*(\d+)\s*")


def _ranges_expanded(value):
    """A list of cables as written by hand: ``"7-12"``, ``"1-6, 13-18"`` or ``[1-6, 13-18]`` (both ends
    included) as the numbers; anything else as it was (the type check names it)."""
    items = value.split(",") if isinstance(value, str) and all(
        _RANGE.fullmatch(t) or t.strip().isdigit() for t in value.split(",")) else value
    if not isinstance(items, list):
        return value
    out = []
    for item in items:
        span = _RANGE.fullmatch(item) if isinstance(item, str) else None
        if span and int(span[1]) <= int(span[2]):
            out.extend(range(int(span[1]), int(span[2]) + 1))
        else:
            out.append(int(item) if isinstance(item, str) and item.strip().isdigit() else item)
    return out


def _check_union(value, options, path: str, where: str) -> None:
    if value is None and type(None) in options:
        return
    options = [o for o in options if o is not type(None)]
    if isinstance(value, dict) and "_tag" in value:
        names = {_name(o): o for o in options}
        tag = value["_tag"].lstrip("!")
        if tag not in names:
            raise DocumentError(f"{where}: {path}: the tag !{tag} is none of {', '.join('!' + n for n in names)}")
        return _check_value(value, names[tag], path, where)
    if len(options) == 1 or isinstance(value, dict):
        return _check_value(value, options[0], path, where)
    for o in options:       # a scalar: the first option that takes it, as Drake's loader
        try:
            return _check_value(value, o, path, where)
        except DocumentError:
            pass
    raise DocumentError(f"{where}: {path} must be one of {', '.join(_name(o) for o in options)}, got {_shown(value)}")


def _check_number(value, schema, path: str, where: str) -> None:
    what = "a whole number" if schema is int else "a number"
    if isinstance(value, bool) or isinstance(value, (list, dict)) or value is None:
        raise DocumentError(f"{where}: {path} must be {what}, got {_shown(value)}")
    try:
        number = schema(value) if isinstance(value, str) else value
    except ValueError:
        raise DocumentError(f"{where}: {path} must be {what}, got {_shown(value)}") from None
    if schema is int and isinstance(number, float) and not number.is_integer():
        raise DocumentError(f"{where}: {path} must be {what}, got {_shown(value)}")


def _name(schema) -> str:
    return getattr(schema, "__name__", str(schema)).split("[", 1)[0]


def _example(item) -> str:
    return {float: "[70.0]", int: "[7, 8, 9] (or a range: 7-12)", str: "[a, b]"}.get(item, "[...]")


def _shown(value) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return repr(value)
