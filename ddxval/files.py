"""Writing outputs so that a crash never leaves a half-written file or directory: build under a
temporary name beside the target, then rename it into place (atomic on one filesystem).

The one place the project does this: ``atomic_file`` (a path to write, renamed when the block
succeeds), ``write_bytes_atomically`` and ``save_figure`` on top of it, and ``atomic_directory``
for whole output directories (a report, a results bundle).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FILE_MODE = 0o644
"""Permissions of written files (temporary files start private)."""
DIR_MODE = 0o755
"""Permissions of written directories (temporary directories start private)."""


@contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write; renamed to ``path`` if the block succeeds,
    deleted if it raises (an earlier ``path`` is then untouched)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and a rename; returns the path."""
    with atomic_file(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def save_figure(fig: Figure, path: str | Path, dpi: float = 100) -> Path:
    """Render a matplotlib figure in the format of ``path``'s suffix and write it atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # here: matplotlib loads slowly

    path = Path(path)
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.removeprefix(".") or "png", dpi=dpi)
    return write_bytes_atomically(path, buffer.getvalue())


RENAME_EXCHANGE = 2
"""renameat2(2)'s flag: swap two paths in one step (Linux 3.15+, most local file systems)."""
AT_FDCWD = -100


def _renameat2() -> object | None:
    libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    call = getattr(libc, "renameat2", None)
    if call is not None:
        call.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                         ctypes.c_uint]  # fmt: skip
    return call


_RENAMEAT2 = _renameat2()


def exchange(a: str | Path, b: str | Path) -> bool:
    """Swap the existing paths ``a`` and ``b`` atomically; False where the system cannot (the
    caller then renames in two steps)."""
    if _RENAMEAT2 is None:
        return False
    result = _RENAMEAT2(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE)  # type: ignore[operator]
    if result == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def replace_directory(new: str | Path, path: str | Path, trash: str | Path) -> None:
    """Put directory ``new`` at ``path``; whatever was at ``path`` ends up at ``trash`` (which
    must not exist), for the caller to delete. With an atomic exchange ``path`` is never
    missing; without one, a crash between the two renames leaves the old one at ``trash``."""
    path, trash = Path(path), Path(trash)
    if not path.exists():
        os.replace(new, path)
        return
    if exchange(new, path):
        os.replace(new, trash)
        return
    os.replace(path, trash)
    os.replace(new, path)


@contextmanager
def atomic_directory(path: str | Path) -> Iterator[Path]:
    """A temporary directory beside ``path`` to fill; it replaces ``path`` (and whatever was
    there) if the block succeeds, and is deleted if it raises.

    The two are swapped in one step where the system can (``exchange``); elsewhere, between
    the two renames the earlier directory sits in ``.<name>.old-*/``: a crash exactly there
    leaves it in that directory rather than deleting it.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(20, "an existing file is in the way of a directory", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    built = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.tmp-"))
    try:
        yield built
        os.chmod(built, DIR_MODE)
        if not path.exists():
            os.replace(built, path)
            return
        trash = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.old-"))
        replace_directory(built, path, trash / path.name)
        shutil.rmtree(trash)
    finally:
        shutil.rmtree(built, ignore_errors=True)
