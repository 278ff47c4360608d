"""Atomic file writes (a temp file in the target's folder, then a rename), write errors in one line, and a check
that an output folder takes writes before any work starts."""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path

from pifuzz_rllib.core.errors import PifuzzError, WriteError


def os_errno(e: OSError) -> int | None:
    """The errno of an ``OSError``, also of one raised by pyarrow, which names it only in its message."""
    if e.errno is not None:
        return e.errno
    found = re.search(r"\[errno (\d+)\]", str(e))
    return int(found.group(1)) if found else None


def reason(e: OSError) -> str:
    """What the OS said, without the file name: "No space left on device", "Read-only file system"."""
    n = os_errno(e)  # pyarrow's strerror is its whole message: take the OS's phrase for the errno
    return os.strerror(n) if n is not None else " ".join(str(e).split()) or type(e).__name__


def write_error(path: str | os.PathLike, e: OSError, what: str = "cannot write") -> WriteError:
    """A one-line ``WriteError`` naming ``path`` and what the OS said (``e`` stays its cause)."""
    error = WriteError(f"{path}: {what}: {reason(e)}")
    error.__cause__ = e
    return error


def _remove_quietly(path: Path) -> None:
    """Remove a temp file if it is there; a failure here (a read-only folder) must not hide the error that
    brought us here."""
    with contextlib.suppress(OSError):
        path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temp path to write; on success it replaces ``path`` in one rename.

    On any error the temp file is removed and ``path`` keeps what it held. An ``OSError`` of the write (a full
    disk, a read-only folder) comes out as a one-line ``WriteError`` naming ``path``, with the ``OSError`` as its
    cause; other errors come out as they are. Removing the temp file never raises in their place.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")  # the suffix kept: writers read it
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        _remove_quietly(tmp)
        raise write_error(path, e) from e
    except BaseException:
        _remove_quietly(tmp)
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def existing_folder(path: str | os.PathLike) -> Path:
    """``path`` if it is a folder, else its nearest ancestor that exists (where creating ``path`` starts)."""
    folder = Path(path).absolute()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def check_writable(folder: str | os.PathLike, probe_bytes: int = 4096) -> None:
    """Refuse in one line (``PifuzzError``: the ``--out`` given is bad input) a folder where a small file cannot be
    created, written, synced and removed (read-only, full, not permitted): a command then fails before its work,
    not after it."""
    folder = Path(folder)
    if not folder.is_dir():
        raise PifuzzError(f"{folder}: not a folder")
    fd, name = -1, None
    try:
        fd, name = tempfile.mkstemp(prefix=".pifuzz-probe-", dir=folder)
        os.write(fd, b"\0" * probe_bytes)
        os.fsync(fd)
    except OSError as e:
        raise PifuzzError(f"{folder}: cannot write there: {reason(e)}") from e
    finally:
        if fd >= 0:
            with contextlib.suppress(OSError):
                os.close(fd)
        if name is not None:
            _remove_quietly(Path(name))
