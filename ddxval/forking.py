"""Work started in a forked process while this one goes on: for work that holds the GIL (or
would wait for it), so that it runs on another core beside this process's own.

``start_forked(call)`` forks a process that runs ``call`` and sends its value back (pickled
through a pipe), and returns a function that waits for that value. The child sees this
process's memory as it was at the fork, so ``call`` and what it reads are never pickled, only
its value. Fork only where no other thread runs (``can_fork``): a thread that holds a lock at
the fork leaves it held forever in the child. Where the platform cannot fork, ``call`` runs in
this process when its value is first asked for.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import TypeVar

from ddxval.interrupts import sigint_held

Value = TypeVar("Value")


@contextlib.contextmanager
def heap_frozen() -> Iterator[None]:
    """This process' objects moved out of the garbage collector's reach while it forks, and
    back after (``gc.freeze``): a child's collections then never walk what it inherited, which
    they otherwise do page by page, each page they touch copied (a full collection in a child
    forked after a budgeted run took 45 ms, 0.8 ms with the heap frozen)."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def can_fork() -> bool:
    """Whether this process can fork safely: the platform forks, and only this thread runs."""
    return ("fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1)  # fmt: skip


def start_forked(call: Callable[[], Value], what: str = "work") -> Callable[[], Value]:
    """``call`` started in a forked process (module docstring), and a function that waits for
    its value, raising what it raised (called again, it answers the same). The child ignores
    Ctrl-C (it is forked with SIGINT held, so a Ctrl-C at the fork cannot reach it first): this
    process handles it, and the child, a daemon, ends with it. ``what`` names the
    work in the error raised if the child dies without an answer."""
    done: list[tuple[bool, object]] = []
    if not can_fork():

        def run_here() -> Value:
            if not done:
                done.append((True, call()))
            return done[0][1]  # type: ignore[return-value]

        return run_here
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)

    parent = os.getpid()

    def child() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        end_with_parent(parent)
        try:
            send.send((True, call()))
        except BaseException as error:  # handed to the parent, which raises it
            send.send((False, error))

    process = context.Process(target=child, daemon=True)
    # The child is born with SIGINT blocked, and ignores it before unblocking it.
    with sigint_held(), heap_frozen():
        process.start()
    send.close()

    def wait() -> Value:
        if not done:
            try:
                done.append(receive.recv())
            except EOFError:
                why = RuntimeError(f"the process doing the {what} ended with code "
                                   f"{process.exitcode} before it answered")  # fmt: skip
                done.append((False, why))
            finally:
                process.join()
        succeeded, value = done[0]
        if not succeeded:
            raise value  # type: ignore[misc]
        return value  # type: ignore[return-value]

    return wait


_PR_SET_PDEATHSIG = 1
"""Linux's prctl option: the signal a process gets when the thread that made it ends."""


def end_with_parent(parent: int) -> None:
    """End this forked child when ``parent`` ends, killed included (Linux: its parent-death
    signal; elsewhere a daemon child ends only with its parent's normal exit). A child that
    outlived a killed command would keep the files it inherited open, the output directory's
    lock among them, and the next command would find the directory taken."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent ended before the signal was set
        os._exit(1)
