"""Files: tensegrity YAML, and atomic writes (a result is written complete or not at all)."""

from __future__ import annotations

import errno
import json
import os
import re
import tempfile
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import TensdrakeError
from .model import ModelError, Tensegrity


class _Loader(yaml.SafeLoader):
    """PyYAML follows YAML 1.1, where a float needs a dot: ``1e5`` and ``14e-1`` would be strings. Hand-
    written files use that notation all the time, and YAML 1.2 (and every JSON reader) reads it as the
    number it is: so do we."""


_Loader.add_implicit_resolver(   # (add_implicit_resolver copies SafeLoader's table: SafeLoader is unchanged)
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def parse_yaml(text: str):
    """YAML text to plain data, numbers in exponent notation included (``1e5`` is a number).

    Args:
        text: the YAML document.

    Returns:
        The document as dicts, lists, strings and numbers.

    Raises:
        yaml.YAMLError: the text is not valid YAML.
    """
    return yaml.load(text, Loader=_Loader)


def dump_yaml(model: Tensegrity) -> str:
    """A structure as tensegrity YAML text (the schema :func:`load_yaml` reads).

    Args:
        model: the structure.

    Returns:
        The YAML text.
    """
    return yaml.safe_dump(model.to_dict(), sort_keys=False, default_flow_style=None, width=100)


def save_yaml(model: Tensegrity, path: str | os.PathLike) -> None:
    """Write a structure as tensegrity YAML, complete or not at all (:func:`atomic_write`).

    Args:
        model: the structure.
        path: the file to write; its folder is made if missing.
    """
    with atomic_write(path) as f:
        f.write(dump_yaml(model))


def load_yaml(path: str | os.PathLike) -> Tensegrity:
    """Read and validate a tensegrity YAML file.

    Args:
        path: the file (the schema :func:`save_yaml` writes; a cable takes ``rest_length`` in m or
            ``prestress`` in N).

    Returns:
        The validated structure.

    Raises:
        ModelError: the file cannot be read, is not YAML, or breaks a rule of the schema; the message
            names the element and the rule.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ModelError(f"{p}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise ModelError(f"{p}: not a text file (byte {e.start} is not UTF-8): give a tensegrity YAML file") from None
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as e:
        raise ModelError(f"{p}: not valid YAML ({str(e).splitlines()[0]})") from None
    return Tensegrity.from_dict(data, source=str(p))


@contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w"):
    """Write to a temporary file beside ``path`` and rename it into place only on success.

    A result is thus written complete or not at all: an exception inside the ``with`` block leaves
    ``path`` as it was.

    Args:
        path: the file to write; its folder is made if missing.
        mode: the file mode, ``"w"`` (text) or ``"wb"`` (bytes).

    Yields:
        The open temporary file.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a result file gets the usual permissions
    try:
        with os.fdopen(fd, mode) as f:
            yield f
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write data as indented JSON, complete or not at all; numpy arrays and scalars become lists and numbers.

    Args:
        path: the file to write.
        data: dicts, lists, numbers, strings, numpy arrays.
    """
    with atomic_write(path) as f:
        json.dump(data, f, indent=2, default=_json_default)
        f.write("\n")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def to_json(data: Any) -> str:
    """Data as indented JSON text (numpy arrays and scalars as lists and numbers).

    Args:
        data: dicts, lists, numbers, strings, numpy arrays.

    Returns:
        The JSON text.
    """
    return json.dumps(data, indent=2, default=_json_default)


def check_writable(path: str, what: str, directory: bool, suffixes: tuple[str, ...] = ()) -> None:
    """Check, before a long run rather than after it, that an output path can be written.

    Checked: the right suffix, no file where a directory must go (and the reverse), and a folder that can
    really be written (a probe directory made and removed at once, so nothing is left behind; permission
    bits alone say nothing for root or a read-only mount).

    Args:
        path: the output file or directory; it need not exist yet.
        what: the name the message gives it (e.g. the option that gave ``path``).
        directory: ``path`` is a directory (else a file, whose parent folder must be writable).
        suffixes: the accepted file name endings, lower case (empty: any).

    Raises:
        TensdrakeError: one line naming ``what`` when ``path`` cannot be written.
    """
    path = str(path)
    if suffixes and not path.lower().endswith(suffixes):
        raise TensdrakeError(f"{what}: expected a {' or '.join(suffixes)} file, got {path!r}")
    p = Path(path)
    if directory and p.exists() and not p.is_dir():
        raise TensdrakeError(f"{what}: {path!r} exists and is not a directory")
    if not directory and p.is_dir():
        raise TensdrakeError(f"{what}: {path!r} is a directory, not a file")
    target = p if directory else p.parent
    existing = next((a for a in (target, *target.parents) if a.exists()), Path("."))
    if not existing.is_dir():
        raise TensdrakeError(f"{what}: {str(existing)!r} is a file, so {path!r} cannot be made")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".tensdrake-probe-", dir=existing))
    except OSError as e:
        raise TensdrakeError(f"{what}: {path!r} cannot be written: {str(existing)!r} {_refusal(e)}; "
                       f"choose a writable folder") from None


def _refusal(e: OSError) -> str:
    """Why a folder took no new file, in words that fit an existing folder (a pseudo file system such as
    /proc answers 'no such file or directory' for a folder that is there)."""
    if e.errno == errno.EROFS:
        return "is on a read-only file system"
    if e.errno in (errno.EACCES, errno.EPERM):
        return "is not writable (permission denied)"
    if e.errno == errno.ENOSPC:
        return "is on a full disk"
    return "accepts no new files"


def package_versions(packages=("drake", "numpy", "tensdrake")) -> dict:
    """The installed versions of the packages, recorded with every result.

    Args:
        packages: the distribution names.

    Returns:
        {package: installed version}, None for one that is not installed.
    """
    out = {}
    for pkg in packages:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:  # pragma: no cover - all three are installed with tensdrake
            out[pkg] = None
    return out
