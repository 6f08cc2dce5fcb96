"""Helpers shared by the commands: the --json switch, structure loading, output paths, output."""

from __future__ import annotations

import argparse
import sys
from typing import Any, Callable

from .. import catalog, checks
from ..errors import TensdrakeError
from ..io import check_writable, to_json
from ..model import Tensegrity


class CLIError(TensdrakeError):
    """Bad command-line input; the message is one line a person can act on."""


def add_command(sub, name: str, help: str, run: Callable, structure: bool = True) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help, description=help)
    if structure:
        p.add_argument("structure", metavar="STRUCTURE",
                       help="catalog name (see `tensdrake list`) or a path to a tensegrity YAML file")
    p.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    p.set_defaults(func=run)
    return p


def add_output(p: argparse.ArgumentParser, flag: str, directory: bool, help: str, suffixes: tuple[str, ...] = (),
               required: bool = False, metavar: str | None = None) -> None:
    """An output path option (a directory or a file). ``main`` checks that it can be written before the
    command runs (:func:`check_outputs`), so a long run never ends in 'cannot write'."""
    dest = flag.lstrip("-").replace("-", "_")
    p.add_argument(flag, dest=dest, required=required, help=help,
                   metavar=metavar or ("DIR" if directory else "FILE" + (suffixes[0] if suffixes else "")))
    p.set_defaults(_outputs=[*(p.get_default("_outputs") or []), (dest, flag, directory, tuple(suffixes))])


def check_outputs(args: argparse.Namespace) -> None:
    for dest, flag, directory, suffixes in getattr(args, "_outputs", None) or ():
        path = getattr(args, dest, None)
        if path:
            check_writable(path, flag, directory, suffixes)


def load_structure(name: str) -> Tensegrity:
    return catalog.load(name)


def same_structure(scenario_structure: str, structure: str, what: str) -> None:
    """Refuse a scenario that runs another structure than STRUCTURE: its motion, loop cables and bodies are
    that structure's. ``what`` names the scenario (``--scenario FILE``, ``--preset NAME``)."""
    from tensdrake.diagrams.scenario import same_structure as same
    if not same(scenario_structure, structure):
        raise CLIError(f"{what} runs structure {scenario_structure!r}, not {structure!r}: name that structure, "
                       "or copy the scenario and change its 'structure'")


def scenario_structure(args) -> None:
    """``--scenario FILE`` (when given) read now, and refused when it runs another structure than STRUCTURE."""
    if getattr(args, "scenario", None):
        from tensdrake.diagrams.scenario import load_scenario
        same_structure(load_scenario(args.scenario).structure, args.structure, f"--scenario {args.scenario}")


def emit(args, data: dict[str, Any], text: Callable[[dict[str, Any]], str]) -> None:
    """Print ``data`` as JSON with --json, else the human-readable ``text(data)``."""
    print(to_json(data) if args.json else text(data))


def warn(command: str, message: str) -> None:
    """Something the user should know that is not an error (a result that contradicts the experiment's
    purpose, a setting outside what the run covers): one line on stderr, the command goes on."""
    print(f"tensdrake {command}: warning: {message}", file=sys.stderr)


def parse_floats(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise CLIError(f"{what}: expected comma-separated numbers, got {text!r}") from None


def cable_numbers(model: Tensegrity, text: str, flag: str) -> list[int]:
    """1-based numbers of the cables listed in ``text``, comma-separated: numbers, ranges (``7-12``, both
    ends included) or names; no repeats."""
    return checks.cable_numbers(text.split(","), [c.name for c in model.cables], flag, CLIError)


class sweep_errors:
    """Context manager: a sweep's failures as one-line CLI errors naming the scheduler or the failed run
    (a bad setting, a TensdrakeError, passes through as it is)."""

    def __init__(self, scheduler: str | None, what: str):
        self.scheduler, self.what = scheduler, what

    def __enter__(self):
        return self

    def __exit__(self, kind, e, tb):
        from ..sweep import SweepError
        if e is None or isinstance(e, TensdrakeError):
            return False
        if isinstance(e, ImportError):
            raise CLIError(f"--scheduler: {e}") from None
        if isinstance(e, (OSError, TimeoutError)):
            raise CLIError(f"--scheduler {self.scheduler}: cannot reach it ({e})") from None
        if isinstance(e, SweepError):
            raise CLIError(f"a run of the {self.what} failed: {e}") from None
        return False

