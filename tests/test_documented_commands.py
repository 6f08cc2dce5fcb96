"""Every command the README and the documentation pages show in a code block is one the command line takes
as written: its flags, its choices (presets, laws, criteria) and its required arguments (parsed here, not
run; the commands' results are checked by the tests of each command)."""

import re
import shlex
from pathlib import Path

import pytest

from tensdrake.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _commands():
    for page in PAGES:
        if "_build" in page.parts or page.name == "cli.md":      # cli.md: the generated usage lines
            continue
        for block in re.findall(r"```(?:sh|bash|console|shell)?\n(.*?)```", page.read_text(), re.S):
            for line in block.replace("\\\n", " ").splitlines():
                line = line.split(" #")[0].strip()
                if line.startswith("tensdrake ") and "..." not in line:
                    yield page.relative_to(ROOT), line
    # the README's tables of results: each row's command, every alternative of ``a|b`` written out
    for row in (r for r in (ROOT / "README.md").read_text().splitlines() if r.startswith("|")):
        for span in re.findall(r"`(tensdrake [^`]+)`", row):
            if "..." in span:
                continue
            choices = re.findall(r"(\S+(?:\\\|\S+)+)", span)
            for k in range(max((len(c.split("\\|")) for c in choices), default=1)):
                line = span
                for c in choices:
                    options = c.split("\\|")
                    line = line.replace(c, options[min(k, len(options) - 1)])
                yield Path("README.md"), line


COMMANDS = list(_commands())


def test_the_pages_show_commands():
    assert len(COMMANDS) > 30


@pytest.mark.parametrize("page, line", COMMANDS, ids=[f"{p}: {c[:60]}" for p, c in COMMANDS])
def test_a_documented_command_parses_as_written(page, line, capsys):
    argv = shlex.split(line.split(">")[0])[1:]           # a redirection is the shell's
    try:
        build_parser().parse_args(argv)
    except SystemExit:
        pytest.fail(f"{page}: `{line}` is refused: {capsys.readouterr().err.strip()}")
