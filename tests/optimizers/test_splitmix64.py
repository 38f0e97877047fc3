"""The keyed draws: SplitMix64 as published, the compiled formula bit for bit the numpy one,
keys taken from the generators in order, and uniform enough for the coefficients."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.optimizers import compiled
from swarmpc.optimizers.splitmix64 import draw_keys, uniforms

MASK = 2**64 - 1


def splitmix64(seed: int, n: int) -> int:
    """Output n of SplitMix64 from ``seed``, in Python integers (Steele, Lea and Flood 2014)."""
    z = (seed + (n + 1) * 0x9E3779B97F4A7C15) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def test_the_first_output_of_seed_zero_is_the_published_one():
    # java.util.SplittableRandom(0).nextLong() == 0xE220A8397B1DCDAF
    assert splitmix64(0, 0) == 0xE220A8397B1DCDAF
    u = uniforms(np.zeros(1, dtype=np.uint64), 0, (1,))
    assert u[0, 0] == (0xE220A8397B1DCDAF >> 11) * 2.0**-53


def test_uniforms_are_splitmix64_doubles_in_c_order():
    keys = np.array([0, 1, 2**63 + 12345, MASK], dtype=np.uint64)
    got = uniforms(keys, 1000, (3, 4))
    want = np.array(
        [[(splitmix64(int(k), 1000 + j) >> 11) * 2.0**-53 for j in range(12)] for k in keys]
    ).reshape(4, 3, 4)
    np.testing.assert_array_equal(got, want)
    # Any slice of the stream can be formed on its own.
    np.testing.assert_array_equal(uniforms(keys, 1005, (7,)), got.reshape(4, 12)[:, 5:])


@pytest.mark.skipif(not compiled.available(), reason="numba not installed")
def test_the_compiled_draw_is_the_numpy_one_bit_for_bit():
    compiled._kernel("tell")  # compiles the helpers the loops inline
    rng = np.random.default_rng(0)
    keys = rng.integers(0, 2**64, 5, dtype=np.uint64)
    want = uniforms(keys, 2**40, (50,))
    got = np.array([[compiled._uniform(k, 2**40 + j) for j in range(50)] for k in keys])
    np.testing.assert_array_equal(got, want)


def test_keys_are_each_generators_next_bits_whatever_the_order():
    rngs = [np.random.default_rng([7, a]) for a in range(4)]
    keys = draw_keys(rngs)
    assert keys.dtype == np.uint64 and keys.shape == (4,)
    for a in range(4):
        alone = draw_keys([np.random.default_rng([7, a])])
        assert alone[0] == keys[a]
    reversed_keys = draw_keys([np.random.default_rng([7, a]) for a in reversed(range(4))])
    np.testing.assert_array_equal(reversed_keys[::-1], keys)


def test_draws_are_uniform_and_independent_across_keys():
    keys = draw_keys([np.random.default_rng([3, a]) for a in range(8)])
    u = uniforms(keys, 0, (20_000,))
    assert ((u >= 0.0) & (u < 1.0)).all()
    # Ten equal bins per key: chi-square with 9 degrees of freedom stays far below 40
    # (p < 1e-5) for a uniform stream.
    counts = np.stack([np.bincount((row * 10).astype(int), minlength=10) for row in u])
    chi2 = ((counts - 2000.0) ** 2 / 2000.0).sum(axis=1)
    assert (chi2 < 40.0).all(), chi2
    # Neighbouring draws and neighbouring keys are uncorrelated.
    assert abs(np.corrcoef(u[:, :-1].ravel(), u[:, 1:].ravel())[0, 1]) < 0.02
    assert abs(np.corrcoef(u[:-1].ravel(), u[1:].ravel())[0, 1]) < 0.02
