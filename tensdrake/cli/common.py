"""Helpers shared by the commands: the --json switch, structure loading, output."""

from __future__ import annotations

import argparse
from typing import Any, Callable

from .. import catalog
from ..io import to_json
from ..model import Tensegrity


class CLIError(Exception):
    """Bad command-line input; the message is one line a person can act on."""


def add_command(sub, name: str, help: str, run: Callable, structure: bool = True) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help, description=help)
    if structure:
        p.add_argument("structure", metavar="STRUCTURE",
                       help="catalog name (see `tensdrake list`) or a path to a tensegrity YAML file")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(func=run)
    return p


def load_structure(name: str) -> Tensegrity:
    return catalog.load(name)


def emit(args, data: dict[str, Any], text: Callable[[dict[str, Any]], str]) -> None:
    """Print ``data`` as JSON with --json, else the human-readable ``text(data)``."""
    print(to_json(data) if args.json else text(data))


def parse_floats(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise CLIError(f"{what}: expected comma-separated numbers, got {text!r}") from None
