"""Atomic file writing: a reader never sees a half-written report, table or chunk.

Content goes to a temporary file in the destination folder (same file system), is
flushed to disk, then :func:`os.replace` puts it in place in one step.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_target(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path``; on success it replaces ``path`` atomically.

    For writers that want a file name (``DataFrame.to_parquet``). The folder is created
    if missing; on an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file name", str(path))
    blocking = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
    if blocking is not None:
        raise NotADirectoryError(errno.ENOTDIR, f"cannot be written: {blocking} is a file, "
                                 "not a folder", str(path))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:  # name the file asked for, not a temporary one or a parent
        raise OSError(exc.errno, f"cannot be written ({exc.strerror})", str(path)) from None
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; give the file normal rights
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def write_atomic(path: str | Path, content: str | bytes, encoding: str = "utf-8") -> Path:
    """Write ``content`` (text or bytes) to ``path`` atomically; returns the path."""
    with atomic_target(path) as tmp:
        if isinstance(content, bytes):
            tmp.write_bytes(content)
        else:
            tmp.write_text(content, encoding=encoding)
    return Path(path)


def html_path(option: str, path: str | Path) -> Path:
    """``path`` as the page to write, checked before any work is done: an ``.html`` (or
    ``.htm``) file name, else an input error naming ``option``."""
    from ..errors import InputError

    if Path(path).suffix.lower() not in (".html", ".htm"):
        raise InputError(option, str(path), "must be an .html file name")
    return Path(path)
