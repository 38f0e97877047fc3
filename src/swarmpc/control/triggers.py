"""Event-triggered re-planning (docs/method.md, paper Algorithm 2).

Each condition E1..E7 is a small predicate over a :class:`TriggerSnapshot` (what UAV i knows at
step t, k steps after its last solve) that returns the reason it fired, or ``None``. A
:class:`TriggerPolicy` combines them with a rule such as ``E1 | (E6 & (E2 | E4 | E5)) | E7``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from swarmpc.control.rules import CONDITIONS, Rule, parse_rule

__all__ = [
    "CONDITION_PREDICATES",
    "TriggerDecision",
    "TriggerPolicy",
    "TriggerSnapshot",
    "TriggerThresholds",
]


@dataclass(frozen=True)
class TriggerThresholds:
    """Thresholds of the conditions (docs/method.md, scenario ``[trigger]``)."""

    tracking_m: float = 6.0
    neighbour_state_m: float = 5.0
    distance_m: float = 10.0
    angle_rad: float = 0.02
    cost_change: float = 0.05
    max_interval_steps: int = 10
    predict_steps: int = 0


@dataclass(frozen=True)
class TriggerSnapshot:
    """What one UAV knows when it decides whether to re-solve.

    Attributes
    ----------
    steps_since_solve
        k_i, steps since the last solve (``max_interval_steps`` or more when no plan exists).
    zone_inward
        Per zone, True when the UAV is inside the safe ring (d ≤ d_safe) heading inwards.
    centre_error_m
        Estimated centre error now and predicted for the next ``predict_steps`` steps,
        shape ``(p+1,)``.
    distance_error_m, angle_error_rad
        |d_ij − d_ij^des| and |wrap(β_ij − θ_ref − β_ij^des)| per link, now and predicted,
        shape ``(p+1, J)``.
    neighbour_deviation_m
        Distance of each neighbour's received position from the prediction of it made at the
        last solve, shape ``(J,)``; empty when there is no prediction.
    cost_now, cost_at_solve
        Stored plan's cost re-evaluated now, and its cost at the last solve (NaN if none).
    plan_violation_m
        How far the stored plan breaks the separation and zone constraints against the
        estimates of now (m summed over the horizon; 0: it keeps them, or it was not checked).
    """

    steps_since_solve: int
    zone_inward: np.ndarray
    centre_error_m: np.ndarray
    distance_error_m: np.ndarray
    angle_error_rad: np.ndarray
    neighbour_deviation_m: np.ndarray
    cost_now: float
    cost_at_solve: float
    plan_violation_m: float = 0.0


Predicate = Callable[[TriggerSnapshot, TriggerThresholds], "str | None"]


def _no_fly(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    hit = np.flatnonzero(s.zone_inward)
    return f"heading into the safe ring of zone {int(hit[0])}" if hit.size else None


def _exceeds(values: np.ndarray, limit: float, unit: str, what: str) -> str | None:
    if values.size == 0:
        return None
    worst = float(np.max(values))
    if worst > limit:
        return f"{what} {worst:.3g} {unit} > {limit:.3g} {unit}"
    return None


def _tracking(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    return _exceeds(s.centre_error_m, th.tracking_m, "m", "centre error")


def _neighbour_state(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    return _exceeds(s.neighbour_deviation_m, th.neighbour_state_m, "m", "neighbour deviation")


def _distance(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    return _exceeds(s.distance_error_m, th.distance_m, "m", "link distance error")


def _angle(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    return _exceeds(s.angle_error_rad, th.angle_rad, "rad", "link angle error")


def _cost_change(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    if not np.isfinite(s.cost_at_solve):
        return "no cost recorded at the last solve"
    ref = max(abs(s.cost_at_solve), 1e-12)
    change = abs(s.cost_now - s.cost_at_solve) / ref
    if not np.isfinite(change) or change > th.cost_change:
        return f"plan cost changed by {change:.1%} > {th.cost_change:.1%}"
    return None


def _max_interval(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    if s.steps_since_solve >= th.max_interval_steps:
        return f"{s.steps_since_solve} steps since the last solve ≥ {th.max_interval_steps}"
    return None


def _conflict(s: TriggerSnapshot, th: TriggerThresholds) -> str | None:
    if s.plan_violation_m > 0.0:
        return f"the stored plan breaks separation or a zone by {s.plan_violation_m:.3g} m"
    return None


CONDITION_PREDICATES: dict[str, Predicate] = {
    "E1": _no_fly,
    "E2": _tracking,
    "E3": _neighbour_state,
    "E4": _distance,
    "E5": _angle,
    "E6": _cost_change,
    "E7": _max_interval,
    "E8": _conflict,
}
assert tuple(CONDITION_PREDICATES) == tuple(label for label, _ in CONDITIONS)


@dataclass(frozen=True)
class TriggerDecision:
    """Whether to solve, the labels that fired (in E1..E7 order) and why."""

    solve: bool
    fired: tuple[str, ...]
    reasons: tuple[str, ...]


@dataclass(frozen=True)
class TriggerPolicy:
    """An event-triggered rule over the conditions, or ``enabled=False`` to solve every step."""

    enabled: bool
    rule: Rule | None
    thresholds: TriggerThresholds

    @classmethod
    def build(cls, enabled: bool, rule_text: str, thresholds: TriggerThresholds) -> TriggerPolicy:
        rule = parse_rule(rule_text) if enabled else None
        return cls(enabled, rule, thresholds)

    @property
    def needed(self) -> frozenset[str]:
        """Labels whose predicates must be evaluated (E7 and E8 always: they force a solve)."""
        if self.rule is None:
            return frozenset({"E7", "E8"})
        return self.rule.labels | {"E7", "E8"}

    def decide(self, snapshot: TriggerSnapshot) -> TriggerDecision:
        """Evaluate the needed conditions and the rule; plan exhaustion (E7) and a stored plan
        that breaks a constraint (E8) always solve."""
        fired: dict[str, bool] = {}
        reasons: list[str] = []
        for label, predicate in CONDITION_PREDICATES.items():
            if label not in self.needed:
                fired[label] = False
                continue
            reason = predicate(snapshot, self.thresholds)
            fired[label] = reason is not None
            if reason is not None:
                reasons.append(f"{label}: {reason}")
        exhausted = fired["E7"] or fired["E8"]
        if self.rule is None:
            solve = True
        else:
            solve = exhausted or self.rule.evaluate(fired)
        labels = tuple(label for label, on in fired.items() if on) if solve else ()
        return TriggerDecision(solve, labels, tuple(reasons) if solve else ())
