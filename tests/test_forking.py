"""Forked work (``ddxval.forking``): a child's garbage collector keeps off what it inherited."""

from __future__ import annotations

import gc
import subprocess
import sys

from ddxval.forking import heap_frozen

CHILD_FREEZE_COUNT = """
import gc
from ddxval.forking import can_fork, start_forked
assert can_fork(), "a fresh interpreter with one thread forks"
print(gc.get_freeze_count(), start_forked(gc.get_freeze_count)(), gc.get_freeze_count())
"""


def test_the_heap_is_frozen_while_it_forks_and_given_back_after() -> None:
    before = gc.get_freeze_count()
    with heap_frozen():
        assert gc.get_freeze_count() > before + 1000  # this process' objects: modules, tests
    assert gc.get_freeze_count() == before


def test_a_forked_child_holds_what_it_inherited_out_of_its_collections() -> None:
    # In a fresh interpreter (the test process may run other threads, and then does not fork):
    # nothing is frozen before or after the fork in the parent, and in the child everything it
    # inherited is (the imported modules alone are thousands of objects).
    run = subprocess.run([sys.executable, "-c", CHILD_FREEZE_COUNT], capture_output=True,
                         text=True, check=True, timeout=120)  # fmt: skip
    parent_before, child, parent_after = map(int, run.stdout.split())
    assert parent_before == parent_after == 0
    assert child > 1000
