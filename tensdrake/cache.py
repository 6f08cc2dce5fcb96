"""A disk cache for arrays that take seconds to compute and never change for the same inputs (the CTC's
reference tables: a Newton solve per grid time), shared by processes (a test run's workers, a sweep).

:func:`arrays` returns ``compute()``'s dict of arrays, from ``<cache>/<name>-<key hash>.npz`` when an
earlier process wrote it. The key is the text of every input (the caller's, plus the source of the
modules that compute it and the versions of numpy and drake), so a changed input or a changed formula
is a new file, never a stale one. Writers take a file lock, so concurrent processes compute once and
the others wait and read; a file is written whole or not at all (a temporary file renamed).

The folder is ``$TENSDRAKE_CACHE`` if set (``off`` switches the cache off), else
``$XDG_CACHE_HOME/tensdrake`` or ``~/.cache/tensdrake``. A folder that cannot be written means no
cache, not an error.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from .io import package_versions

try:   # a lock between processes where the platform has one (Linux, macOS)
    import fcntl
except ImportError:  # pragma: no cover - Windows: no lock, the writes stay atomic
    fcntl = None


def folder() -> Path | None:
    """The cache folder, or None when the cache is off."""
    given = os.environ.get("TENSDRAKE_CACHE")
    if given is not None:
        return None if given.strip().lower() in ("", "off", "0", "none") else Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tensdrake"


def source_text(*modules) -> str:
    """The source of ``modules`` (part of a key: a changed formula is a changed key)."""
    return "\n".join(inspect.getsource(m) for m in modules)


def _read(path: Path) -> dict | None:
    try:
        with np.load(path, allow_pickle=False) as d:
            return {k: d[k] for k in d.files}
    except (OSError, ValueError, EOFError):
        return None


def arrays(name: str, key: str, compute: Callable[[], dict]) -> dict:
    """``compute()`` (a dict of numpy arrays), or the same dict as an earlier call with this ``name`` and
    ``key`` (any text that determines the result) wrote it to the cache folder."""
    where = folder()
    digest = hashlib.sha256("\n".join([key, repr(sorted(package_versions(("numpy", "drake")).items()))]).encode())
    path = None if where is None else where / f"{name}-{digest.hexdigest()[:32]}.npz"
    if path is None:
        return compute()
    if path.exists():
        cached = _read(path)
        if cached is not None:
            return cached
    try:
        where.mkdir(parents=True, exist_ok=True)
        lock = open(path.with_suffix(".lock"), "a")
    except OSError:                            # an unwritable folder: no cache
        return compute()
    with lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)   # released when the file closes
        if path.exists():                      # another process wrote it while this one waited
            cached = _read(path)
            if cached is not None:
                return cached
        out = compute()
        tmp = None
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".npz", dir=where)
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **out)
            os.replace(tmp, path)
        except OSError:                        # a full disk: the result without the cache
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)
        return out
