"""Writing outputs so that a crash never leaves a half-written file: write a temporary file
beside the target, then rename it into place (atomic on one filesystem)."""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

FILE_MODE = 0o644
"""Permissions of written files (temporary files start private)."""


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and a rename; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(data)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_figure(fig: Figure, path: str | Path, dpi: float = 100) -> Path:
    """Render a matplotlib figure in the format of ``path``'s suffix and write it atomically."""
    path = Path(path)
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.removeprefix(".") or "png", dpi=dpi)
    return write_bytes_atomically(path, buffer.getvalue())
