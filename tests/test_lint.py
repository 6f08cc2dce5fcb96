"""The tree stays tidy: ruff passes (pyproject's [tool.ruff]: pycodestyle errors, pyflakes, import order,
imports at the top of a module), the few imports kept inside functions outside the command line each say
why, and no import runs up the layers (diagrams -> systems -> tensdrake)."""

import ast
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("tensdrake", "systems", "diagrams", "tests", "benchmarks", "docs/_ext")
MAX_LAZY = 20    # function-level imports outside tensdrake/cli/ (heavy optional modules, each with its reason)


def _sources(*folders):
    for folder in folders:
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "_build" not in path.parts:
                yield path


def test_ruff_check_passes():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", *FOLDERS], cwd=ROOT,
                          capture_output=True, text=True)
    assert "No module named ruff" not in proc.stderr, "ruff is in the test extra: pip install -e '.[test]'"
    assert proc.returncode == 0, f"ruff check (fix the import order with `ruff check --fix`):\n{proc.stdout[-6000:]}"


def _function_level_imports(path: Path):
    tree = ast.parse(path.read_text())
    found = []

    def walk(node, inside):
        for child in ast.iter_child_nodes(node):
            if inside and isinstance(child, (ast.Import, ast.ImportFrom)):
                found.append(child.lineno)
            walk(child, inside or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))
    walk(tree, False)
    return found


def test_few_lazy_imports_each_with_its_reason():
    lazy = []
    for path in _sources(*FOLDERS):
        rel = path.relative_to(ROOT)
        if rel.parts[:2] == ("tensdrake", "cli"):
            continue
        lines = path.read_text().splitlines()
        lazy += [(f"{rel}:{n}", lines[n - 1]) for n in _function_level_imports(path)]
    unexplained = [where for where, line in lazy if not re.search(r"noqa: [A-Z0-9, ]*PLC0415 - \w", line)]
    assert not unexplained, f"a function-level import says why after '# noqa: PLC0415 - ': {unexplained[:20]}"
    assert len(lazy) <= MAX_LAZY, f"{len(lazy)} function-level imports (at most {MAX_LAZY}): {[w for w, _ in lazy][:40]}"


def test_no_import_runs_up_the_layers():
    """tensdrake (its command line apart) never imports systems or diagrams; systems never imports diagrams."""
    rules = {"tensdrake": ("tensdrake.systems", "tensdrake.diagrams"), "systems": ("tensdrake.diagrams",)}
    offenders = []
    for folder, banned in rules.items():
        for path in _sources(folder):
            rel = path.relative_to(ROOT)
            if rel.parts[:2] == ("tensdrake", "cli"):
                continue
            package = [*(["tensdrake"] if folder != "tensdrake" else []), *rel.parts[:-1]]
            for node in ast.walk(ast.parse(path.read_text())):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):      # a relative import resolved against the package
                    base = ".".join(package[:len(package) - node.level + 1]) if node.level else ""
                    names = [".".join(p for p in (base, node.module or "") if p)]
                offenders += [f"{rel}:{node.lineno} imports {n}" for n in names if n.startswith(banned)]
    assert not offenders, offenders


def test_the_command_lines_help_loads_no_heavy_module():
    """`tensdrake --help` stays quick: building the parser imports none of Drake, scipy, numba, matplotlib,
    python-control (a module-level import in the library path of the parser would)."""
    code = ("import sys\nfrom tensdrake.cli import build_parser\nbuild_parser().format_help()\n"
            "print(' '.join(m for m in ('pydrake', 'scipy', 'numba', 'matplotlib', 'control') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "", f"the parser imported {proc.stdout.strip()}"
