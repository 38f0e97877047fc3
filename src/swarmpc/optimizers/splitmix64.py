"""Keyed, counter-based U(0, 1) draws: SplitMix64 with a key per solve.

Steele, Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014,
doi:10.1145/2660193.2660195 (the generator of Java's ``SplittableRandom``). Its n-th output
from seed ``k`` is ``mix64(k + (n + 1)·γ)``, a function of ``(k, n)`` alone; the double is the
top 53 bits times 2^-53, in [0, 1).

A solve takes one 64-bit key from its own :class:`numpy.random.Generator` (:func:`draw_keys`),
so the streams stay keyed by purpose and position exactly as the generators are (a solve's key
depends on its seed, UAV and step, never on the other problems of the batch). Draw number n of
the solve is ``u(key, n)``: any draw can be formed on its own and in any order. That is why
CGWO uses them for its per-iteration coefficients (r1, r2 of the moves, r3 of the greedy
selection, ``8·P·D + K`` numbers per iteration, 4830 at the defaults): the compiled loops form
each number where they use it (a few integer operations that vectorise; the same formula as
:func:`uniforms`, the tests check them bit for bit)
instead of reading it from an array that numpy's generator filled (about 8 ns a number on the
development machine, more than the moves themselves), and the numpy reference path
(:func:`uniforms`) gets the very same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["GAMMA", "MIX1", "MIX2", "draw_keys", "uniforms"]

GAMMA = np.uint64(0x9E3779B97F4A7C15)
"""SplitMix64's increment, the odd integer nearest 2^64/φ."""
MIX1 = np.uint64(0xBF58476D1CE4E5B9)
"""First multiplier of SplitMix64's finaliser (``mix64``)."""
MIX2 = np.uint64(0x94D049BB133111EB)
"""Second multiplier of SplitMix64's finaliser."""
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_UNIT = 2.0**-53


def draw_keys(rngs: Sequence[np.random.Generator]) -> np.ndarray:
    """One key per generator, shape (A,), uint64: each generator's next 64 random bits."""
    return np.array([rng.integers(0, 2**64, dtype=np.uint64) for rng in rngs], dtype=np.uint64)


def uniforms(keys: np.ndarray, first: int, shape: tuple[int, ...]) -> np.ndarray:
    """Draws ``first, first + 1, ...`` of each key in C order, shape (A, *shape), in [0, 1).

    Row a is ``[u(keys[a], first + j) for j in range(prod(shape))]``, reshaped.
    """
    count = int(np.prod(shape, dtype=np.int64))
    n = np.arange(first + 1, first + 1 + count, dtype=np.uint64)
    # uint64 arithmetic wraps modulo 2^64, as SplitMix64 wants.
    z = keys.astype(np.uint64)[:, None] + n * GAMMA
    z ^= z >> _S30
    z *= MIX1
    z ^= z >> _S27
    z *= MIX2
    z ^= z >> _S31
    u = (z >> _S11).astype(float)
    u *= _UNIT
    return u.reshape(keys.shape[0], *shape)
