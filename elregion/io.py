"""Output files: checked before a run starts, written atomically.

Every file elregion writes goes through :func:`atomic_path`: the content is written to a temporary
file in the destination folder and renamed onto the destination only when complete, so an
interrupted or failed run never leaves a partial JSON, NPZ, HTML or PNG behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from elregion.exceptions import InvalidOutputPath

__all__ = ["atomic_path", "check_output_path", "write_json"]


def check_output_path(path: str | os.PathLike[str] | None, *, what: str = "output",
                      directory: bool = False) -> Path | None:
    """Check that ``path`` can be written, before any work starts.

    Args:
        path: Destination file (or folder when ``directory``); ``None`` or ``"-"`` (standard
            output) pass unchecked.
        what: What the file is, for the message (``--json``, ``--html``, ...).
        directory: ``path`` is a folder that will be created if its parent exists.

    Raises:
        InvalidOutputPath: The folder is missing or not writable, or the path is a folder.
    """
    if path is None or str(path) == "-":
        return None
    p = Path(path)
    if directory:
        if p.exists() and not p.is_dir():
            raise InvalidOutputPath(f"{what} {p} exists and is not a folder")
        parent = p if p.is_dir() else p.parent
    else:
        if p.is_dir():
            raise InvalidOutputPath(f"{what} {p} is a folder; give a file name")
        parent = p.parent
    parent = parent if str(parent) else Path(".")
    if not parent.is_dir():
        raise InvalidOutputPath(f"{what} {p}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InvalidOutputPath(f"{what} {p}: folder {parent} is not writable")
    try:  # permissions can lie (root, read-only mounts): try it
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as e:
        raise InvalidOutputPath(f"{what} {p}: folder {parent} is not writable ({e.strerror})"
                                ) from None
    return p


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` if the block succeeds.

    On any exception (KeyboardInterrupt included) the temporary file is removed and ``path`` is
    left as it was.
    """
    dest = Path(path)
    suffix = dest.suffix if suffix is None else suffix
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".part{suffix}",
                                    dir=dest.parent if str(dest.parent) else ".")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the usual permissions of a new file.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically, or to standard output for ``-``."""
    text = json.dumps(data, indent=2, allow_nan=False, default=_json_default) + "\n"
    if str(path) == "-":
        import sys

        sys.stdout.write(text)
        sys.stdout.flush()
        return
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")
