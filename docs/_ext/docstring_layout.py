"""Two layouts the source's docstrings use, rendered as meant rather than as reStructuredText reads them.

- An aligned table (``name``, two or more spaces, its meaning; continuation lines indented) becomes a
  literal block, so its columns stay aligned.
- A table with ``===`` borders is shown as laid out too (a literal block: its cells may overflow).
- A bar in prose (``|pole|``, ``a | b``) is a bar, not a substitution reference.
- A numbered list straight after a sentence gets the blank line reStructuredText needs before a list.
"""

import re

ROW = re.compile(r"^(\s*)(``[^`]+``(?: / \S+)?|<?[\w./+|-]+>?(?: / <?[\w./+|-]+>?)?)\s{2,}\S")
BORDER = re.compile(r"^\s*=+(\s+=+)+\s*$")
ITEM = re.compile(r"^\s*\d+\.\s+\S")


def _layout(lines: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(lines):
        if BORDER.match(lines[i]):              # a simple table: shown as laid out (cells may overflow)
            j = i + 1
            while j < len(lines) and not (BORDER.match(lines[j]) and (j + 1 == len(lines) or not lines[j + 1].strip())):
                j += 1
            indent = len(lines[i]) - len(lines[i].lstrip())
            if out and out[-1].strip():
                out.append("")
            out += [" " * indent + "::", ""] + ["    " + line for line in lines[i:j + 1]] + [""]
            i = j + 1
            continue
        m = ROW.match(lines[i])
        if m and not lines[i].lstrip().startswith(("=", "-", "*")):
            indent = len(m.group(1))
            j = i + 1
            while j < len(lines) and lines[j].strip() and (ROW.match(lines[j]) or
                                                           len(lines[j]) - len(lines[j].lstrip()) > indent):
                j += 1
            if j - i >= 2:                      # a table of at least two lines
                if out and out[-1].strip():
                    out.append("")
                out.append(" " * indent + "::")
                out.append("")
                out.extend("    " + line for line in lines[i:j])
                out.append("")
                i = j
                continue
        if ITEM.match(lines[i]) and out and out[-1].strip() and not ITEM.match(out[-1]) \
                and not out[-1].startswith(" " * (len(lines[i]) - len(lines[i].lstrip()) + 1)):
            out.append("")
        out.append(lines[i])
        i += 1
    return out


def _bars(line: str) -> str:
    if line.lstrip().startswith("| "):                       # a line block: leave it
        return line
    parts = line.split("``")
    for k in range(0, len(parts), 2):                         # outside ``literals`` only
        parts[k] = re.sub(r"(?<!\\)\|", r"\\|", parts[k])
    return "``".join(parts)


def _process(app, what, name, obj, options, lines):
    laid = _layout(list(lines))
    literal = False
    for k, line in enumerate(laid):                           # no escapes inside literal blocks
        if line.rstrip().endswith("::"):
            literal = True
            laid[k] = line
            continue
        if literal and line.strip() and not line.startswith((" ", "\t")):
            literal = False
        if not literal:
            laid[k] = _bars(line)
    lines[:] = laid


def setup(app):
    app.connect("autodoc-process-docstring", _process, priority=400)   # before napoleon (500)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
