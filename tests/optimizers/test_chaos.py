"""Chaotic maps: formulas, interval, seeds, and sequences that never collapse."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarmpc.optimizers import chaos, chaos_maps
from swarmpc.optimizers.chaos import chaotic_seed, nudge, special_points
from swarmpc.optimizers.chaos_maps import (
    CHAOTIC_MAPS,
    LOWER,
    UPPER,
    chaotic_iterates,
    chaotic_sequence,
    fast_map,
)

from .reference import adversarial_unit_values, nudge_reference

NAMES = sorted(CHAOTIC_MAPS)
unit = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


def test_registry_holds_the_ten_maps_and_the_alias():
    assert len({id(f) for f in CHAOTIC_MAPS.values()}) == 10
    assert CHAOTIC_MAPS["mouse"] is CHAOTIC_MAPS["gauss"]
    for name, fn in CHAOTIC_MAPS.items():
        assert fn.__name__ == ("gauss" if name == "mouse" else name) and fn.__doc__


@pytest.mark.parametrize(
    ("name", "x", "expected"),
    [
        ("logistic", 0.3, 4 * 0.3 * 0.7),
        ("tent", 0.35, 0.5),
        ("tent", 0.85, (10 / 3) * 0.15),
        ("sine", 0.2, math.sin(0.2 * math.pi)),
        ("chebyshev", 0.3, (math.cos(4 * math.acos(-0.4)) + 1) / 2),
        ("circle", 0.3, (0.3 + 0.2 - 0.5 / (2 * math.pi) * math.sin(0.6 * math.pi)) % 1.0),
        ("gauss", 0.3, (1 / 0.3) % 1.0),
        ("iterative", 0.3, (math.sin(0.7 * math.pi / 0.3) + 1) / 2),
        ("piecewise", 0.2, 0.5),
        ("piecewise", 0.45, 0.5),
        ("piecewise", 0.55, 0.5),
        ("piecewise", 0.8, 0.5),
        ("singer", 0.6, 1.07 * (7.86 * 0.6 - 23.31 * 0.36 + 28.75 * 0.216 - 13.302875 * 0.1296)),
        ("sinusoidal", 0.7, 2.3 * 0.49 * math.sin(0.7 * math.pi)),
    ],
)
def test_formulas(name, x, expected):
    assert float(CHAOTIC_MAPS[name](np.array(x))) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=200, deadline=None)
@given(x=unit)
def test_outputs_stay_inside_the_interval(name, x):
    y = CHAOTIC_MAPS[name](np.array(x))
    assert LOWER <= float(y) <= UPPER


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=50, deadline=None)
@given(x=arrays(np.float64, st.integers(1, 40), elements=unit))
def test_vectorised_outputs_stay_inside_and_match_scalars(name, x):
    fn = CHAOTIC_MAPS[name]
    y = fn(x)
    assert y.shape == x.shape
    assert ((y >= LOWER) & (y <= UPPER)).all()
    np.testing.assert_array_equal(y, [float(fn(np.array(v))) for v in x])
    inside = np.clip(x, LOWER, UPPER)
    np.testing.assert_array_equal(fast_map(name)(inside), fn(inside))


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_sequences_from_seeds_never_collapse(name, seed):
    start = chaotic_seed(np.random.default_rng(seed), (6,), name)
    seq = chaotic_sequence(name, start, 200)
    assert seq.shape == (200, 6)
    assert ((seq >= LOWER) & (seq <= UPPER)).all()
    # No fixed point, no 2-cycle, and plenty of distinct values in every dimension.
    assert (seq[1:] != seq[:-1]).all()
    assert (seq[2:] != seq[:-2]).all()
    for column in seq.T:
        assert np.unique(column).size > 150


@pytest.mark.parametrize("name", NAMES)
def test_fixed_points_are_left_at_once(name):
    fn = CHAOTIC_MAPS[name]
    for p in special_points(name):
        x = np.clip(np.array(p), LOWER, UPPER)
        seq = chaotic_sequence(fn, x, 5)
        assert (np.diff(np.concatenate(([x], seq))) != 0).all()


def test_logistic_special_points_include_the_textbook_ones():
    points = special_points("logistic")
    for p in (0.0, 0.25, 0.5, 0.75, 1.0):
        assert np.isclose(points, p, atol=1e-12).any()


@pytest.mark.parametrize("name", NAMES)
def test_numerical_fixed_points_are_fixed_or_jumps(name):
    raw = chaos_maps.RAW_MAPS[CHAOTIC_MAPS[name]]
    for p in chaos._fixed_points(raw):
        h = 1e-9
        fixed = abs(float(raw(np.array(p))) - p) < 1e-6
        jump = abs(float(raw(np.array(p + h)) - raw(np.array(p - h)))) > 0.1
        assert fixed or jump


@settings(max_examples=200, deadline=None)
@given(c=unit, name=st.sampled_from([*NAMES, None]))
def test_nudge_keeps_seeds_away_from_special_points(c, name):
    moved = float(nudge(np.array(c), name))
    assert 0.0 <= moved <= 1.0
    assert np.min(np.abs(special_points(name) - moved)) >= 1e-3 - 1e-15 or abs(moved - c) == 0.0
    if np.min(np.abs(special_points(name) - c)) >= 1e-3:
        assert moved == c


@pytest.mark.parametrize("name", [*NAMES, None])
def test_chaotic_seed_range_and_shape(name):
    rng = np.random.default_rng(0)
    c = chaotic_seed(rng, (400, 3), name)
    assert c.shape == (400, 3)
    # Merged windows of neighbouring special points can move a seed by more than 1e-3.
    assert ((c > 0.02) & (c < 0.98)).all()
    nearest = np.min(np.abs(c[..., None] - special_points(name)), axis=-1)
    assert (nearest >= 1e-3 - 1e-15).all()


def test_chaotic_seed_is_deterministic_and_uses_the_generator():
    a = chaotic_seed(np.random.default_rng(3), 5)
    b = chaotic_seed(np.random.default_rng(3), 5)
    c = chaotic_seed(np.random.default_rng(4), 5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_exact_collapse_paths_are_escaped():
    # logistic 0.5 -> 1 -> 0, and gauss 0.5 -> 0, would otherwise stick at the clip bounds.
    for name in ("logistic", "gauss", "piecewise", "sine"):
        seq = chaotic_sequence(name, np.array(0.5), 60)
        assert np.unique(seq).size > 40


def test_sinusoidal_stays_on_its_attractor():
    start = np.linspace(LOWER, UPPER, 1001)
    seq = chaotic_sequence("sinusoidal", start, 300)
    assert seq.min() > 0.44 and seq.max() < 0.93
    # Seeds near the unstable fixed point 0.44208 need a few steps to reach the attractor.
    assert seq[50:].min() > 0.48


def test_unknown_map_name():
    with pytest.raises(KeyError, match="unknown chaotic map"):
        chaotic_sequence("lorenz", np.array(0.3), 3)


# --- The fast paths of issue 5 against slow references, bit for bit -------------------------


@pytest.mark.parametrize("name", [*NAMES, None])
def test_nudge_table_equals_the_window_search(name):
    rng = np.random.default_rng(11)
    values = np.concatenate(
        (adversarial_unit_values(name), rng.random(20000), rng.uniform(-0.01, 1.01, 2000))
    )
    got = nudge(values, name)
    assert got.tobytes() == nudge_reference(values, name).tobytes()
    even = values[: 2 * (values.size // 2)]
    assert nudge(even.reshape(2, -1), name).tobytes() == got[: even.size].tobytes()
    for v in values[::97]:
        assert float(nudge(np.array(v), name)) == float(nudge_reference(np.array(v), name))


def test_nudge_returns_the_input_when_nothing_moves():
    c = np.array([0.1, 0.3, 0.6])
    assert nudge(c, "logistic") is c
    assert nudge(np.array(0.0), "logistic").shape == ()


def guarded_starts(name: str) -> np.ndarray:
    """Starts that run into the guard within a few steps (fixed points, their preimages, the
    interval ends), and ordinary ones."""
    points = special_points(name)
    near = np.concatenate((points, np.nextafter(points, 2), np.nextafter(points, -2)))
    tricky = np.clip(np.concatenate((near, [0.5 + 1e-7, 0.5 - 1e-7, 0.25, 0.75])), LOWER, UPPER)
    ordinary = np.random.default_rng(5).uniform(0.02, 0.98, 400)
    return np.concatenate((tricky, ordinary))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("steps", [0, 1, 5, 60])
def test_lazily_guarded_iterates_equal_the_stepped_map(name, steps):
    starts = guarded_starts(name)
    got = chaotic_iterates(name, starts, steps)
    want = chaotic_sequence(fast_map(name), starts, steps)
    assert got.shape == (steps, starts.size)
    assert got.tobytes() == want.tobytes()
    # Into a given buffer, and with leading axes.
    out = np.empty((steps, 2, starts.size // 2))
    got2 = chaotic_iterates(name, starts[: 2 * (starts.size // 2)].reshape(2, -1), steps, out=out)
    assert got2 is out
    want2 = chaotic_sequence(fast_map(name), starts[: 2 * (starts.size // 2)].reshape(2, -1), steps)
    assert got2.tobytes() == want2.tobytes()


@pytest.mark.parametrize("steps", [1, 5, 60])
def test_the_compiled_logistic_fill_gives_the_numpy_loops_bits(steps):
    from swarmpc.optimizers import compiled

    if not compiled.available():
        pytest.skip("numba is not installed")
    starts = guarded_starts("logistic")
    want = chaotic_iterates("logistic", starts, steps)
    got = chaotic_iterates("logistic", starts, steps, fill=compiled.logistic_fill)
    assert got.tobytes() == want.tobytes()  # the guard's repairs included
    # A strided start (as CGWO's seeds[:, :D]) and leading axes.
    seeds = np.random.default_rng(3).uniform(0.05, 0.95, (3, 21))
    want2 = chaotic_iterates("logistic", seeds[:, :20], steps)
    got2 = chaotic_iterates("logistic", seeds[:, :20], steps, fill=compiled.logistic_fill)
    assert got2.shape == (steps, 3, 20) and got2.tobytes() == want2.tobytes()


def test_iterates_of_an_unregistered_map_step_it_as_it_is():
    def halve(x: np.ndarray) -> np.ndarray:
        return 0.5 * x

    got = chaotic_iterates(halve, np.array([0.8, 0.4]), 3)
    np.testing.assert_array_equal(got, [[0.4, 0.2], [0.2, 0.1], [0.1, 0.05]])
