"""Safety by construction: constraints ranked by Deb's rules in every optimizer, the keep-outs,
the backups and the right of way, and closed loops whose paths must cross."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from swarmpc import simulate
from swarmpc.config.load import parse_scenario
from swarmpc.control.descent import descend_violation
from swarmpc.control.safety import (
    RIGHT_HAND_BIAS,
    SafetyPolicy,
    evasive_candidates,
    repair_solves,
    right_of_way,
    separating_planes,
)
from swarmpc.cost.constraints import INFEASIBLE, feasible, ranked, ranked_scalar, split
from swarmpc.io.metrics import RunArrays, separation
from swarmpc.optimizers import registry
from swarmpc.optimizers.base import Bounds, OptimizeResult, minimize, minimize_many


def test_rank_is_debs_order():
    cost = np.array([5.0, 1e9, 3.0, np.inf, 0.0, 7.0])
    viol = np.array([0.0, 0.0, 2.0, 0.0, 0.5, np.nan])
    r = ranked(cost, viol)
    # every feasible rank is below every infeasible one; infeasible ordered by violation
    assert r[0] < r[1] < r[4] < r[2]
    assert r[3] == np.inf  # a broken feasible cost never wins
    assert r[5] == 5.0 + 2.0 or r[5] == 7.0  # NaN violation: not > 0, so the cost counts
    for c, v in zip(cost, viol, strict=True):
        assert ranked_scalar(float(c), float(v)) == pytest.approx(float(ranked(c, v)))
    assert split(float(r[2])) == (pytest.approx(np.nan, nan_ok=True), pytest.approx(2.0))
    assert feasible(r[:2]).all() and not feasible(r[2])
    assert ranked(np.array([2e12]), np.array([0.0]))[0] == INFEASIBLE  # capped, still feasible


def _constrained(x: np.ndarray) -> np.ndarray:
    """min |x|² subject to x0 ≥ 0.6 (infeasible region attracts: it holds the unconstrained
    minimum); vectorised over the leading axes."""
    cost = (x * x).sum(axis=-1)
    violation = np.maximum(0.6 - x[..., 0], 0.0)
    return ranked(cost, violation)


@pytest.mark.parametrize("name", [n for n in registry.available() if n != "ipopt"])
def test_every_optimizer_returns_a_feasible_point_when_one_is_reachable(name):
    bounds = Bounds(np.full(4, -1.0), np.full(4, 1.0))
    opt = registry.make(name, 12, 15)
    for seed in range(3):
        res = minimize(opt, _constrained, bounds, np.random.default_rng(seed))
        assert res.x[0] >= 0.6 - 1e-12, (name, seed, res.x)
        assert res.cost <= INFEASIBLE
        # feasibility first: the best found is not the unconstrained optimum at 0
        assert res.cost >= 0.36 - 1e-9


def test_a_feasible_warm_start_is_never_lost_to_an_infeasible_better_cost():
    bounds = Bounds(np.full(3, -1.0), np.full(3, 1.0))
    warm = np.array([0.9, 0.9, 0.9])  # feasible, cost 2.43
    for name in [n for n in registry.available() if n != "ipopt"]:
        res = minimize(registry.make(name, 6, 2), _constrained, bounds,
                       np.random.default_rng(1), warm)  # fmt: skip
        assert res.x[0] >= 0.6 - 1e-12


def _narrow(x: np.ndarray) -> np.ndarray:
    """min |x|² subject to |x0 − 0.3| ≤ 0.02: a narrow feasible strip inside the box, which a
    tiny budget often misses."""
    return ranked((x * x).sum(axis=-1), np.maximum(np.abs(x[..., 0] - 0.3) - 0.02, 0.0))


@dataclass(frozen=True)
class _Problem:
    name: str
    warm_start: np.ndarray | None = None


def _solve_narrow(calls: list[int]):
    bounds = Bounds(np.full(6, -1.0), np.full(6, 1.0))
    opt = registry.make("cgwo", 4, 1)

    def solve(problems, rngs):
        calls.append(len(problems))
        return minimize_many(opt, lambda x: _narrow(x), bounds, rngs,
                             [p.warm_start for p in problems])  # fmt: skip

    return solve


def test_repair_solves_only_infeasible_results_never_worse_and_batch_independent():
    problems = [_Problem(f"u{k}") for k in range(12)]
    first = _solve_narrow([])(problems, [np.random.default_rng([k]) for k in range(12)])
    bad = [k for k, r in enumerate(first) if r.cost > INFEASIBLE]
    assert bad and len(bad) < 12  # the tiny budget misses the strip on some problems only
    calls: list[int] = []
    out = repair_solves(problems, first, _solve_narrow(calls),
                        lambda k, r: np.random.default_rng([k, r]), 3)  # fmt: skip
    assert calls[0] == len(bad)  # feasible results are not solved again
    assert len(calls) <= 3
    for k, (old, new) in enumerate(zip(first, out, strict=True)):
        assert new.cost <= old.cost  # never worse
        if k not in bad:
            assert new is old
        else:
            assert new.evaluations > old.evaluations
            np.testing.assert_array_equal(new.trace, old.trace)
    assert sum(r.cost > INFEASIBLE for r in out) < len(bad)  # repairs found feasible plans
    # A problem's repaired result is the same alone as in the batch (its own streams).
    for k in bad:
        alone = repair_solves([problems[k]], [first[k]], _solve_narrow([]),
                              lambda _, r, k=k: np.random.default_rng([k, r]), 3)  # fmt: skip
        assert alone[0].cost == out[k].cost
        np.testing.assert_array_equal(alone[0].x, out[k].x)
    # No rounds: the results as they were.
    none = repair_solves(problems, first, _solve_narrow(calls), lambda k, r: None, 0)
    assert all(a is b for a, b in zip(none, first, strict=True))


def _wedge_objective(problems):
    """Per problem (its name seeds it): min |x − c|² subject to six half-planes a_m · x ≤ b_m
    around a small feasible cell far from c, a violation summed over them as the rank has it."""
    def f(x):
        out = []
        for p, xa in zip(problems, x, strict=True):
            rng = np.random.default_rng([int(p.name[1:]), 5])
            centre = rng.uniform(-0.5, 0.5, 6)
            a = rng.normal(size=(6, 6))
            a /= np.linalg.norm(a, axis=1)[:, None]
            b = a @ centre + 0.01  # a cell about 0.01 wide around `centre`
            viol = np.maximum(xa @ a.T - b, 0.0).sum(axis=-1)
            out.append(ranked(((xa - 0.9) ** 2).sum(axis=-1), viol))
        return np.stack(out)
    return f


def test_descent_restores_feasibility_only_where_needed_never_worse_and_per_problem():
    bounds = Bounds(np.full(6, -1.0), np.full(6, 1.0))
    problems = [_Problem(f"u{k}") for k in range(8)]
    starts = np.random.default_rng(3).uniform(-1.0, 1.0, (8, 6))
    ranks = np.array([_wedge_objective([p])(s[None, None])[0, 0]
                      for p, s in zip(problems, starts, strict=True)])  # fmt: skip
    assert (ranks > INFEASIBLE).all()  # every start misses its cell
    first = [OptimizeResult(s, float(r), 10, np.zeros(1), 1, "iterations")
             for s, r in zip(starts, ranks, strict=True)]  # fmt: skip
    feasible_one = OptimizeResult(np.zeros(6), 1.0, 10, np.zeros(1), 1, "iterations")
    batch = [*first, feasible_one]
    out = descend_violation([*problems, _Problem("u99")], batch, _wedge_objective, bounds, 60)
    assert out[-1] is feasible_one  # a feasible result is left as it is
    fixed = 0
    for old, new in zip(first, out[:-1], strict=True):
        assert new.cost <= old.cost and new.evaluations > old.evaluations
        assert np.all(new.x >= -1.0) and np.all(new.x <= 1.0)
        fixed += new.cost <= INFEASIBLE
    assert fixed >= 6  # a directed descent finds the small cells random starts missed
    # Deterministic and the same alone as in the batch.
    for k in range(8):
        alone = descend_violation([problems[k]], [first[k]], _wedge_objective, bounds, 60)[0]
        assert alone.cost == out[k].cost and alone.evaluations == out[k].evaluations
        np.testing.assert_array_equal(alone.x, out[k].x)
    # No iterations: the results as they were.
    assert descend_violation(problems, first, _wedge_objective, bounds, 0) == first


def test_keepout_grows_with_age_up_to_the_cap_and_shares_follow_the_right_of_way():
    policy = SafetyPolicy.from_limits(100.0, 25.0, 8000.0, (-5, 5), (-0.1, 0.1), (80, 200),
                                      0.5, 40, 4)  # fmt: skip
    ages = np.arange(0, 80)
    keep = policy.keepout(ages)
    assert keep[0] == 125.0 and keep[1] == 125.0 + policy.widening[1]
    # capped at min_separation_m above the full bound, then R(2) = 12.5 m a step (lost link)
    assert np.all(np.diff(keep) >= 0.0) and keep[20] == 125.0 + 12.5 * 20
    # Fresh estimates: the two shares of a pair add up to 1; a stale one: this UAV takes all.
    asym = SafetyPolicy(125.0, 100.0, 8000.0, policy.widening, policy.backups, 0.7)
    shares = asym.shares(np.array([0, 0, 3]), np.array([True, False, True]))
    assert shares.tolist() == pytest.approx([0.7, 0.3, 1.0])
    off = SafetyPolicy.from_limits(0.0, 25.0, 8000.0, (-5, 5), (-0.1, 0.1), (80, 200),
                                   0.5, 40, 4)  # fmt: skip
    assert not off.keepout(ages).any()


def _keeps(rows: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Whether points ``p (..., H, 2)`` keep the half-planes ``rows (H, 3)``."""
    return rows[..., 0] * p[..., 0] + rows[..., 1] * p[..., 1] <= rows[..., 2] + 1e-9


