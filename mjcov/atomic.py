"""Atomic file writes: a temporary file in the target folder, then ``os.replace``.

The one mechanism every writer of checkpoints, results, configs and exports uses, so a
reader never sees a torn file and an interrupted write leaves the old file in place.
Output folders are made here too, with a one-line error when they cannot be.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> Path:
    """Call ``write(f)`` on a temporary file beside ``path``, fsync it, move it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def stale_temporaries(folder: str | os.PathLike, pattern: str) -> list[Path]:
    """The temporary files that atomic_write left in ``folder`` for targets matching
    ``pattern`` (a glob) and whose writer is no longer running: a write killed (SIGKILL,
    power loss) before its clean-up. Writes still going, by any live process, are not
    among them; neither is anything on a system without POSIX process ids."""
    if os.name != "posix":
        return []
    stale = []
    for tmp in Path(folder).glob(f".{pattern}.*.*.tmp"):
        pid = tmp.name.rsplit(".", 3)[1]
        if pid.isdigit() and not _running(int(pid)):
            stale.append(tmp)
    return stale


def _running(pid: int) -> bool:
    """Whether a process with this id exists (it may be another user's)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(text.encode()))


def refuse_file(path: str | os.PathLike, option: str = "--out") -> Path:
    """``path``, unless a file stands where a folder should be: a one-line ValueError."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {path}: this is a file, not a folder; give a folder")
    return path


def make_folder(path: str | os.PathLike, option: str = "--out") -> Path:
    """Create an output folder (and its parents); a one-line ValueError naming ``option``
    and the path when it cannot be (a file in its place, no permission, ...)."""
    path = refuse_file(path, option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{option} {path}: cannot create the folder ({e.strerror or e})") from None
    return path
