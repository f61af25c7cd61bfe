"""The output directory of ``ddxval run``, replaced as a whole: a run never leaves a new bundle
beside an old report, and a kill at any moment leaves the previous bundle or the new one.

Everything a run writes (the bundle, the report, the recording, the screenshot) is built in a
staging directory ``<out>/.run-*/``, created before anything is simulated (so an output place
that cannot be written fails at once). When all of it is written it is installed: the previous
run's report, recording and screenshot are moved into the staging directory, the bundles are
swapped in one step (``ddxval.files.replace_directory``), and the new report, recording and
screenshot are moved in. Killed at any point, the directory holds one bundle, whole, and only
products made from it (each names its bundle's id, ``compare.bundle.BUNDLE_ID``), or none yet;
the next run removes what a killed one left staged. One run at a time writes a directory
(``.run.lock``).
"""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ddxval.errors import ParameterError
from ddxval.files import replace_directory

BUNDLE = "bundle"
REPORT = "report"
RECORDING = "ddxval.rrd"
SCREENSHOT = "rerun_viewer.png"
DERIVED = (REPORT, RECORDING, SCREENSHOT)
"""What a run makes from its bundle, replaced with it."""
STAGE_PREFIX = ".run-"
LOCK = ".run.lock"


@contextmanager
def staged_output(out: Path) -> Iterator[Path]:
    """A staging directory in ``out`` to write the run's products into; installed in ``out``
    when the block succeeds, deleted either way (module docstring).

    Raises:
        ParameterError: if ``out`` cannot be written (before the block runs).
        BlockingIOError: if another run is writing ``out``.
    """
    try:
        handle = open(out / LOCK, "a")
    except OSError as error:
        raise ParameterError("--out", str(out), f"a directory this user can write "
                             f"({error.strerror})", str(out)) from error  # fmt: skip
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as error:
            raise BlockingIOError(error.errno, "another ddxval run is writing here",
                                  str(out)) from error  # fmt: skip
        _clean_up(out)
        stage = Path(tempfile.mkdtemp(dir=out, prefix=STAGE_PREFIX))
        try:
            yield stage
            install(stage, out)
        finally:
            shutil.rmtree(stage, ignore_errors=True)


def install(stage: Path, out: Path) -> None:
    """Move the run staged in ``stage`` into ``out``; the previous products go into ``stage``."""
    old = stage / "old"
    old.mkdir()
    for name in DERIVED:
        if (out / name).exists() or (out / name).is_symlink():
            os.replace(out / name, old / name)
    replace_directory(stage / BUNDLE, out / BUNDLE, old / BUNDLE)
    for name in DERIVED:
        if (stage / name).exists():
            os.replace(stage / name, out / name)


def _clean_up(out: Path) -> None:
    """Remove what killed runs left staged; a previous bundle caught between two renames (on a
    system without an atomic exchange) is put back first."""
    for stage in sorted(out.glob(f"{STAGE_PREFIX}*")):
        kept = stage / "old" / BUNDLE
        if kept.is_dir() and not (out / BUNDLE).exists():
            os.replace(kept, out / BUNDLE)
        shutil.rmtree(stage, ignore_errors=True)
