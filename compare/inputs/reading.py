"""Reading what users hand the suite (scenario, sweep and tolerance files; output places) so that
every failure is one clear ``ParameterError`` naming the file, never a traceback."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ddxval.errors import ParameterError


def read_toml(path: str | Path, what: str) -> dict[str, object]:
    """The TOML document of ``path`` (a ``what`` file, for the messages).

    Raises:
        ParameterError: naming the file, if it is missing, a directory, unreadable, not UTF-8
            text, or not valid TOML.
    """
    text = read_text(path, what, "in TOML")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError("TOML syntax", str(error), "valid TOML 1.0", str(path)) from error


def read_text(path: str | Path, what: str, form: str = "") -> str:
    """The text of ``path`` (a ``what`` file ``form``, for the messages); ``ParameterError``
    naming the file if it is missing, a directory, unreadable or not UTF-8 text."""
    path = Path(path)
    where = str(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError as error:
        raise ParameterError("file", where, f"an existing {what} file", where) from error
    except IsADirectoryError as error:
        raise ParameterError("file", where, f"a {what} file, not a directory", where) from error
    except OSError as error:
        raise ParameterError(
            "file", where, f"a readable {what} file ({error.strerror})", where
        ) from error
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        allowed = f"UTF-8 text (a {what} file{' ' + form if form else ''})"
        raise ParameterError(
            "encoding", f"undecodable byte at offset {error.start}", allowed, where
        ) from error


def output_directory(path: str | Path, what: str) -> Path:
    """``path`` as a directory to write into: created if missing, refused if it is a file."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(what, str(path), "a directory (this is an existing file)", str(path))
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ParameterError(
            what, str(path), f"a directory that can be created ({error.strerror})", str(path)
        ) from error
    return path


PACKAGE_ROOT = Path(__file__).resolve().parents[2]
"""The directory holding the project's packages (the repository, for an editable install)."""


def display_path(path: str | Path) -> str:
    """``path`` as results and reports show it: relative to the package root when inside it
    (so a report does not carry the machine's directories), else as given."""
    path = Path(path)
    try:
        return path.resolve().relative_to(PACKAGE_ROOT).as_posix()
    except ValueError:
        return str(path)
