"""Cost terms: the vectorised code against a per-candidate loop reference (SPEC section 4)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpc.control.mpc import candidates_from
from swarmpc.core.model import UAVModel
from swarmpc.cost.terms import (
    NO_FLY_INSIDE_PENALTY,
    AngleTerm,
    Candidates,
    CostFunction,
    DistanceTerm,
    EffortTerm,
    LocalData,
    NoFlyTerm,
    NoFlyZones,
    RateTerm,
    TerminalTerm,
    TrackingTerm,
    no_fly_penalty,
)

H, B, J = 6, 9, 2
ZONES = NoFlyZones(
    np.array([[300.0, 200.0], [-500.0, 0.0]]), np.array([150.0, 100.0]), np.array([225.0, 150.0])
)
WEIGHTS = {
    "distance": 1.3,
    "angle": 0.7,
    "tracking": 1.1,
    "no_fly": 0.9,
    "effort": 0.2,
    "rate": 0.4,
    "terminal": 5.0,
}
S_D, S_B, S_P, D_BAND, B_BAND = 100.0, 0.1, 100.0, 3.0, 0.01


def _wrap(a):
    return math.pi - ((math.pi - a) % (2 * math.pi))


def _rho(e, d):
    return max(0.0, abs(e) - d)


def _zone_ref(px, py, th):
    total = 0.0
    for (cx, cy), r, ds in zip(ZONES.centers, ZONES.radii, ZONES.safe_radii, strict=True):
        d = math.hypot(cx - px, cy - py)
        if d <= r:
            total += NO_FLY_INSIDE_PENALTY
            continue
        sigma = _wrap(math.atan2(cy - py, cx - px) - th)
        if d < ds and abs(sigma) < math.pi / 2:
            total += min(NO_FLY_INSIDE_PENALTY, math.cos(sigma) * (ds - d) / (d - r))
    return total


def reference_cost(cand, data, b):
    """Per-candidate loop transcription of J_i (SPEC section 4)."""
    parts = dict.fromkeys(WEIGHTS, 0.0)
    for k in range(H):
        px, py = cand.positions[b, k]
        for j in range(J):
            if data.neighbour_mask[j] == 0:
                continue
            qx, qy = data.neighbour_positions[j, k]
            d = math.hypot(qx - px, qy - py)
            parts["distance"] += _rho(d - data.desired_distance[j], D_BAND) ** 2 / S_D**2
            beta = math.atan2(qy - py, qx - px)
            e = _wrap(beta - data.reference_heading[k] - data.desired_bearing[j])
            parts["angle"] += _rho(e, B_BAND) ** 2 / S_B**2
        cx = (px + data.others_position_sum[k, 0]) / data.n_uavs
        cy = (py + data.others_position_sum[k, 1]) / data.n_uavs
        f3 = (
            (cx - data.reference_position[k, 0]) ** 2 + (cy - data.reference_position[k, 1]) ** 2
        ) / S_P**2
        parts["tracking"] += f3
        if k == H - 1:
            parts["terminal"] = f3
        parts["no_fly"] += _zone_ref(px, py, cand.headings[b, k])
        a, w = cand.controls[b, k]
        parts["effort"] += (a / 5.0) ** 2 + (w / 0.1) ** 2
        pa, pw = data.previous_control if k == 0 else cand.controls[b, k - 1]
        parts["rate"] += ((a - pa) / 10.0) ** 2 + ((w - pw) / 0.2) ** 2
    return sum(WEIGHTS[n] * v for n, v in parts.items()), parts


def _cost():
    terms = (
        DistanceTerm(S_D, D_BAND),
        AngleTerm(S_B, B_BAND),
        TrackingTerm(S_P),
        NoFlyTerm(ZONES),
        EffortTerm(5.0, 0.1),
        RateTerm(10.0, 0.2),
        TerminalTerm(S_P),
    )
    return CostFunction(terms, WEIGHTS)


def _problem(seed):
    rng = np.random.default_rng(seed)
    model = UAVModel(0.5, 80, 200)
    x = np.concatenate((rng.uniform(-5, 5, (B, H)), rng.uniform(-0.1, 0.1, (B, H))), axis=1)
    state = np.array([200.0, 150.0, rng.uniform(-3, 3), 120.0])
    cand = candidates_from(model, state, x, H)
    data = LocalData(
        neighbour_positions=rng.normal(size=(J, H, 2)) * 800,
        neighbour_mask=np.array([1.0, 1.0]),
        desired_distance=np.array([1000.0, 1414.0]),
        desired_bearing=np.array([1.5, -2.3]),
        others_position_sum=rng.normal(size=(H, 2)) * 1000,
        n_uavs=3,
        reference_position=rng.normal(size=(H, 2)) * 500,
        reference_heading=rng.uniform(-3.1, 3.1, H),
        previous_control=np.array([1.0, -0.02]),
    )
    return cand, data


@pytest.mark.parametrize("seed", range(5))
def test_vectorised_cost_equals_loop_reference(seed):
    cand, data = _problem(seed)
    cost = _cost()
    total = cost.total(cand, data)
    parts = cost.breakdown(cand, data)
    for b in range(B):
        ref_total, ref_parts = reference_cost(cand, data, b)
        assert total[b] == pytest.approx(ref_total, rel=1e-10)
        for name, v in ref_parts.items():
            assert parts[name][b] == pytest.approx(v, rel=1e-10, abs=1e-12), name


def test_batched_over_agents_is_bit_identical_to_single():
    c1, d1 = _problem(1)
    c2, d2 = _problem(2)
    one = LocalData(
        **{
            **d2.__dict__,
            "neighbour_positions": d2.neighbour_positions[:1],
            "neighbour_mask": d2.neighbour_mask[:1],
            "desired_distance": d2.desired_distance[:1],
            "desired_bearing": d2.desired_bearing[:1],
        }
    )
    cost = _cost()
    stacked = LocalData.stack([d1, one])  # the second agent is padded to J = 2 with mask 0
    cand = Candidates(
        *(np.stack((getattr(c1, f), getattr(c2, f))) for f in ("positions", "headings", "controls"))
    )
    batched = cost.total(cand, stacked)
    assert np.array_equal(batched[0], cost.total(c1, d1))
    assert np.array_equal(batched[1], cost.total(c2, one))


def test_band_makes_small_errors_free():
    cand, data = _problem(0)
    data = LocalData(
        **{
            **data.__dict__,
            "desired_distance": np.hypot(
                *(data.neighbour_positions[:, :, :] - cand.positions[0][None]).transpose(2, 0, 1)
            )[:, 0],
        }
    )
    free = DistanceTerm(100.0, band=1e9)(cand, data)
    assert np.all(free == 0.0)


@settings(max_examples=300, deadline=None)
@given(
    px=st.floats(-2000, 2000),
    py=st.floats(-2000, 2000),
    th=st.floats(-10, 10),
    on_edge=st.sampled_from([None, "centre", "boundary", "safe"]),
)
def test_no_fly_penalty_is_finite_everywhere(px, py, th, on_edge):
    if on_edge == "centre":
        px, py = ZONES.centers[0]
    elif on_edge == "boundary":
        px, py = ZONES.centers[0] + np.array([ZONES.radii[0] * (1 + 1e-15), 0.0])
    elif on_edge == "safe":
        px, py = ZONES.centers[0] + np.array([ZONES.safe_radii[0], 0.0])
    p = no_fly_penalty(np.array([px, py]), np.array(th), ZONES)
    assert np.all(np.isfinite(p)) and np.all(p >= 0) and np.all(p <= NO_FLY_INSIDE_PENALTY)


def test_no_fly_penalty_cases():
    z = NoFlyZones(np.array([[0.0, 0.0]]), np.array([100.0]), np.array([150.0]))
    inside = no_fly_penalty(np.array([10.0, 0.0]), np.array(0.0), z)
    assert inside[0] == NO_FLY_INSIDE_PENALTY
    towards = no_fly_penalty(np.array([-120.0, 0.0]), np.array(0.0), z)  # heading +x, centre ahead
    assert towards[0] == pytest.approx((150 - 120) / (120 - 100))
    away = no_fly_penalty(np.array([-120.0, 0.0]), np.array(math.pi), z)
    assert away[0] == 0.0
    outside = no_fly_penalty(np.array([-160.0, 0.0]), np.array(0.0), z)
    assert outside[0] == 0.0


def test_the_zone_weight_grows_with_the_links_beyond_four():
    # Each link term pulls a UAV going round a zone back to its slot: beyond ZONE_LINKS_HELD
    # links the zone's weight grows in proportion, so a hub of many links is still kept out.
    from swarmpc.cost.no_fly import ZONE_LINKS_HELD, link_factor

    assert ZONE_LINKS_HELD == 4.0
    assert list(link_factor(np.array([0.0, 2.0, 4.0, 6.0, 99.0]))) == [1, 1, 1, 1.5, 24.75]
    cand, data = _problem(0)
    term = NoFlyTerm(NoFlyZones(np.array([[230.0, 150.0]]), np.array([100.0]), np.array([150.0])))
    base = term.per_step(cand, data)
    assert base is not None and base.max() > 0.0  # the UAV starts inside the zone
    for links, factor in ((4, 1.0), (8, 2.0), (99, 24.75)):
        many = LocalData(**{**data.__dict__, "neighbour_mask": np.ones(links),
                            "neighbour_positions": np.zeros((links, H, 2)),
                            "desired_distance": np.full(links, 500.0),
                            "desired_bearing": np.zeros(links)})  # fmt: skip
        got = term.per_step(cand, many)
        np.testing.assert_array_equal(got, base * factor)


def test_nonfinite_totals_become_inf():
    cand, data = _problem(0)
    data = LocalData(**{**data.__dict__, "reference_position": np.full((H, 2), np.nan)})
    assert np.all(_cost().total(cand, data) == np.inf)
