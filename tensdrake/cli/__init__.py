"""The ``tensdrake`` command line. Every command takes ``--json`` and prints its figures as JSON.

Commands live in ``tensdrake/cli/cmd_<name>.py``; each defines ``register(subparsers)``. They are
found here by name, so adding a command touches only its own file. Commands that simulate or
linearise import ``diagrams`` lazily (the one place where ``tensdrake`` reaches up the layers).

Bad input ends with one line on stderr and exit code 2, never a traceback. Output paths declared with
:func:`~tensdrake.cli.common.add_output` are checked for writability before the command runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import sys
import warnings

from ..errors import TensdrakeDeprecation, TensdrakeError
from .common import check_outputs

# A value that starts like a negative number (-1, -1e-4, -.5, -inf, -nan, -1,2) is a value, not a
# flag: argparse's own pattern misses the exponent form and would say "expected one argument" for
# `--time-step -1e-4`, hiding the real reason (a negative step), which the command then names.
NEGATIVE_NUMBER = re.compile(r"^-(\.?\d|inf|nan)", re.IGNORECASE)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (exit 2), like every other bad input, and
    negative numbers are accepted in value position."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def parse_known_args(self, args=None, namespace=None):
        ns, extras = super().parse_known_args(args, namespace)
        if not hasattr(ns, "_prog"):      # the innermost (sub)command parsed first: its name is kept
            ns._prog = self.prog
        return ns, extras

    def parse_args(self, args=None, namespace=None):
        """As argparse's, but an argument the command does not take is said by that command, with its help."""
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            prog = getattr(ns, "_prog", self.prog)
            self.exit(2, f"{prog}: error: unrecognized arguments: {' '.join(extras)} (see {prog} --help)\n")
        return ns


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        drake = version("drake")
    except PackageNotFoundError:  # pragma: no cover - drake is a dependency
        drake = "not installed"
    return f"tensdrake {version('tensdrake')} (drake {drake}, Python {sys.version.split()[0]})"


DESCRIPTION = ("tensdrake: tensegrity structures and their vibration control in Drake. Every command takes "
               "--json and prints its figures as JSON.")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="tensdrake", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    pkg = sys.modules[__name__]
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("cmd_"):
            importlib.import_module(f"{__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        # a deprecated setting still works: one line saying what to write instead
        warnings.showwarning = lambda message, category, *rest, **kw: _note(args.command, message, category, *rest)
        return _run(args)


def _note(command, message, category, *rest):
    if issubclass(category, TensdrakeDeprecation):
        print(f"tensdrake {command}: note: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, *rest[:2]))


def _run(args) -> int:
    try:
        check_outputs(args)   # an unwritable output fails now, not after a long run
        code = int(args.func(args) or 0)
        sys.stdout.flush()
        return code
    except BrokenPipeError:  # e.g. `tensdrake ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except TensdrakeError as e:   # every bad input, the library's and the command line's own
        print(f"tensdrake {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tensdrake {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
