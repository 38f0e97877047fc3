"""Separation between UAVs (ours, docs/method.md): zero beyond ``min_separation_m``, a steep
quadratic inside it, over every other UAV whose estimate is held and can come within reach."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmpc.cost.base import Candidates, LocalData, StepTerm, register

__all__ = [
    "SeparationReach",
    "avoid_steps",
    "departure_bound",
    "replan_margin",
    "separation_lookahead",
]


def departure_bound(
    controls: np.ndarray,
    accel: tuple[float, float],
    yaw_rate: tuple[float, float],
    speed: tuple[float, float],
    dt: float,
    rk4: bool = False,
) -> np.ndarray:
    """How far any plan inside the input box can depart from the plan ``controls``, per step.

    Both plans start from the same state. Returns ``R (H,)`` (m): at step k = 1..H the position
    of any plan with inputs in ``accel`` × ``yaw_rate`` lies within ``R[k − 1]`` of the position
    of ``controls (H, 2)`` ([a, ω] per step; the plan itself may lie anywhere).

    Why it holds (forward Euler, p_{k+1} = p_k + dt v_k e(θ_k), e(θ) = (cos θ, sin θ)): the
    inputs differ by at most δa_j = max(a_hi − â_j, â_j − a_lo) and δω_j likewise, so the
    headings by Δθ_k ≤ dt Σ_{j<k} δω_j and the speeds by Δv_k ≤ min(dt Σ_{j<k} δa_j,
    v_max − v_min) (clipping to the speed box never widens a gap). Then
    |v e(θ) − v' e(θ')| ≤ |v − v'| + v' |e(θ) − e(θ')| ≤ Δv_k + v_max min(Δθ_k, 2), at most
    2 v_max, and the position gaps add up step by step. For ``rk4`` the stages inside step k
    run at θ_k + c dt ω_k and v_k + c dt a_k (c ≤ 1, the speed unclipped), so the step's own
    input gap is added and v_max grows by dt max|a|.
    """
    controls = np.asarray(controls, dtype=float)
    da = np.maximum(accel[1] - controls[:, 0], controls[:, 0] - accel[0])
    dw = np.maximum(yaw_rate[1] - controls[:, 1], controls[:, 1] - yaw_rate[0])
    # Gaps of speed and heading before step k's input acts: k = 0 has none (same state).
    dv = np.minimum(dt * np.concatenate(([0.0], np.cumsum(da)[:-1])), speed[1] - speed[0])
    dth = dt * np.concatenate(([0.0], np.cumsum(dw)[:-1]))
    v_top = speed[1]
    if rk4:
        dv = dv + dt * da
        dth = dth + dt * dw
        v_top += dt * max(abs(accel[0]), abs(accel[1]))
    per_step = dt * np.minimum(dv + v_top * np.minimum(dth, 2.0), 2.0 * v_top)
    return np.cumsum(per_step)


def replan_margin(
    accel: tuple[float, float],
    yaw_rate: tuple[float, float],
    speed: tuple[float, float],
    dt: float,
    rk4: bool = False,
) -> float:
    """Default ``safety.margin_m`` (m): twice the most a new plan can depart from the previous
    one by the first step its input moves the position: 2 R(2) of a plan at a corner of the
    input box (:func:`departure_bound`) for forward Euler, 2 R(1) for RK4 (whose first step
    already feels the input); 25 m with the default limits (±5 m/s², ±0.1 rad/s, 200 m/s,
    dt 0.5 s).

    The separating half-planes keep ``min_separation + margin`` at the planning steps; the
    margin is what is left for the closing between two steps and for a plant that flies wide of
    the plan (on the crossing benchmark the closest pairs came to 111–125 m).
    """
    corner = np.tile([accel[0], yaw_rate[0]], (2, 1))
    return 2.0 * float(departure_bound(corner, accel, yaw_rate, speed, dt, rk4)[0 if rk4 else 1])


def avoid_steps(min_separation: float, speed_min: float, yaw_rate_max: float, dt: float) -> int:
    """Steps a UAV needs to move ``min_separation`` aside of its straight path, plus two.

    At the slowest speed v and the largest turn rate ω the sideways offset after t seconds is
    (v/ω)(1 − cos ωt); the two extra steps are the one before an input moves the position
    (forward Euler) and the one before a new plan reaches the other UAVs (it is sent at the
    next step). A UAV that cannot move that far aside by turning needs half a circle.
    """
    if min_separation <= 0.0:
        return 0
    if yaw_rate_max <= 0.0:
        raise ValueError(f"yaw_rate_max must be > 0 to turn aside, got {yaw_rate_max}")
    ratio = 1.0 - min_separation * yaw_rate_max / max(speed_min, 1e-9)
    seconds = (math.acos(ratio) if ratio > -1.0 else math.pi) / yaw_rate_max
    return math.ceil(seconds / dt - 1e-9) + 2


def separation_lookahead(
    min_separation: float, speed_min: float, yaw_rate_max: float, dt: float, horizon: int
) -> int:
    """Steps L of the separation constraint's look-ahead: three times :func:`avoid_steps`, at
    most H.

    A conflict between two plans enters the constraint at its far end (the step new to the
    shifted plan), and in a crowd the first UAV to move aside makes the next one move, and that
    one a third, so L leaves time for three sidesteps: 40 steps (20 s, the whole default
    horizon; three sidesteps would be 42). With one sidestep (14 steps) a mirror of 50 UAVs,
    every UAV crossing the middle at once, came to 91 m on one of five seeds; with two (28), a
    shuffled grid of 50 and a group swap of 32 came to 67 m and 96 m, each on one seed of five,
    a pair locked on a conflict that entered 14 s ahead; with three, every run of the crossing
    benchmark's 32 and 50 UAVs kept 100 m (docs/method.md).
    """
    return min(3 * avoid_steps(min_separation, speed_min, yaw_rate_max, dt), horizon)


@dataclass(frozen=True)
class SeparationReach:
    """Which other UAVs enter UAV i's separation term (keeps the term cheap at N = 100).

    Other UAV m enters when its estimated path o_m(k) comes within ``min_distance`` plus a
    margin of UAV i's own estimated path p̂_i(k) (its previous plan shifted: what the others
    hold of it) at some step k = 1..H:

        |p̂_i(k) − o_m(k)| < d_min + R(min(k, L)),

    with R the :func:`departure_bound` of i's plan (how far any candidate can be from p̂_i)
    and L = ``lookahead`` steps. For k ≤ L this is exact: a UAV left out costs nothing to any
    candidate there. Beyond L the margin stops growing (over the whole 20 s default horizon R
    reaches ~5 km, which would put every UAV of a compact formation in every term): a
    candidate left free to head for an excluded UAV later than L steps ahead becomes, once
    adopted, i's estimated path, which then comes within d_min of o_m at ≥ L − 1 steps ahead,
    so from the next step m is in i's term and i in m's (the test is symmetric in the two
    estimated paths) with at least :func:`avoid_steps` left to move aside. With H ≤ L the
    pruning is exact over the whole horizon. L is one sidestep (:func:`avoid_steps`), shorter
    than the constraint's look-ahead (:func:`separation_lookahead`, three): the others within
    one sidestep's reach are constrained over three, and the reach of two (4 km with the
    defaults, against 0.6 km) would put most of a 100-UAV grid in every problem (+22 % of
    time per step for the same outcome on the crossing benchmark).

    Units: m, s, m/s, m/s², rad/s; boxes are (low, high).
    """

    min_distance: float
    accel: tuple[float, float]
    yaw_rate: tuple[float, float]
    speed: tuple[float, float]
    dt: float
    lookahead: int
    rk4: bool = False

    @classmethod
    def from_limits(
        cls,
        min_distance: float,
        accel: tuple[float, float],
        yaw_rate: tuple[float, float],
        speed: tuple[float, float],
        dt: float,
        horizon: int,
        integrator: str = "euler",
    ) -> SeparationReach:
        """The reach test of a scenario's limits; L = :func:`avoid_steps` (at most H)."""
        turn = max(abs(yaw_rate[0]), abs(yaw_rate[1]))
        lookahead = min(avoid_steps(min_distance, speed[0], turn, dt), horizon)
        return cls(min_distance, accel, yaw_rate, speed, dt, lookahead, integrator == "rk4")

    def margins(self, controls: np.ndarray) -> np.ndarray:
        """R(min(k, L)) for k = 1..H, ``(H,)`` m, of own plan ``controls (H, 2)``."""
        bound = departure_bound(controls, self.accel, self.yaw_rate, self.speed, self.dt,
                                self.rk4)  # fmt: skip
        if self.lookahead < bound.shape[0]:
            bound[self.lookahead :] = bound[self.lookahead - 1] if self.lookahead else 0.0
        return bound

    def near(
        self,
        own: np.ndarray,
        others: np.ndarray,
        controls: np.ndarray,
        extra: np.ndarray | None = None,
        share: np.ndarray | None = None,
    ) -> np.ndarray:
        """Which others enter the term: ``own (H, 2)`` p̂_i(1..H), ``others (M, H, 2)``
        o_m(1..H), ``controls (H, 2)`` i's plan, ``extra (M,)`` m added to ``min_distance``
        for each other (a widened keep-out), ``share (M,)`` the part of each pair's slack i
        takes (the margin R is divided by it: a half-plane that lets i move its share of the
        slack towards m is out of every candidate's reach when R ≤ share × slack); returns
        ``(M,)`` bool."""
        gap = others - own
        dist = np.hypot(gap[..., 0], gap[..., 1])
        margin = self.margins(controls)
        if share is not None:
            margin = margin[None] / np.asarray(share, dtype=float)[:, None]
        limit = self.min_distance + margin
        if extra is not None:
            limit = limit + np.asarray(extra, dtype=float)[:, None]
        return np.any(dist < limit, axis=-1)


