"""The affine recurrence z_k+1 = T z_k + d_k over many steps, taken a block of steps at a time.

The closed-form predictions (``compare.analysis.predict``) step exact discretisations of linear
systems over 10^4-10^5 sample intervals, several Picard passes each. One matrix-vector product
per step in a Python loop was 10 s of the built-in suite's ``ddxval run``; here numpy does
the work in a few large products:

- within a run of steps sharing one transition T, the steps go ``BLOCK`` at a time: from a zero
  start, step i of a block (i = 0 .. BLOCK-1) leaves sum_{m <= i} T^(i-m) d_m, which for all
  blocks at once is one product with the block-Toeplitz matrix of the powers T^0 .. T^(BLOCK-1);
- the state at each block's start then follows the same recurrence one level up, with
  T^BLOCK and the blocks' last zero-start states as its drive, solved the same way;
- each state is T^(i+1) (its block's start) plus its zero-start part.

The result equals stepping one by one but for the order of the sums (the powers are repeated
products): for transitions whose powers stay bounded, as every stable or marginally stable
discretisation's do, it agrees to round-off relative to the states' size.

A transition given as a ``Transition`` keeps its powers and block-Toeplitz matrix (and those of
T^BLOCK, for the level above) from one recurrence to the next: a prediction's Picard passes step
the same few transitions a dozen times or more.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
BLOCK = 16
"""Steps per block: the block product costs BLOCK n^2 per step and the level above one
Python-level step per BLOCK steps; 16 balances them for n of 2-7 states."""


class Transition:
    """A transition matrix T with what a run of steps under it takes, each made on first use
    and kept: its powers T^0 .. T^BLOCK, their block-Toeplitz matrix, and T^BLOCK's own
    (the level of blocks above)."""

    def __init__(self, matrix: Array) -> None:
        self.matrix = matrix

    @cached_property
    def powers(self) -> Array:
        """T^0 .. T^BLOCK, shape (BLOCK + 1, n, n)."""
        return _powers(self.matrix, BLOCK)

    @cached_property
    def toeplitz(self) -> Array:
        """The block-lower-triangular (BLOCK n, BLOCK n) matrix whose block (i, m) is T^(i-m)."""
        return _toeplitz(self.powers)

    @cached_property
    def above(self) -> Transition:
        """T^BLOCK, the transition from one block's start to the next."""
        return Transition(self.powers[BLOCK])


def affine_recurrence(transitions: Sequence[Array | Transition], which: NDArray[np.intp],
                      drive: Array) -> Array:  # fmt: skip
    """z with z_0 = 0 and z_k+1 = transitions[which[k]] z_k + drive[k], shape (N + 1, n).

    Args:
        transitions: the distinct transitions, each an (n, n) matrix or a ``Transition``
            (which keeps what it computed for the next call).
        which: step k's index into ``transitions``, shape (N,).
        drive: step k's drive d_k, shape (N, n).
    """
    n_steps, n = drive.shape
    z = np.zeros((n_steps + 1, n))
    if n_steps == 0:
        return z
    steps = [t if isinstance(t, Transition) else Transition(t) for t in transitions]
    changes = (np.flatnonzero(np.diff(which)) + 1).tolist()
    for lo, hi in zip([0, *changes], [*changes, n_steps], strict=True):
        z[lo + 1 : hi + 1] = _constant_run(steps[int(which[lo])], z[lo], drive[lo:hi])
    return z


def _constant_run(transition: Transition, start: Array, drive: Array) -> Array:
    """z_1 .. z_N of z_k+1 = T z_k + drive[k] from z_0 = ``start``, shape (N, n)."""
    n_steps, n = drive.shape
    if n_steps <= BLOCK:
        states, z, matrix = np.empty_like(drive), start, transition.matrix
        for k in range(n_steps):
            z = matrix @ z + drive[k]
            states[k] = z
        return states
    blocks = -(-n_steps // BLOCK)
    padded = np.zeros((blocks * BLOCK, n))
    padded[:n_steps] = drive  # steps past the end: zero drive, never read back
    powers = transition.powers
    zero_start = padded.reshape(blocks, BLOCK * n) @ transition.toeplitz.T
    zero_start = zero_start.reshape(blocks, BLOCK, n)
    starts = np.empty((blocks, n))
    starts[0] = start
    starts[1:] = _constant_run(transition.above, start, zero_start[:-1, -1])
    states = np.matmul(powers[1:], starts.T).transpose(2, 0, 1) + zero_start  # T^(i+1) z_start
    return states.reshape(blocks * BLOCK, n)[:n_steps]


def _powers(transition: Array, highest: int) -> Array:
    """T^0 .. T^highest, shape (highest + 1, n, n)."""
    powers = np.empty((highest + 1, *transition.shape))
    powers[0] = np.eye(transition.shape[0])
    for i in range(highest):
        powers[i + 1] = transition @ powers[i]
    return powers


def _toeplitz(powers: Array) -> Array:
    """The block-lower-triangular (BLOCK n, BLOCK n) matrix whose block (i, m) is T^(i-m)."""
    size, n = powers.shape[0] - 1, powers.shape[1]
    matrix = np.zeros((size, n, size, n))
    for i in range(size):
        for m in range(i + 1):
            matrix[i, :, m, :] = powers[i - m]
    return matrix.reshape(size * n, size * n)
