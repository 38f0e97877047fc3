"""sin, cos and atan2 in plain arithmetic (the cost kernel's SIMD loops) against the C library."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpc.cost import vector_math
from swarmpc.cost.kernel import numba_available

ULP = np.finfo(float).eps


def test_sincos_matches_the_c_library_on_headings() -> None:
    rng = np.random.default_rng(7)
    xs = np.concatenate(
        [
            rng.uniform(-7.0, 7.0, 20000),  # headings of a run
            rng.uniform(-1e4, 1e4, 20000),  # many turns
            np.arange(-64, 65) * (math.pi / 4),  # the quadrants' edges
            [0.0, -0.0, 1e-300, -1e-300, 5e-324],
        ]
    )
    for x in xs:
        s, c = vector_math.sincos(float(x))
        assert abs(s - math.sin(x)) <= 2 * ULP, x
        assert abs(c - math.cos(x)) <= 2 * ULP, x


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e5, 1e5, allow_nan=False))
def test_sincos_is_on_the_unit_circle(x: float) -> None:
    s, c = vector_math.sincos(x)
    assert abs(s * s + c * c - 1.0) <= 4 * ULP
    assert abs(s - math.sin(x)) <= 2 * ULP
    assert abs(c - math.cos(x)) <= 2 * ULP


def test_atan2_matches_the_c_library() -> None:
    rng = np.random.default_rng(11)
    y = rng.uniform(-1, 1, 40000) * 10.0 ** rng.uniform(-8, 8, 40000)
    x = rng.uniform(-1, 1, 40000) * 10.0 ** rng.uniform(-8, 8, 40000)
    for yi, xi in zip(y, x, strict=True):
        got, want = vector_math.atan2(float(yi), float(xi)), math.atan2(yi, xi)
        assert abs(got - want) <= 2 * ULP * max(abs(want), 1e-300), (yi, xi)


@pytest.mark.parametrize(
    ("y", "x"),
    [
        (0.0, 0.0),
        (-0.0, 0.0),
        (0.0, -0.0),
        (-0.0, -0.0),
        (0.0, -1.0),
        (-0.0, -1.0),
        (1.0, 0.0),
        (-1.0, -0.0),
        (1.0, 1.0),
        (-1.0, -1.0),
        (1e-300, 1.0),
        (1.0, 1e-300),
        (3.0, -4.0),
        (0.66, 1.0),  # the polynomial's switch point
    ],
)
def test_atan2_edge_cases_as_the_c_library(y: float, x: float) -> None:
    got, want = vector_math.atan2(y, x), math.atan2(y, x)
    assert got == pytest.approx(want, rel=2 * ULP, abs=0.0)
    assert math.copysign(1.0, got) == math.copysign(1.0, want)


@pytest.mark.skipif(not numba_available(), reason="numba is not installed")
def test_compiled_forms_give_the_python_bits() -> None:
    import numba

    sincos = numba.njit(error_model="numpy")(vector_math.sincos)
    atan2 = numba.njit(error_model="numpy")(vector_math.atan2)
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-50, 50, (2000, 2)):
        assert sincos(x) == vector_math.sincos(float(x))
        assert atan2(y, x) == vector_math.atan2(float(y), float(x))


def test_bearing_gap_is_abs_atan2_to_a_few_ulps():
    """The link terms' |bearing error| from the offset's length (two half-angle steps, then
    Cephes' rational atan): within 2e-15 relative of |math.atan2| on random and edge inputs."""
    rng = np.random.default_rng(5)
    xy = rng.normal(size=(20000, 2)) * 10.0 ** rng.uniform(-6, 6, size=(20000, 2))
    edges = [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (-0.0, -1.0),
             (1e-300, -1.0), (1.0, 1.0), (-1.0, -1.0), (3.0, -1e-12), (5e3, 5e3)]  # fmt: skip
    for y, x in [*map(tuple, xy), *edges]:
        want = abs(math.atan2(y, x))
        got = vector_math.bearing_gap(y, x, math.hypot(x, y))
        assert abs(got - want) <= 2e-15 * want + 1e-300, (y, x, got, want)