@register
@dataclass(frozen=True)
class SeparationTerm(StepTerm):
    """Σ_k Σ_m (max(0, 1 − d_im(k)/d_min))²: closing inside d_min costs, quadratically in depth.

    ``d_min`` in m (0 disables the term). The others ``m`` are ``LocalData.others_positions``
    (the agent puts there only UAVs that can come within reach over the horizon).
    """

    min_distance: float
    name: str = "separation"

    @classmethod
    def example(cls, rng: np.random.Generator) -> SeparationTerm:
        """A random instance (for the generic tests)."""
        return cls(float(rng.uniform(80.0, 200.0)))

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray | None:
        positions, mask = data.others()
        if self.min_distance <= 0.0 or positions.shape[-3] == 0:
            return None
        inv = 1.0 / self.min_distance
        total = np.zeros(cand.x.shape)
        for m in range(positions.shape[-3]):
            dx = positions[..., m, None, :, 0] - cand.x
            dy = positions[..., m, None, :, 1] - cand.y
            gap = np.maximum(1.0 - np.sqrt(dx * dx + dy * dy) * inv, 0.0)
            total += gap * gap * mask[..., m, None, None]
        return total

    def symbolic(self, cand: Any, sym: Any) -> Any:
        import casadi as ca

        total = 0.0
        if self.min_distance <= 0.0:
            return total
        inv = 1.0 / self.min_distance
        for track, mask in zip(sym.others_positions, sym.others_mask, strict=True):
            for (px, py), (ox, oy) in zip(cand.positions, track, strict=True):
                dx, dy = ox - px, oy - py
                gap = ca.fmax(1.0 - ca.sqrt(dx * dx + dy * dy) * inv, 0.0)
                total += gap * gap * mask
        return total
