"""docs/cli.md's command-line reference is the one the parser prints (generated, so it cannot drift)."""

from pathlib import Path

from tensdrake.cli import build_parser, reference

PAGE = Path(__file__).resolve().parents[1] / "docs" / "cli.md"


def test_cli_reference_page_is_current():
    block = reference.readme_block(PAGE.read_text())
    assert block is not None, f"docs/cli.md lacks the {reference.BEGIN!r} block"
    assert block == reference.markdown(), "docs/cli.md is stale: run python -m tensdrake.cli.reference --update"


def test_reference_names_every_command_and_flag():
    text = reference.markdown()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        assert f"**`{name}`**" in text
        for a in p._actions:
            for flag in a.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}" in text or f", {flag}" in text, f"{name} {flag} missing"
