"""Derived series and summary metrics of a run (SPEC section 8).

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
from swarmpc.core.formation import wrap_angle
from swarmpc.sim.build import build_formation

__all__ = ["Series", "compute_series", "settling_time", "summarise"]


@dataclass(frozen=True)
class Series:
    """Per-step derived quantities; T steps, L links.

    ``centre (T, 2)``, ``centre_error (T,)``, ``links`` names ``"i-j"``, ``pairs`` (i, j),
    ``distance (T, L)``, ``desired_distance (L,)``, ``angle_error (T, L)`` rad.
    """

    centre: np.ndarray
    centre_error: np.ndarray
    links: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    distance: np.ndarray
    desired_distance: np.ndarray
    angle_error: np.ndarray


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
    formation = build_formation(scenario)
    col = {n: k for k, n in enumerate(names)}
    centre = positions.mean(axis=1)
    err = np.hypot(*(centre - reference).T)
    pairs = tuple((a, b) for a, b in scenario.communication.links)
    dist = np.empty((positions.shape[0], len(pairs)))
    ang = np.empty_like(dist)
    desired = np.empty(len(pairs))
    for k, (a, b) in enumerate(pairs):
        vec = positions[:, col[b]] - positions[:, col[a]]
        dist[:, k] = np.hypot(vec[:, 0], vec[:, 1])
        desired[k] = formation.desired_distance(a, b)
        bearing = np.arctan2(vec[:, 1], vec[:, 0])
        ang[:, k] = wrap_angle(bearing - reference_heading - formation.desired_bearing(a, b))
    return Series(centre, err, tuple(f"{a}-{b}" for a, b in pairs), pairs, dist, desired, ang)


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
    return slice(t - max(1, t // 4), t)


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


def summarise(
    scenario: Scenario,
    names: Sequence[str],
    states: np.ndarray,
    controls: np.ndarray,
    solved: np.ndarray,
    triggers: Sequence[Sequence[tuple[str, ...]]],
    evaluations: np.ndarray,
    solve_time_s: np.ndarray,
    series: Series,
    wall_time_s: float,
    version: str,
) -> dict[str, object]:
    """The ``summary.json`` metrics (see SPEC section 8 and docs/outputs.md).

    ``states (T+1, A, 4)`` or ``(T, A, 4)``; ``controls (T, A, 2)``; ``solved (T, A)``.
    """
    dt = scenario.simulation.dt_s
    steps = controls.shape[0]
    eps_p = scenario.trigger.tracking_m
    quarter = _quarter(steps)
    labels = [label for label, _ in CONDITIONS]

    solves: dict[str, object] = {}
    for k, name in enumerate(names):
        per_cond = {lab: 0 for lab in labels}
        for t in range(steps):
            for lab in triggers[t][k]:
                per_cond[lab] += 1
        per_phase = {}
        for ph, s0, s1 in _phase_bounds(scenario, steps):
            cond = {lab: 0 for lab in labels}
            for t in range(s0, s1):
                for lab in triggers[t][k]:
                    cond[lab] += 1
            per_phase[ph] = {
                "total": int(solved[s0:s1, k].sum()),
                "steps": s1 - s0,
                "per_condition": cond,
            }
        solves[name] = {
            "total": int(solved[:, k].sum()),
            "without_triggering": steps,
            "per_condition": per_cond,
            "per_phase": per_phase,
        }

    err = series.centre_error
    conv = settling_time(err, eps_p, dt)
    after = err[round(conv / dt) :] if conv is not None else np.zeros(0)
    tracking = {
        "threshold_m": eps_p,
        "final_error_m": float(err[-1]),
        "final_rms_m": float(np.sqrt(np.mean(err[quarter] ** 2))),
        "max_second_half_m": float(err[steps // 2 :].max()),
        "first_below_threshold_s": first_time_within(err, eps_p, dt),
        "max_after_convergence_m": float(after.max()) if after.size else None,
        "convergence_time_s": conv,
    }

    dist_tol = scenario.trigger.distance_m
    links = {}
    for k, link in enumerate(series.links):
        derr = series.distance[:, k] - series.desired_distance[k]
        aerr = series.angle_error[:, k]
        links[link] = {
            "desired_distance_m": float(series.desired_distance[k]),
            "mean_distance_last_quarter_m": float(series.distance[quarter, k].mean()),
            "max_abs_distance_error_last_quarter_m": float(np.abs(derr[quarter]).max()),
            "mean_abs_angle_error_last_quarter_rad": float(np.abs(aerr[quarter]).mean()),
            "max_abs_angle_error_last_quarter_rad": float(np.abs(aerr[quarter]).max()),
            "distance_tolerance_m": dist_tol,
            "distance_first_within_s": first_time_within(np.abs(derr), dist_tol, dt),
        }
    all_derr = np.abs(series.distance - series.desired_distance).max(axis=1)
    links_all = {
        "distance_first_within_s": first_time_within(all_derr, dist_tol, dt),
        "distance_settled_s": settling_time(all_derr, dist_tol, dt),
    }

    zones_out = []
    pos = states[..., :2]
    for z in scenario.no_fly_zones:
        d = np.hypot(pos[..., 0] - z.center_m[0], pos[..., 1] - z.center_m[1])
        zones_out.append(
            {
                "center_m": list(z.center_m),
                "radius_m": z.radius_m,
                "safe_radius_m": z.radius_m * z.safe_factor,
                "min_clearance_m": float((d - z.radius_m).min()),
                "violations": int((d <= z.radius_m).sum()),
            }
        )

    last = {}
    for k, name in enumerate(names):
        heading = states[:steps][quarter, k, 2]
        last[name] = {
            "mean_speed_mps": float(states[:steps][quarter, k, 3].mean()),
            "mean_yaw_rate_radps": float(controls[quarter, k, 1].mean()),
            "mean_accel_mps2": float(controls[quarter, k, 0].mean()),
            "mean_heading_deg": math.degrees(
                math.atan2(float(np.sin(heading).mean()), float(np.cos(heading).mean()))
            ),
        }

    times = solve_time_s[solved]
    timing = {
        "wall_time_s": wall_time_s,
        "uav_solves": int(solved.sum()),
        "solve_time_median_s": float(np.median(times)) if times.size else None,
        "solve_time_p95_s": float(np.percentile(times, 95)) if times.size else None,
        "evaluations_total": int(evaluations.sum()),
        "evaluations_per_solve": float(evaluations[solved].mean()) if times.size else None,
    }
    phases = [
        {"name": ph, "start_s": s0 * dt, "end_s": s1 * dt}
        for ph, s0, s1 in _phase_bounds(scenario, steps)
    ]
    return {
        "name": scenario.name,
        "seed": scenario.simulation.seed,
        "version": version,
        "algorithm": scenario.solver.algorithm,
        "steps": steps,
        "dt_s": dt,
        "uavs": list(names),
        "triggered": scenario.trigger.enabled,
        "rule": scenario.trigger.rule,
        "solves": solves,
        "tracking": tracking,
        "links": links,
        "links_all": links_all,
        "no_fly_zones": zones_out,
        "last_quarter": last,
        "timing": timing,
        "phases": phases,
    }
