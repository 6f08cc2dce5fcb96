"""The README's Python example runs as written (it would otherwise drift from the API)."""

import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(capsys):
    text = README.read_text()
    section = text.split("## From Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    # a setting changes by name, and the logged columns say what they are
    assert ".with_(" in code and "dataclasses.replace" not in code and "result.names[" in code
    exec(compile(code, "README.md (From Python)", "exec"), {})
    out = capsys.readouterr().out
    # P_2 at T/2 (ch. 8.1): its w -> z norm is the one `tensdrake plant --plant pa2 --times 1.0` prints
    assert re.search(r"H-inf w -> z: -?\d+\.\d\d dB at \d+\.\d Hz", out)
