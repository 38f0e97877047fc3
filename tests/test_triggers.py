"""Event-triggered conditions E1..E7 and the policy (SPEC section 6)."""

import numpy as np
import pytest

from swarmpc.control.triggers import (
    CONDITION_PREDICATES,
    TriggerPolicy,
    TriggerSnapshot,
    TriggerThresholds,
)

TH = TriggerThresholds(
    tracking_m=6,
    neighbour_state_m=5,
    distance_m=10,
    angle_rad=0.02,
    cost_change=0.05,
    max_interval_steps=10,
    predict_steps=0,
)


def snap(**kw):
    base = dict(
        steps_since_solve=1,
        zone_inward=np.zeros(1, dtype=bool),
        centre_error_m=np.array([1.0]),
        distance_error_m=np.array([[1.0]]),
        angle_error_rad=np.array([[0.001]]),
        neighbour_deviation_m=np.array([0.5]),
        cost_now=1.0,
        cost_at_solve=1.0,
    )
    base.update(kw)
    return TriggerSnapshot(**base)


QUIET = snap()
FIRING = {
    "E1": snap(zone_inward=np.array([False, True])),
    "E2": snap(centre_error_m=np.array([6.5])),
    "E3": snap(neighbour_deviation_m=np.array([0.1, 5.1])),
    "E4": snap(distance_error_m=np.array([[1.0, 10.5]])),
    "E5": snap(angle_error_rad=np.array([[0.03]])),
    "E6": snap(cost_now=1.06),
    "E7": snap(steps_since_solve=10),
    "E8": snap(plan_violation_m=3.5),
}


@pytest.mark.parametrize("label", sorted(CONDITION_PREDICATES))
def test_each_condition_fires_and_does_not_fire(label):
    pred = CONDITION_PREDICATES[label]
    assert pred(QUIET, TH) is None
    reason = pred(FIRING[label], TH)
    assert isinstance(reason, str) and reason
    for other, s in FIRING.items():
        if other != label:
            assert pred(s, TH) is None, (label, other)


def test_predicted_errors_fire_within_the_window():
    later = snap(centre_error_m=np.array([1.0, 2.0, 7.0]))
    assert CONDITION_PREDICATES["E2"](later, TH) is not None


def test_cost_change_is_relative_and_handles_missing_cost():
    assert CONDITION_PREDICATES["E6"](snap(cost_now=104.0, cost_at_solve=100.0), TH) is None
    assert CONDITION_PREDICATES["E6"](snap(cost_now=106.0, cost_at_solve=100.0), TH) is not None
    assert CONDITION_PREDICATES["E6"](snap(cost_at_solve=float("nan")), TH) is not None


def test_a_conflicting_stored_plan_forces_a_solve_whatever_the_rule():
    policy = TriggerPolicy.build(True, "E5", TH)
    decision = policy.decide(snap(plan_violation_m=0.2))
    assert decision.solve and decision.fired == ("E8",)
    assert not policy.decide(QUIET).solve


def test_policy_rule_and_forced_solve():
    policy = TriggerPolicy.build(True, "E1 | (E6 & (E2 | E4 | E5)) | E7", TH)
    assert not policy.decide(QUIET).solve
    assert not policy.decide(FIRING["E2"]).solve  # E2 alone is not enough without E6
    both = snap(centre_error_m=np.array([7.0]), cost_now=2.0)
    d = policy.decide(both)
    assert d.solve and d.fired == ("E2", "E6")
    assert policy.decide(FIRING["E1"]).fired == ("E1",)


def test_plan_exhaustion_forces_a_solve_whatever_the_rule():
    policy = TriggerPolicy.build(True, "no_fly", TH)
    d = policy.decide(FIRING["E7"])
    assert d.solve and d.fired == ("E7",)


def test_negated_rule():
    policy = TriggerPolicy.build(True, "!E2 & E4", TH)
    assert policy.decide(FIRING["E4"]).solve
    assert not policy.decide(
        snap(centre_error_m=np.array([9.0]), distance_error_m=np.array([[20.0]]))
    ).solve
