"""The ``ddxval`` command's entry point (also ``python -m ddxval.compare``): Ctrl-C is taken over
before the command's modules are imported.

Importing them (numpy, scipy, MuJoCo, matplotlib, Dask...) takes a second or more, and a Ctrl-C
then used to end the process with Python's KeyboardInterrupt traceback. Here SIGINT is held
while they are imported (``ddxval.interrupts``; a process that an import starts, as MuJoCo's
import runs glfw's version probe, never sees it), and a Ctrl-C that came meanwhile stops the
command as the imports end: one line, exit 130. Once the command has its exit code, Ctrl-C is
given back to the system's default, which ends the process at once and quietly (its work is
done or undone by then; the interpreter's shutdown is all that is left).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

from ddxval.interrupts import EXIT_INTERRUPTED, INTERRUPTED, sigint_held


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ddxval`` command line (``ddxval.compare.cli.main``); its exit code."""
    try:
        with sigint_held():
            from ddxval.compare import cli
        code = cli.main(argv)
        _quiet_from_here()
    except KeyboardInterrupt:
        _quiet_from_here()
        print(INTERRUPTED, file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    return code


def _quiet_from_here() -> None:
    """Ctrl-C ends the process without a word from now on (unless it is ignored: a process
    started with SIGINT ignored keeps ignoring it)."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, signal.SIG_DFL)


if __name__ == "__main__":
    sys.exit(main())
