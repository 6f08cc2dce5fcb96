"""A self-contained report folder: ``index.html`` with sections, tables, figures and linked files.

The page works offline (no external scripts, fonts or styles: everything is in the folder), and the
folder is written complete or not at all: it is assembled in a temporary sibling and renamed into
place, so an interrupted run never leaves a half report behind a good name.

    rep = Report("tensdrake demo")
    sec = rep.section("Tracking", "CTC alone, no disturbance.")
    sec.table([{"quantity": "max error", "value": 1.2e-3}], units={"value": "m"})
    sec.figure(fig, "tracking.png", "Task-space error (Figs. 54-55)")
    sec.file("scenario.yaml", text)              # a file shipped with the report, linked
    sec.embed("replay.html", html, "Meshcat replay")
    rep.write("out/demo")
"""

from __future__ import annotations

import datetime
import html
import io
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

_CSS = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { border-bottom: 2px solid #335; padding-bottom: .2em; }
h2 { margin-top: 2em; color: #335; }
table { border-collapse: collapse; margin: 1em 0; font-size: 90%; }
th, td { border: 1px solid #bbb; padding: .25em .6em; text-align: right; }
th { background: #eef; } td.text, th.text { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption, .caption { font-size: 90%; color: #555; }
iframe { width: 100%; height: 600px; border: 1px solid #ccc; }
.note { background: #fff8e0; border-left: 4px solid #e0b000; padding: .4em .8em; }
code, pre { background: #f4f4f4; }
"""


def number(x: float, digits: int = 4) -> str:
    """A number as a reader wants it in a table: ``digits`` significant digits in plain notation from 0.001
    to a million (31280 and 4179 alike, not 3.128e+04 beside 4179), scientific outside that range."""
    if x == 0 or not math.isfinite(x):
        return "0" if x == 0 else str(x)
    mag = math.floor(math.log10(abs(x)))
    if -3 <= mag < 6:
        decimals = digits - 1 - mag
        text = f"{round(x, decimals):.{max(decimals, 0)}f}"
        return text.rstrip("0").rstrip(".") if "." in text else text
    mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


NOTHING = "\u2013"   # an en dash: a cell that has no value (not 'None')


def _fmt(v) -> str:
    if v is None:
        return NOTHING
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return number(v)
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    return str(v)


def sentence(text: str) -> str:
    """A paragraph starts with a capital letter (a sentence built from a lower-case fragment included)."""
    return text[:1].upper() + text[1:]


@dataclass
class Section:
    title: str
    intro: str = ""
    _parts: list[str] = field(default_factory=list)
    _files: dict[str, bytes] = field(default_factory=dict)

    def text(self, paragraph: str, note: bool = False) -> "Section":
        cls = ' class="note"' if note else ""
        self._parts.append(f"<p{cls}>{html.escape(sentence(paragraph))}</p>")
        return self

    def table(self, rows: list[dict], columns: list[str] | None = None, units: dict[str, str] | None = None,
              caption: str = "") -> "Section":
        """Rows of {column: value}; ``units`` label the column heads, e.g. {"error": "mm"}."""
        if not rows:
            return self.text(f"{caption}: no rows" if caption else "no rows")
        columns = columns or list(dict.fromkeys(k for r in rows for k in r))
        units = units or {}

        def cls(v):
            return "" if isinstance(v, (int, float)) and not isinstance(v, bool) else ' class="text"'

        head = "".join(f"<th{cls(rows[0].get(c, ''))}>{html.escape(c)}"
                       + (f" ({html.escape(units[c])})" if c in units else "") + "</th>" for c in columns)
        body = "".join("<tr>" + "".join(f"<td{cls(r.get(c, ''))}>{html.escape(_fmt(r.get(c, '')))}</td>"
                                        for c in columns) + "</tr>" for r in rows)
        cap = f"<caption class=\"caption\">{html.escape(caption)}</caption>" if caption else ""
        self._parts.append(f"<table>{cap}<tr>{head}</tr>{body}</table>")
        return self

    def figure(self, fig, name: str, caption: str, dpi: int = 110) -> "Section":
        """A matplotlib figure saved as ``name`` (PNG) in the report folder (and closed)."""
        import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib is heavy: loaded when a figure is drawn
        if not name.endswith(".png"):
            raise ValueError(f"figure {name!r}: figures are written as .png")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        plt.close(fig)
        return self.image(name, buf.getvalue(), caption)

    def image(self, name: str, png: bytes, caption: str) -> "Section":
        """A PNG already rendered (e.g. by an experiment's own plots), shipped and shown."""
        if not name.endswith(".png"):
            raise ValueError(f"image {name!r}: images are shipped as .png")
        self._files[name] = png
        self._parts.append(f'<figure><img src="{html.escape(name)}" alt="{html.escape(caption)}">'
                           f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        return self

    def file(self, name: str, content: str | bytes, label: str | None = None) -> "Section":
        """A file shipped in the report folder and linked from the page."""
        self._files[name] = content.encode() if isinstance(content, str) else content
        self._parts.append(f'<p><a href="{html.escape(name)}">{html.escape(label or name)}</a></p>')
        return self

    def embed(self, name: str, content: str | bytes, caption: str) -> "Section":
        """An HTML page of its own (e.g. a Meshcat replay), shipped, framed in the page and linked."""
        self._files[name] = content.encode() if isinstance(content, str) else content
        self._parts.append(f'<figure><iframe src="{html.escape(name)}" title="{html.escape(caption)}"></iframe>'
                           f'<figcaption>{html.escape(caption)} (<a href="{html.escape(name)}">open alone</a>)'
                           f"</figcaption></figure>")
        return self

    def facts(self, data: dict, caption: str = "", units: dict[str, str] | None = None) -> "Section":
        """A two-column table of named values (nested mappings flattened to ``outer: inner``), numbers
        formatted as in :meth:`table`: settings and figures a reader looks up, never raw JSON."""
        rows = [{"quantity": k + (f" ({units[k]})" if units and k in units else ""), "value": v}
                for k, v in _flatten(data)]
        return self.table(rows, caption=caption)


def _flatten(data: dict, prefix: str = ""):
    for k, v in data.items():
        key = f"{prefix}{k}".replace("_", " ")
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}: ")
        else:
            yield key, v


def provenance() -> dict:
    """When and from what a report was made: the date (UTC), the git commit of the tensdrake checkout
    (None when installed from a package; ``local_changes`` if the checkout differs from it) and the
    versions of tensdrake and the packages its numbers depend on."""
    versions = {}
    for pkg in ("tensdrake", "drake", "numpy", "scipy", "control", "slycot", "numba", "matplotlib"):
        try:
            versions[pkg] = version(pkg)
        except PackageNotFoundError:
            versions[pkg] = None
    here = Path(__file__).resolve().parent
    commit, changed = None, None
    try:
        commit = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip() or None
        changed = bool(subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                                      capture_output=True, text=True, timeout=10, check=True).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "commit": commit, "local_changes": changed, "versions": versions}


def provenance_line(p: dict) -> str:
    commit = ("not a git checkout" if p["commit"] is None else
              f"commit {p['commit'][:12]}{' with local changes' if p['local_changes'] else ''}")
    v = p["versions"]
    return (f"Made {p['date']} from tensdrake {v.get('tensdrake')} ({commit}), "
            + ", ".join(f"{k} {x}" for k, x in v.items() if k != "tensdrake" and x) + ".")


class Report:
    def __init__(self, title: str, subtitle: str = "", made: dict | None = None):
        """``made``: :func:`provenance` of the run, shown under the title."""
        self.title, self.subtitle, self.made = title, subtitle, made
        self.sections: list[Section] = []

    def section(self, title: str, intro: str = "") -> Section:
        s = Section(title, intro)
        self.sections.append(s)
        return s

    def html(self) -> str:
        toc = "".join(f'<li><a href="#s{i}">{html.escape(s.title)}</a></li>' for i, s in enumerate(self.sections))
        body = "".join(f'<h2 id="s{i}">{html.escape(s.title)}</h2>'
                       + (f"<p>{html.escape(sentence(s.intro))}</p>" if s.intro else "") + "".join(s._parts)
                       for i, s in enumerate(self.sections))
        sub = f"<p>{html.escape(sentence(self.subtitle))}</p>" if self.subtitle else ""
        if self.made:
            sub += f'<p class="caption">{html.escape(provenance_line(self.made))}</p>'
        return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(self.title)}"
                f"</title><style>{_CSS}</style></head><body><h1>{html.escape(self.title)}</h1>{sub}"
                f"<ul>{toc}</ul>{body}</body></html>")

    def write(self, out_dir: str | os.PathLike) -> Path:
        """Write ``out_dir/index.html`` and every file, atomically: the folder appears complete or not at
        all (an existing folder is replaced only once the new one is whole). Returns index.html's path."""
        out = Path(out_dir)
        names = [n for s in self.sections for n in s._files]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup or "index.html" in names:
            raise ValueError(f"report: file names used twice: {dup or ['index.html']}")
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
        try:
            for s in self.sections:
                for name, data in s._files.items():
                    (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                    (tmp / name).write_bytes(data)
            (tmp / "index.html").write_text(self.html(), encoding="utf-8")
            os.chmod(tmp, 0o755)
            if out.exists():
                old = out.with_name(f".{out.name}.old")
                shutil.rmtree(old, ignore_errors=True)
                out.rename(old)
                tmp.rename(out)
                shutil.rmtree(old, ignore_errors=True)
            else:
                tmp.rename(out)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return out / "index.html"
