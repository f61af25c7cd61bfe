"""Ctrl-C (SIGINT) held off while a command starts processes, so that only the command answers it.

Ctrl-C on a terminal sends SIGINT to every process of the foreground group: the command and
every process it started. The command alone should answer it (stop, keep what is complete, say
one line, exit ``EXIT_INTERRUPTED``); its workers should print no tracebacks of their own, and
lose no result the command is still to collect. Two facts of POSIX make that possible:

- a new process inherits the signal mask of the thread that starts it, and so does a new
  thread; Python never unblocks a signal by itself. A worker started while SIGINT is blocked
  (by ``sigint_held``, or from a thread created inside it) never sees a Ctrl-C;
- a blocked signal waits (it is pending) and is delivered as soon as it is unblocked, where an
  ignored one (``SIG_IGN``) is discarded: holding SIGINT delays a Ctrl-C that comes meanwhile
  to the end of the block, ignoring it would lose it.

A process started with SIGINT ignored (a shell's ``command &`` without job control, ``nohup``
and the like) keeps ignoring it: that is its caller's choice, which Python keeps as well.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

EXIT_INTERRUPTED = 130
"""The exit code of a command stopped by Ctrl-C (128 + SIGINT, as a shell reports it)."""
INTERRUPTED = "ddxval: interrupted"
"""The one line the ``ddxval`` command says when Ctrl-C stopped it."""


@contextmanager
def sigint_held() -> Iterator[None]:
    """SIGINT blocked in the calling thread while the block runs: the threads and processes
    started meanwhile from it (and theirs, at any depth) keep it blocked for good. On exit the
    thread's previous mask is put back, and a SIGINT that came meanwhile is delivered then
    (Python raises its KeyboardInterrupt as the block ends)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)

