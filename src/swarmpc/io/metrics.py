"""Derived series and summary metrics of a run (README, Usage).

Works on plain arrays so that both a fresh :class:`~swarmpc.sim.loop.SimulationLog` and a run folder
read back from disk give the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.rules import CONDITIONS
from swarmpc.core.formation import link_measures
from swarmpc.core.reference import make_reference
from swarmpc.io.proximity import closest_pairs, pair_distances
from swarmpc.io.summary import (
    Chatter,
    InputChatter,
    LastQuarter,
    LinkMetrics,
    LinksAll,
    PhaseSolves,
    PhaseSpan,
    Separation,
    SlotError,
    SolveCounts,
    Summary,
    Timing,
    Tracking,
    ZoneMetrics,
    last_quarter_start,
)
from swarmpc.sim.schedule import formation_schedule, formation_steps

__all__ = ["RunArrays", "Series", "compute_series", "settling_time", "summarise"]


@dataclass(frozen=True)
class Series:
    """Per-step derived quantities; T steps, L links.

    ``centre (T, 2)``, ``centre_error (T,)``, ``links`` names ``"i-j"``, ``pairs`` (i, j),
    ``distance (T, L)``, ``desired_distance (L,)`` (of the first formation),
    ``angle_error (T, L)`` rad, ``desired_distance_series (T, L)`` (of the formation flown at
    each step: phases may change it).
    """

    centre: np.ndarray
    centre_error: np.ndarray
    links: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    distance: np.ndarray
    desired_distance: np.ndarray
    angle_error: np.ndarray
    desired_distance_series: np.ndarray


def compute_series(
    scenario: Scenario,
    names: Sequence[str],
    positions: np.ndarray,
    reference: np.ndarray,
    reference_heading: np.ndarray,
) -> Series:
    """Centre and link errors from positions ``(T, A, 2)`` and the reference ``(T, 2)``, ``(T,)``.

    Returns a :class:`Series`.
    """
    schedule = formation_schedule(scenario)
    which = formation_steps(schedule, positions.shape[0])  # (T,) formation of each step
    col = {n: k for k, n in enumerate(names)}
    centre = positions.mean(axis=1)
    err = np.hypot(*(centre - reference).T)
    pairs = tuple((a, b) for a, b in scenario.communication.links)
    dist = np.empty((positions.shape[0], len(pairs)))
    ang = np.empty_like(dist)
    desired = np.empty_like(dist)
    for k, (a, b) in enumerate(pairs):
        vec = positions[:, col[b]] - positions[:, col[a]]
        desired[:, k] = np.array([f.desired_distance(a, b) for _, f in schedule])[which]
        want = np.array([f.desired_bearing(a, b) for _, f in schedule])[which]
        dist[:, k], ang[:, k] = link_measures(vec, reference_heading, want)
    links = tuple(f"{a}-{b}" for a, b in pairs)
    return Series(centre, err, links, pairs, dist, desired[0].copy(), ang, desired)


def settling_time(values: np.ndarray, limit: float, dt: float) -> float | None:
    """First time after which ``values (T,)`` stays at or below ``limit``; None if it never does."""
    above = np.flatnonzero(~(values <= limit))
    if above.size == 0:
        return 0.0
    last = int(above[-1])
    if last == values.shape[0] - 1:
        return None
    return (last + 1) * dt


def first_time_within(values: np.ndarray, limit: float, dt: float) -> float | None:
    """First time ``values (T,)`` is at or below ``limit``; None if never."""
    hit = np.flatnonzero(values <= limit)
    return float(hit[0] * dt) if hit.size else None


def _quarter(t: int) -> slice:
    return slice(last_quarter_start(t), t)


def _phase_bounds(scenario: Scenario, steps: int) -> list[tuple[str, int, int]]:
    dt = scenario.simulation.dt_s
    phases = scenario.phases
    if not phases:
        return [("all", 0, steps)]
    out = []
    for k, ph in enumerate(phases):
        start = min(steps, round(ph.start_s / dt))
        end = steps if k + 1 == len(phases) else min(steps, round(phases[k + 1].start_s / dt))
        if k == 0 and start > 0:
            out.append(("before " + ph.name, 0, start))
        out.append((ph.name, start, end))
    return out


@dataclass(frozen=True)
class RunArrays:
    """What a run recorded, as plain arrays; T steps, A agents (scenario-file order).

    ``states (T+1, A, 4)`` or ``(T, A, 4)``; ``controls (T, A, 2)``; ``solved (T, A)``;
    ``triggers[t][a]`` the labels that fired; ``evaluations (T, A)``; ``solve_time_s (T, A)``;
    ``fallback (T, A)`` or None.
    """

    names: tuple[str, ...]
    states: np.ndarray
    controls: np.ndarray
    solved: np.ndarray
    triggers: Sequence[Sequence[tuple[str, ...]]]
    evaluations: np.ndarray
    solve_time_s: np.ndarray
    wall_time_s: float = 0.0
    kernel: str = "numpy"
    kernel_threads: int = 1
    fallback: np.ndarray | None = None  # (T, A) 1 where no feasible plan was found

    @property
    def steps(self) -> int:
        """Number of control steps T."""
        return int(self.controls.shape[0])


def summarise(scenario: Scenario, run: RunArrays, series: Series, version: str) -> Summary:
    """The ``summary.json`` metrics of a run (README, Usage)."""
    steps = run.steps
    tolerance = scenario.metrics.convergence_m
    conv = settling_time(series.centre_error, tolerance, scenario.simulation.dt_s)
    return Summary(
        name=scenario.name,
        seed=scenario.simulation.seed,
        version=version,
        algorithm=scenario.solver.algorithm,
        steps=steps,
        dt_s=scenario.simulation.dt_s,
        uavs=tuple(run.names),
        triggered=scenario.trigger.enabled,
        rule=scenario.trigger.rule,
        solves=solve_counts(scenario, run),
        tracking=tracking(scenario, series, steps),
        links=link_metrics(scenario, series, steps),
        links_all=links_all(scenario, series),
        no_fly_zones=zone_metrics(scenario, run),
        last_quarter=last_quarter(run),
        timing=timing(run),
        phases=tuple(
            PhaseSpan(ph, s0 * scenario.simulation.dt_s, s1 * scenario.simulation.dt_s)
            for ph, s0, s1 in _phase_bounds(scenario, steps)
        ),
        kernel=run.kernel,
        kernel_threads=run.kernel_threads,
        separation=separation(scenario, run),
        slots=slot_errors(scenario, run, series),
        chatter=chatter(scenario, run, conv),
        slot_tolerance_m=scenario.metrics.slot_m,
    )


def _count(triggers: Sequence[Sequence[tuple[str, ...]]], k: int, s0: int, s1: int) -> dict:
    per = {label: 0 for label, _ in CONDITIONS}
    for t in range(s0, s1):
        for label in triggers[t][k]:
            per[label] += 1
    return per


def solve_counts(scenario: Scenario, run: RunArrays) -> dict[str, SolveCounts]:
    """Solves per UAV: total, per condition, per phase."""
    steps = run.steps
    bounds = _phase_bounds(scenario, steps)
    return {
        name: SolveCounts(
            total=int(run.solved[:, k].sum()),
            without_triggering=steps,
            per_condition=_count(run.triggers, k, 0, steps),
            per_phase={
                ph: PhaseSolves(
                    int(run.solved[s0:s1, k].sum()), s1 - s0, _count(run.triggers, k, s0, s1)
                )
                for ph, s0, s1 in bounds
            },
        )
        for k, name in enumerate(run.names)
    }


def tracking(scenario: Scenario, series: Series, steps: int) -> Tracking:
    """Centre tracking error against the convergence tolerance (``metrics.convergence_m``)."""
    # Convergence has its own tolerance ([metrics] convergence_m), so that changing a trigger
    # threshold never changes the reported convergence.
    dt, eps_p = scenario.simulation.dt_s, scenario.metrics.convergence_m
    err = series.centre_error
    conv = settling_time(err, eps_p, dt)
    after = err[round(conv / dt) :] if conv is not None else np.zeros(0)
    return Tracking(
        threshold_m=eps_p,
        final_error_m=float(err[-1]),
        final_rms_m=float(np.sqrt(np.mean(err[_quarter(steps)] ** 2))),
        max_second_half_m=float(err[steps // 2 :].max()),
        first_below_threshold_s=first_time_within(err, eps_p, dt),
        max_after_convergence_m=float(after.max()) if after.size else None,
        convergence_time_s=conv,
    )


def link_metrics(scenario: Scenario, series: Series, steps: int) -> dict[str, LinkMetrics]:
    """Distance and angle errors per link over the last quarter."""
    quarter, tol, dt = _quarter(steps), scenario.trigger.distance_m, scenario.simulation.dt_s
    out = {}
    for k, link in enumerate(series.links):
        derr = series.distance[:, k] - series.desired_distance_series[:, k]
        aerr = np.abs(series.angle_error[quarter, k])
        out[link] = LinkMetrics(
            desired_distance_m=float(series.desired_distance_series[-1, k]),  # the one at the end
            mean_distance_last_quarter_m=float(series.distance[quarter, k].mean()),
            max_abs_distance_error_last_quarter_m=float(np.abs(derr[quarter]).max()),
            mean_abs_angle_error_last_quarter_rad=float(aerr.mean()),
            max_abs_angle_error_last_quarter_rad=float(aerr.max()),
            distance_tolerance_m=tol,
            distance_first_within_s=first_time_within(np.abs(derr), tol, dt),
        )
    return out


def links_all(scenario: Scenario, series: Series) -> LinksAll:
    """When the worst link came, and stayed, within ε_d (``trigger.distance_m``)."""
    tol, dt = scenario.trigger.distance_m, scenario.simulation.dt_s
    worst = np.abs(series.distance - series.desired_distance_series).max(axis=1, initial=0.0)
    return LinksAll(first_time_within(worst, tol, dt), settling_time(worst, tol, dt))


def zone_metrics(scenario: Scenario, run: RunArrays) -> tuple[ZoneMetrics, ...]:
    """Clearance of every UAV to each zone's edge (minus its signed distance, where the zone
    was at each step), steps inside, first entry and depth."""
    pos = run.states[..., :2]
    times = np.arange(pos.shape[0])[:, None] * scenario.simulation.dt_s  # (T, 1)
    out = []
    for z in scenario.no_fly_zones:
        signed = z.signed_distance_m(pos, times)  # (T, A), positive inside
        inside = signed >= 0.0
        first_s, first_uav = None, None
        if inside.any():
            t, a = np.argwhere(inside)[0]
            first_s, first_uav = float(t * scenario.simulation.dt_s), run.names[int(a)]
        out.append(
            ZoneMetrics(
                center_m=z.anchor_m,
                radius_m=z.size_m,
                safe_radius_m=z.safe_radius_m,
                min_clearance_m=float((-signed).min()),
                violations=int(inside.sum()),
                first_violation_s=first_s,
                first_violation_uav=first_uav,
                max_depth_m=float(max(0.0, signed.max())),
                polygon_m=z.polygon_m,
                velocity_mps=z.velocity_mps if z.moving else None,
            )
        )
    return tuple(out)


def last_quarter(run: RunArrays) -> dict[str, LastQuarter]:
    """Mean speed, yaw rate, acceleration and heading of each UAV over the last quarter."""
    quarter, states = _quarter(run.steps), run.states[: run.steps]
    out = {}
    for k, name in enumerate(run.names):
        heading = states[quarter, k, 2]
        out[name] = LastQuarter(
            mean_speed_mps=float(states[quarter, k, 3].mean()),
            mean_yaw_rate_radps=float(run.controls[quarter, k, 1].mean()),
            mean_accel_mps2=float(run.controls[quarter, k, 0].mean()),
            mean_heading_deg=math.degrees(
                math.atan2(float(np.sin(heading).mean()), float(np.cos(heading).mean()))
            ),
        )
    return out


def timing(run: RunArrays) -> Timing:
    """Wall time, solve-time median and p95, evaluations."""
    times = run.solve_time_s[run.solved]
    return Timing(
        wall_time_s=run.wall_time_s,
        uav_solves=int(run.solved.sum()),
        solve_time_median_s=float(np.median(times)) if times.size else None,
        solve_time_p95_s=float(np.percentile(times, 95)) if times.size else None,
        evaluations_total=int(run.evaluations.sum()),
        evaluations_per_solve=float(run.evaluations[run.solved].mean()) if times.size else None,
    )


def separation(scenario: Scenario, run: RunArrays) -> Separation:
    """Smallest distance between any two UAVs, the steps (and pairs) closer than the minimum,
    the steps closer than the collision distance, and the fallbacks flown.

    From :func:`~swarmpc.io.proximity.closest_pairs`, as the separation figure; the first step
    below the minimum names its closest pair.
    """
    minimum, dt, names = scenario.safety.min_separation_m, scenario.simulation.dt_s, run.names
    collision = scenario.safety.collision_m
    fallback = run.fallback
    per_uav = (
        {}
        if fallback is None
        else {n: int(c) for n, c in zip(names, fallback.sum(axis=0), strict=True) if c}
    )
    closest = closest_pairs(run.states[..., :2])
    if closest is None:
        return Separation(minimum, None, None, None, 0, None, None, (), collision, 0,
                          sum(per_uav.values()), per_uav)  # fmt: skip
    best = int(np.argmin(closest.distance))
    below = np.flatnonzero(closest.below(minimum))
    first = int(below[0]) if below.size else None

    def pair(step: int) -> tuple[str, str]:
        return names[int(closest.first[step])], names[int(closest.second[step])]

    pairs_below: tuple[tuple[str, str, float], ...] = ()
    if below.size:  # every pair's own closest distance, for the pairs that broke the minimum
        i, j = np.triu_indices(len(names), 1)
        nearest = np.full(i.shape[0], np.inf)
        for _, d in pair_distances(run.states[..., :2]):
            np.minimum(nearest, d.min(axis=0), out=nearest)
        order = np.argsort(nearest, kind="stable")
        pairs_below = tuple(
            (names[i[p]], names[j[p]], float(nearest[p])) for p in order if nearest[p] < minimum
        )
    return Separation(
        minimum_m=minimum,
        min_distance_m=float(closest.distance[best]),
        min_pair=pair(best),
        min_time_s=best * dt,
        steps_below=int(below.size),
        first_below_s=None if first is None else first * dt,
        first_below_pair=None if first is None else pair(first),
        pairs_below=pairs_below,
        collision_m=collision,
        steps_below_collision=int(closest.below(collision).sum()),
        fallbacks=sum(per_uav.values()),
        fallbacks_per_uav=per_uav,
    )


def slot_errors(scenario: Scenario, run: RunArrays, series: Series) -> dict[str, SlotError]:
    """Distance of each UAV from its slot p_c + R(θ_ref) o_i over the last quarter (m).

    From :func:`~swarmpc.io.proximity.slot_error_series`, as the slot-error figure.
    """
    steps = run.steps
    heading = _reference_heading(scenario, steps)
    schedule = formation_schedule(scenario)
    which = formation_steps(schedule, steps)
    slots = np.empty((steps, len(run.names), 2))  # (T, A, 2), each step in its formation
    for k, (_, formation) in enumerate(schedule):
        at = which == k
        slots[at] = formation.slot_positions(series.centre[:steps][at], heading[at],
                                             list(run.names))  # fmt: skip
    err = np.hypot(*(run.states[:steps, :, :2] - slots).transpose(2, 0, 1))[_quarter(steps)]
    return {
        name: SlotError(float(err[:, k].max()), float(np.sqrt(np.mean(err[:, k] ** 2))))
        for k, name in enumerate(run.names)
    }


def _reference_heading(scenario: Scenario, steps: int) -> np.ndarray:
    reference = make_reference(scenario.reference)
    return np.asarray(reference.heading(np.arange(steps) * scenario.simulation.dt_s), dtype=float)


def chatter(scenario: Scenario, run: RunArrays, converged_s: float | None) -> Chatter:
    """Mean |Δu| per step over the input's range, overall and after ``converged_s``."""
    lim = scenario.limits
    spans = (lim.accel_mps2[1] - lim.accel_mps2[0], lim.yaw_rate_radps[1] - lim.yaw_rate_radps[0])
    du = np.abs(np.diff(run.controls, axis=0))  # (T-1, A, 2)
    start = None if converged_s is None else round(converged_s / scenario.simulation.dt_s)
    parts = []
    for c, span in enumerate(spans):
        rel = du[..., c] / span
        after = rel[start:] if start is not None and start < rel.shape[0] else None
        parts.append(
            InputChatter(
                overall=float(rel.mean()) if rel.size else 0.0,
                after_convergence=None if after is None else float(after.mean()),
                worst_uav_after_convergence=None
                if after is None
                else float(after.mean(axis=0).max()),
            )
        )
    return Chatter(accel=parts[0], yaw_rate=parts[1])
