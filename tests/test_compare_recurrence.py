"""The blocked affine recurrence of the closed-form predictions (``analysis.recurrence``)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ddxval.compare.analysis.recurrence import BLOCK, Transition, affine_recurrence


def test_scalar_geometric_series() -> None:
    # z_k+1 = a z_k + d from z_0 = 0 sums the geometric series z_k = d (1 - a^k) / (1 - a).
    a, d, n = 0.995, 0.3, 5 * BLOCK**2 + 7  # three levels of blocks, and a ragged end
    z = affine_recurrence([np.array([[a]])], np.zeros(n, dtype=np.intp), np.full((n, 1), d))
    k = np.arange(n + 1)
    np.testing.assert_allclose(z[:, 0], d * (1.0 - a**k) / (1.0 - a), rtol=1e-13, atol=0.0)


def test_rotation_keeps_length_and_turns_by_its_angle() -> None:
    # A rotation by phi (marginally stable: its powers never decay) kicked once at step 0 by
    # d0 = (1, 0) holds z_k = (cos (k-1) phi, sin (k-1) phi) for k >= 1.
    phi, n = 0.01, 3000
    rotation = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    drive = np.zeros((n, 2))
    drive[0, 0] = 1.0
    z = affine_recurrence([rotation], np.zeros(n, dtype=np.intp), drive)
    angle = (np.arange(1, n + 1) - 1) * phi
    np.testing.assert_allclose(z[1:], np.column_stack([np.cos(angle), np.sin(angle)]),
                               rtol=0.0, atol=1e-12)  # fmt: skip
    assert not z[0].any()


def _stable(generator: np.random.Generator, n: int) -> np.ndarray:
    """A random transition with spectral radius 0.99."""
    matrix = generator.normal(size=(n, n))
    return 0.99 * matrix / np.max(np.abs(np.linalg.eigvals(matrix)))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 7),
    steps=st.integers(0, 3 * BLOCK**2),
    kinds=st.integers(1, 3),
    switches=st.integers(0, 6),
)
def test_equals_stepping_one_by_one(seed: int, n: int, steps: int, kinds: int,
                                    switches: int) -> None:  # fmt: skip
    # Whatever the runs of equal transitions, the blocks give the definition's states.
    generator = np.random.default_rng(seed)
    transitions = [_stable(generator, n) for _ in range(kinds)]
    which = np.zeros(steps, dtype=np.intp)
    for cut in np.sort(generator.integers(0, max(steps, 1), size=switches)):
        which[cut:] = generator.integers(0, kinds)
    drive = generator.normal(size=(steps, n))
    expected = np.zeros((steps + 1, n))
    for k in range(steps):
        expected[k + 1] = transitions[which[k]] @ expected[k] + drive[k]
    z = affine_recurrence(transitions, which, drive)
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(z, expected, rtol=0.0, atol=1e-12 * scale)


def test_a_kept_transition_gives_the_same_states_as_its_matrix() -> None:
    # What a Transition keeps (its powers, their Toeplitz matrix, T^BLOCK's own) is what a
    # fresh matrix's run computes again: reused over runs of other lengths (one level of
    # blocks, then two, then under BLOCK steps), the states are the matrix's to the bit.
    generator = np.random.default_rng(7)
    matrix = _stable(generator, 3)
    kept = Transition(matrix)
    for steps in (3 * BLOCK + 5, BLOCK**2 + 2 * BLOCK + 1, BLOCK - 1, 3 * BLOCK + 5):
        which = np.zeros(steps, dtype=np.intp)
        drive = generator.normal(size=(steps, 3))
        np.testing.assert_array_equal(affine_recurrence([kept], which, drive),
                                      affine_recurrence([matrix], which, drive))  # fmt: skip
    assert "above" in vars(kept)  # the level above was made, and kept
