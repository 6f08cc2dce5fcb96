"""Fail the build on a relative link or image of the built HTML site that points nowhere.

Sphinx checks cross-references between pages; this checks what they become, plus raw HTML links and
images, after the site is written: every ``href``/``src`` without a scheme must name a file of the
output (and, with ``#anchor``, an ``id`` in it). External links are not fetched (the build must not need
the network).
"""

from __future__ import annotations

import html
import posixpath
import re
from pathlib import Path
from urllib.parse import unquote, urlsplit

from sphinx.util import logging

logger = logging.getLogger(__name__)


LINK = re.compile(r"<(?:a|link|img|script)\b[^>]*?\s(?:href|src)=\"([^\"]*)\"", re.I)
ID = re.compile(r"\sid=\"([^\"]*)\"")


class _Links:
    """The links and ids of one page (regular expressions: a page may embed megabytes of a replay's
    script, which an HTML parser walks slowly; an embedded document's quotes are escaped, so its links
    are not taken for the page's)."""

    def __init__(self, text: str):
        self.links = [html.unescape(x) for x in LINK.findall(text)]
        self.ids = set(ID.findall(text))


def _parse(path: Path) -> _Links:
    return _Links(path.read_text(encoding="utf-8", errors="replace"))


def broken_links(outdir: Path, skip: tuple[str, ...] = ("_static/", "_sources/", "demo/")) -> list[str]:
    """'page: link' for every relative link of the HTML files under ``outdir`` that does not resolve."""
    outdir = Path(outdir)
    pages = {p: None for p in outdir.rglob("*.html") if not str(p.relative_to(outdir)).startswith(skip)}
    cache: dict[Path, _Links] = {}
    bad = []
    def parsed(path: Path) -> _Links:
        if path not in cache:
            cache[path] = _parse(path)
        return cache[path]

    for page in pages:
        links = parsed(page)
        for link in links.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:", "data:")):
                continue
            target = page if not parts.path else \
                Path(posixpath.normpath(posixpath.join(page.parent.as_posix(), unquote(parts.path))))
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                bad.append(f"{page.relative_to(outdir)}: {link}")
                continue
            if parts.fragment and target.suffix == ".html":
                ids = parsed(target).ids
                if unquote(parts.fragment) not in ids:
                    bad.append(f"{page.relative_to(outdir)}: {link} (no such anchor)")
    return bad


def _check(app, exception):
    if exception is not None or app.builder.format != "html":
        return
    for item in broken_links(Path(app.outdir)):
        logger.warning(f"broken local link: {item}", type="local_links")


def setup(app):
    app.connect("build-finished", _check)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