def _deepest(rows: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``p (H, 2)`` moved onto each step's half-plane when outside it (the closest point)."""
    over = np.maximum((rows[:, :2] * p).sum(axis=-1) - rows[:, 2], 0.0)
    return p - over[:, None] * rows[:, :2]


@pytest.mark.parametrize("turn", [0.0, RIGHT_HAND_BIAS, 1.0])
@pytest.mark.parametrize("seed", range(20))
def test_two_uavs_keeping_their_planes_are_at_least_the_keep_out_apart(seed, turn):
    # Random estimates (some closer than d, some crossing), random shares adding up to 1, the
    # conflicts' normals plain or along the miss vector (the right-hand rule): every pair of
    # points that keep their own half-planes is at least d apart; the points pushed towards
    # each other as far as the planes let them are exactly d apart along the normal.
    rng = np.random.default_rng(seed)
    h, d = 12, float(rng.uniform(50.0, 300.0))
    pi = rng.uniform(-400, 400, (h, 2))
    pj = pi + rng.uniform(-300, 300, (h, 2))
    pj[:3] = pi[:3] + rng.uniform(-0.3 * d, 0.3 * d, (3, 2))  # conflicts
    pj[-3:] = pi[-3:] + 1.5 * d * np.array([[1.0, 0.0], [0.0, -1.0], [-0.6, 0.8]])  # apart
    w = float(rng.uniform(0.05, 0.95))
    zero = np.zeros(2)
    ri = separating_planes(pi, pj[None], np.array([d]), np.array([w]), pj[:1] - pi[0], turn)[0]
    rj = separating_planes(pj, pi[None], np.array([d]), np.array([1 - w]), pi[:1] - pj[0],
                           turn)[0]  # fmt: skip
    np.testing.assert_allclose(ri[:, :2], -rj[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.hypot(ri[:, 0], ri[:, 1]), 1.0, rtol=1e-12)
    conflict = np.hypot(*(pj - pi).T) < d
    assert conflict.any() and not conflict.all()  # the cases test both kinds of step
    line = (pj - pi) / np.hypot(*(pj - pi).T)[:, None]
    plain = np.all(np.abs(ri[:, :2] - line) < 1e-12, axis=-1)
    assert plain[~conflict].all()  # apart: the line between the estimates
    if turn:
        assert not plain[conflict].any()  # in conflict: the miss vector instead
    for _ in range(50):
        qi = pi + rng.uniform(-500, 500, (h, 2))
        qj = pj + rng.uniform(-500, 500, (h, 2))
        both = _keeps(ri, qi) & _keeps(rj, qj)
        gap = np.hypot(*(qi - qj).T)
        assert np.all(gap[both] >= d - 1e-6)
    # Each estimate moved along its normal onto its plane: d apart along the normal (no slack
    # lost), and at least d apart.
    qi = pi + (ri[:, 2] - (ri[:, :2] * pi).sum(axis=-1))[:, None] * ri[:, :2]
    qj = pj + (rj[:, 2] - (rj[:, :2] * pj).sum(axis=-1))[:, None] * rj[:, :2]
    np.testing.assert_allclose(((qj - qi) * ri[:, :2]).sum(axis=-1), d, rtol=1e-9)
    assert np.all(np.hypot(*(qi - qj).T) >= d * (1 - 1e-9))
    if not turn:  # plain normals: the other's estimate moved onto this plane is d apart too
        qi, qj = _deepest(ri, pj + zero), _deepest(rj, pi + zero)
        np.testing.assert_allclose(np.hypot(*(qi - qj).T), d, rtol=1e-9)
    # An estimate keeps its own plane exactly when the two estimates are d apart.
    apart = np.hypot(*(pj - pi).T) >= d
    assert np.array_equal(_keeps(ri, pi), apart) or np.all(_keeps(ri, pi)[apart])


def test_estimates_passing_through_each_other_keep_one_side_and_give_way_to_the_right():
    # Head-on: i flies +x, m flies -x on the same line, their estimates cross at step 10. The
    # line between them turns round at the crossing (stay behind, then ahead: no fixed-wing
    # UAV can); the miss vector keeps its side, and with no miss the bias sends each right.
    k = np.arange(1, 21)[:, None]
    pi = np.hstack((50.0 * k, np.zeros_like(k, dtype=float)))
    pm = np.hstack((1000.0 - 50.0 * k, np.zeros_like(k, dtype=float)))
    d = 125.0
    ri = separating_planes(pi, pm[None], np.array([d]), np.array([0.5]), pm[:1] - pi[0],
                           RIGHT_HAND_BIAS)[0]  # fmt: skip
    rm = separating_planes(pm, pi[None], np.array([d]), np.array([0.5]), pi[:1] - pm[0],
                           RIGHT_HAND_BIAS)[0]  # fmt: skip
    conflict = np.abs(pm[:, 0] - pi[:, 0]) < d
    assert conflict.sum() == 3
    np.testing.assert_allclose(ri[conflict, :2], [[0.0, 1.0]] * int(conflict.sum()), atol=1e-12)
    np.testing.assert_allclose(rm[conflict, :2], [[0.0, -1.0]] * int(conflict.sum()), atol=1e-12)
    # i (heading +x) must move to -y, its right; m (heading -x) to +y, its right.
    assert np.all(ri[conflict, 2] < 0.0) and np.all(rm[conflict, 2] < 0.0)
    plain = separating_planes(pi, pm[None], np.array([d]), np.array([0.5]), pm[:1] - pi[0])[0]
    assert plain[8, 0] > 0.0 > plain[10, 0]  # the plain normal turns round at the crossing


def test_planes_are_off_for_a_zero_keep_out_and_take_the_tie_normal_when_paths_meet():
    own = np.zeros((3, 2))
    other = np.zeros((1, 3, 2))
    rows = separating_planes(own, other, np.array([0.0]), np.array([0.5]), np.array([[1.0, 0]]))
    assert not rows.any()
    rows = separating_planes(own, other, np.array([100.0]), np.array([0.5]),
                             np.array([[0.0, 30.0]]))  # fmt: skip
    np.testing.assert_allclose(rows[0], [[0.0, 1.0, -50.0]] * 3)


def test_right_of_way_is_antisymmetric():
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, b = rng.uniform(-300, 300, 2), rng.uniform(-300, 300, 2)
        heading = float(rng.uniform(-np.pi, np.pi))
        ab = right_of_way(a, b[None], heading, 150.0, "a", ["b"])[0]
        ba = right_of_way(b, a[None], heading, 150.0, "b", ["a"])[0]
        assert ab != ba
    # abreast: the one on the right (negative left offset) has it; ahead beats abreast
    assert right_of_way(np.zeros(2), np.array([[0.0, -100.0]]), 0.0, 150.0, "a", ["b"])[0]
    assert right_of_way(np.zeros(2), np.array([[400.0, 100.0]]), 0.0, 150.0, "a", ["b"])[0]
    assert not right_of_way(np.zeros(2), np.array([[-400.0, -100.0]]), 0.0, 150.0, "a", ["b"])[0]


def test_backups_start_with_the_hardest_right_turn_and_are_inside_the_box():
    b = evasive_candidates((-5.0, 5.0), (-0.1, 0.1), 40, 4)
    assert b.shape[1] == 20 and len(b) == len(np.unique(b, axis=0))
    assert np.all(b[:, 10:] >= -0.1) and np.all(b[:, 10:] <= 0.1)
    assert np.all(b[0, 10:] == -0.1)  # a right turn (negative yaw rate) comes first


def _line_swap(n: int, steps: int, **tables) -> dict:
    """N UAVs line abreast 200 m apart, each starting in the mirrored slot."""
    ys = [(n - 1) / 2 * 200.0 - k * 200.0 for k in range(n)]
    data = {
        "name": "swap-v1",
        "simulation": {"steps": steps, "seed": 0},
        "uav": [
            {"name": f"u{k + 1}", "position_m": [0.0, ys[n - 1 - k]], "heading_deg": 0.0,
             "speed_mps": 135.0}
            for k in range(n)
        ],
        "communication": {"topology": "complete"},
        "reference": {"kind": "line", "start_m": [0, 0], "heading_deg": 0, "speed_mps": 135},
        "formation": {"shape": "line", "spacing_m": 200.0},
    }
    data.update(tables)
    return data


def _closest(log) -> float:
    run = RunArrays(log.names, log.states, log.controls, log.solved, log.triggers,
                    log.evaluations, log.solve_time_s, fallback=log.fallback)  # fmt: skip
    result = separation(log.scenario, run).min_distance_m
    assert result is not None
    return float(result)


def test_a_mirrored_pair_swaps_sides_without_coming_within_the_minimum():
    # Two UAVs that must cross each other's path: a weight let such pairs pass within 10 m.
    log = simulate(parse_scenario(_line_swap(2, 80)))
    assert _closest(log) >= 100.0
    final = log.states[-1, :, 1]
    assert final[0] > final[1]  # they did swap: u1's slot is on the left (+y)


@pytest.mark.slow
@pytest.mark.parametrize("loss", [0.0, 0.3])
def test_a_mirrored_line_of_four_keeps_apart_also_under_message_loss(loss):
    tables = {"network": {"loss": loss}} if loss else {}
    log = simulate(parse_scenario(_line_swap(4, 120, **tables)))
    assert _closest(log) >= (100.0 if loss == 0.0 else 30.0)


def test_a_stored_plan_that_breaks_a_constraint_forces_a_solve_under_triggering():
    # Event-triggered with a rule that would never fire on its own (E5 with a huge threshold):
    # E8 must still make the UAVs re-plan when their stored plans break a constraint. Fresh
    # estimates of plans that kept their half-planes never do (that is the construction), so
    # messages are lost: a stale estimate's keep-out widens, and the stored plan breaks it.
    data = _line_swap(2, 60, trigger={"enabled": True, "rule": "E5 | E7", "angle_rad": 3.0},
                      network={"loss": 0.3})  # fmt: skip
    log = simulate(parse_scenario(data))
    assert any("E8" in labels for row in log.triggers for labels in row)
    assert _closest(log) >= 100.0


def test_a_crashed_agent_flies_the_plan_it_last_broadcast_within_the_keep_out_widening():
    # Its agent down from 2 s, uav u2 flies the rest of the plan the others hold (then its last
    # input): their estimate of it departs only by the input it applied after its last message,
    # within the widening of the keep-out for the estimate's age (the newest plan, which nobody
    # saw, took it 560 m off in 30 s).
    from swarmpc.sim.build import build_setup
    from swarmpc.sim.transport import InProcessTransport, down_control

    assert down_control(None, 5).tolist() == [0.0, 0.0]
    assert down_control((3, np.array([[1.0, 0.1], [2.0, 0.2]])), 9).tolist() == [2.0, 0.2]
    data = _line_swap(4, 70, network={"crash": [{"uav": "u2", "at_s": 2.0}]})
    scenario = parse_scenario(data)
    setup = build_setup(scenario)
    transport = InProcessTransport(setup, scenario)
    states = setup.initial_states.copy()
    k2 = setup.names.index("u2")
    worst = 0.0
    for t in range(70):
        out = transport.step(t, states)
        states = setup.model.step(states, out.controls)
        held = transport.agents["u4"].buffer.newest["u2"]
        estimate = held.estimate(setup.model, t + 1, setup.horizon)[0, :2]
        error = float(np.hypot(*(estimate - states[k2, :2])))
        age = t + 1 - held.step
        assert setup.safety is not None
        widening = setup.safety.keepout(np.array([age]))[0] - setup.safety.keepout_m
        assert error <= widening + 1e-6, (t, error, widening)
        worst = max(worst, error)
    assert held.step == 3 and worst > 0.0  # its last message: the step before the crash
