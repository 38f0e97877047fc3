"""Fabricate small run folders in the exact format ``swarmpc run`` writes (SPEC section 8).

The numbers are synthetic but plausible: UAVs converge from their initial offsets onto a
line-abreast formation that follows a circle (or, with zones, a straight line at 30° that bends
around two no-fly zones). They exist to exercise readers, plots and reports, not to test control.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from swarmpc.io.columns import (
    CENTRE_COLUMNS,
    LINK_COLUMNS,
    REFERENCE_COLUMNS,
    TRACE_COLUMNS,
    TRAJECTORY_REQUIRED,
)

DT_S = 0.5
SPEED_MPS = 135.0
SPACING_M = 1000.0
HORIZON = 10
LABELS_TRIGGERED = ("E2", "E3", "E4", "E5", "E6", "E7")


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * angle))


def make_fake_run(
    tmp_path: Path,
    steps: int = 40,
    uavs: int = 3,
    zones: bool = True,
    triggered: bool = True,
    phases: bool | None = None,
    *,
    algorithm: str = "cgwo",
    seed: int = 0,
    folder_name: str | None = None,
    convergence_s: float | None = None,
) -> Path:
    """Write a synthetic run folder and return its path.

    Parameters
    ----------
    tmp_path
        Parent folder; the run goes into ``tmp_path / folder_name``.
    steps, uavs
        T and A.
    zones
        With zones: straight-line reference and two no-fly zones (Example 3 style); without:
        a clockwise circle (Examples 1–2).
    triggered
        Event-triggered solves with labels; otherwise a solve every step with no labels.
    phases
        Whether to write ``[[phase]]`` entries; defaults to ``zones``.
    algorithm
        Solver name written to the scenario and summary; ``"pso"`` converges more slowly.
    seed
        Seed of the synthetic noise.
    folder_name
        Defaults to ``f"{algorithm}-{seed}"``.
    convergence_s
        Time constant of the formation's convergence, s; defaults to a sixth of the run.
    """
    phases = zones if phases is None else phases
    rng = np.random.default_rng(seed)
    folder = tmp_path / (folder_name or f"{algorithm}-{seed}")
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    names = [f"uav{k + 1}" for k in range(uavs)]
    time_s = np.arange(steps) * DT_S
    duration = steps * DT_S
    slow = 1.6 if algorithm == "pso" else 1.0
    tau = (convergence_s or duration / 6.0) * slow

    # Reference and formation slots (along, left), line abreast, uav1 outermost on the left.
    left = (np.arange(uavs)[::-1] - (uavs - 1) / 2) * SPACING_M
    offsets = np.stack([np.zeros(uavs), left], axis=-1)
    if zones:
        heading0 = math.radians(30.0)
        ref_heading = np.full(steps, heading0)
        along = SPEED_MPS * time_s
        ref = np.stack([along * math.cos(heading0), along * math.sin(heading0)], axis=-1)
    else:
        radius = 6000.0
        angle = math.pi / 2 - SPEED_MPS * time_s / radius
        ref = radius * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        ref_heading = angle - math.pi / 2
    cos_h, sin_h = np.cos(ref_heading), np.sin(ref_heading)
    rot = np.stack([np.stack([cos_h, -sin_h], -1), np.stack([sin_h, cos_h], -1)], -2)  # (T,2,2)
    slots = ref[:, None, :] + np.einsum("tij,aj->tai", rot, offsets)
    initial_error = rng.normal(0.0, 250.0, size=(uavs, 2)) + np.array([-300.0, 0.0])
    decay = np.exp(-time_s / tau)[:, None, None]
    wobble = 15.0 * np.sin(time_s / 3.0)[:, None, None] * rng.normal(size=(1, uavs, 1))
    positions = slots + decay * initial_error[None] + decay * wobble

    zone_list: list[dict[str, Any]] = []
    if zones:
        length = SPEED_MPS * duration
        scale = length / 40500.0  # Example 3: 600 steps at 135 m/s
        for fraction, side in ((10000.0 / 40500.0, 1.0), (25000.0 / 40500.0, -1.0)):
            centre = fraction * length * np.array([math.cos(heading0), math.sin(heading0)])
            centre += side * 2000.0 * scale * np.array([-math.sin(heading0), math.cos(heading0)])
            zone_list.append({"center_m": centre.tolist(), "radius_m": 1500.0 * scale,
                              "safe_factor": 1.5})  # fmt: skip
        for zone in zone_list:
            centre, keep_out = np.array(zone["center_m"]), 1.15 * zone["radius_m"]
            delta = positions - centre
            dist = np.linalg.norm(delta, axis=-1, keepdims=True)
            push = np.clip(keep_out - dist, 0.0, None)
            positions = positions + delta / np.maximum(dist, 1e-9) * push

    velocity = np.gradient(positions, DT_S, axis=0)
    heading = np.arctan2(velocity[..., 1], velocity[..., 0])
    speed = np.linalg.norm(velocity, axis=-1)
    accel = np.gradient(speed, DT_S, axis=0)
    yaw_rate = np.gradient(np.unwrap(heading, axis=0), DT_S, axis=0)

    # Solves and the conditions that fired.
    solved = np.ones((steps, uavs), dtype=bool)
    triggers: list[list[list[str]]] = [[[] for _ in names] for _ in range(steps)]
    if triggered:
        since = np.zeros(uavs, dtype=int)
        for t in range(steps):
            near_zone = any(
                np.linalg.norm(positions[t] - np.array(z["center_m"]), axis=-1).min()
                < 1.6 * z["radius_m"]
                for z in zone_list
            )
            for a in range(uavs):
                labels: list[str] = []
                if t == 0:
                    labels = ["E2", "E4"]
                else:
                    probability = 0.2 + 0.7 * math.exp(-time_s[t] / tau)
                    if rng.random() < probability:
                        count = 1 + int(rng.random() < 0.3)
                        labels = sorted(rng.choice(LABELS_TRIGGERED[:-1], count, replace=False))
                    if near_zone and rng.random() < 0.7:
                        labels = sorted({*labels, "E1"})
                    if since[a] + 1 >= HORIZON:
                        labels = sorted({*labels, "E7"})
                solved[t, a] = bool(labels)
                triggers[t][a] = labels
                since[a] = 0 if labels else since[a] + 1
    base = 2.0e3 * np.exp(-time_s / tau)[:, None] * rng.uniform(0.5, 1.5, size=uavs)
    cost = base + 5.0 + rng.uniform(0.0, 2.0, size=(steps, uavs))
    population, iterations = 30, 30
    evaluations_per_solve = 2 * population + iterations * population * (6 if algorithm == "cgwo"
                                                                         else 1)  # fmt: skip

    _write_csv(
        folder / "trajectory.csv",
        TRAJECTORY_REQUIRED,
        (
            [t, f"{time_s[t]:.3f}", name, f"{positions[t, a, 0]:.3f}", f"{positions[t, a, 1]:.3f}",
             f"{heading[t, a]:.6f}", f"{speed[t, a]:.4f}", f"{accel[t, a]:.5f}",
             f"{yaw_rate[t, a]:.6f}", int(solved[t, a]), ";".join(triggers[t][a]),
             f"{cost[t, a]:.6g}" if solved[t, a] else "",
             f"{rng.uniform(0.01, 0.03):.5f}" if solved[t, a] else "",
             evaluations_per_solve if solved[t, a] else 0]
            for t in range(steps)
            for a, name in enumerate(names)
        ),
        # The final state (step T), as swarmpc writes it: inputs and solve columns empty.
        [[steps, f"{steps * DT_S:.3f}", name,
          f"{positions[-1, a, 0] + DT_S * velocity[-1, a, 0]:.3f}",
          f"{positions[-1, a, 1] + DT_S * velocity[-1, a, 1]:.3f}",
          f"{heading[-1, a]:.6f}", f"{speed[-1, a]:.4f}", "", "", "", "", "", "", ""]
         for a, name in enumerate(names)],
    )  # fmt: skip
    _write_csv(
        folder / "reference.csv",
        REFERENCE_COLUMNS,
        ([t, time_s[t], ref[t, 0], ref[t, 1], ref_heading[t]] for t in range(steps)),
    )
    centre = positions.mean(axis=1)
    error = np.linalg.norm(centre - ref, axis=-1)
    _write_csv(
        folder / "centre.csv",
        CENTRE_COLUMNS,
        ([t, time_s[t], centre[t, 0], centre[t, 1], error[t]] for t in range(steps)),
    )
    links = [(names[k], names[k + 1]) for k in range(uavs - 1)]
    link_rows = []
    link_summary = {}
    for i_name, j_name in links:
        i, j = names.index(i_name), names.index(j_name)
        delta = positions[:, j] - positions[:, i]
        distance = np.linalg.norm(delta, axis=-1)
        desired = float(np.linalg.norm(offsets[j] - offsets[i]))
        desired_bearing = math.atan2(*(offsets[j] - offsets[i])[::-1])
        angle_error = _wrap(np.arctan2(delta[:, 1], delta[:, 0]) - ref_heading - desired_bearing)
        for t in range(steps):
            link_rows.append([t, time_s[t], f"{i_name}-{j_name}", i_name, j_name,
                              distance[t], desired, angle_error[t]])  # fmt: skip
        link_summary[f"{i_name}-{j_name}"] = {
            "final_distance_error_m": float(distance[-1] - desired),
            "max_abs_angle_error_rad": float(np.abs(angle_error).max()),
        }
    link_rows.sort(key=lambda row: row[0])
    _write_csv(
        folder / "links.csv",
        LINK_COLUMNS,
        link_rows,
    )  # fmt: skip
    trace_rows = []
    for a, name in enumerate(names):
        start = 5.0e4 * (1 + a)
        rates = rng.uniform(0.5, 0.85, size=iterations) ** (1.0 / slow)
        best = np.minimum.accumulate(start * np.cumprod(np.r_[1.0, rates]) + cost[0, a])
        trace_rows += [[0, name, k, best[k]] for k in range(iterations + 1)]
    _write_csv(folder / "traces.csv", TRACE_COLUMNS, trace_rows)

    # Like the simulator: without [[phase]] entries, summary.json lists one phase "all".
    phase_list = [{"name": "all", "start_s": 0.0, "end_s": duration}]
    if phases:
        fractions = (0.0, 0.15, 0.4, 0.5, 0.75) if zones else (0.0, 0.5)
        starts = [round(f * duration, 3) for f in fractions]
        ends = [*starts[1:], duration]
        phase_list = [
            {"name": f"phase {k + 1}", "start_s": s, "end_s": e}
            for k, (s, e) in enumerate(zip(starts, ends, strict=True))
        ]
    scenario: dict[str, Any] = {
        "name": f"fake-{algorithm}-v1",
        "simulation": {"dt_s": DT_S, "steps": steps, "seed": seed},
        "uav": [
            {"name": n, "position_m": positions[0, a].tolist(),
             "heading_deg": math.degrees(heading[0, a]), "speed_mps": float(speed[0, a])}
            for a, n in enumerate(names)
        ],
        "communication": {"links": [list(link) for link in links], "relay_delay_steps": 0},
        "formation": {"offsets_m": {n: offsets[a].tolist() for a, n in enumerate(names)}},
        "mpc": {"horizon": HORIZON, "integrator": "euler"},
        "solver": {"algorithm": algorithm, "population": population, "iterations": iterations},
        "trigger": {
            "enabled": triggered,
            "rule": "E1 | (E6 & (E2 | E4 | E5)) | E7" if zones else "E2 | E3 | E4 | E7",
            "tracking_m": 6.0, "distance_m": 10.0, "angle_rad": 0.02,
        },
    }  # fmt: skip
    if zones:
        scenario["reference"] = {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 30.0,
                                 "speed_mps": SPEED_MPS}  # fmt: skip
        scenario["no_fly_zone"] = zone_list
    else:
        scenario["reference"] = {"kind": "circle", "center_m": [0.0, 0.0], "radius_m": 6000.0,
                                 "speed_mps": SPEED_MPS, "clockwise": True,
                                 "start_angle_deg": 90.0}  # fmt: skip
    if phases:
        scenario["phase"] = [{"name": p["name"], "start_s": p["start_s"]} for p in phase_list]
    (folder / "scenario.toml").write_text(tomli_w.dumps(scenario), encoding="utf-8")

    below = error < 6.0
    converged = None
    if below[-1]:
        last_above = np.flatnonzero(~below)
        converged = float(time_s[last_above[-1] + 1]) if last_above.size else 0.0
    summary = {
        "name": scenario["name"],
        "seed": seed,
        "version": "0.1.0",
        "algorithm": algorithm,
        "steps": steps,
        "dt_s": DT_S,
        "uavs": names,
        "solves": {
            name: _solve_summary(solved[:, a], [tr[a] for tr in triggers], time_s, phase_list)
            for a, name in enumerate(names)
        },
        "tracking": {
            "threshold_m": 6.0,
            "final_rms_m": float(np.sqrt(np.mean(error[-max(1, steps // 4) :] ** 2))),
            "max_after_convergence_m": None if converged is None
            else float(error[time_s >= converged].max()),
            "convergence_time_s": converged,
        },
        "links": link_summary,
        "no_fly_zones": [
            {
                "center_m": z["center_m"], "radius_m": z["radius_m"],
                "safe_radius_m": 1.5 * z["radius_m"],
                "min_clearance_m": float(
                    (np.linalg.norm(positions - np.array(z["center_m"]), axis=-1)
                     - z["radius_m"]).min()
                ),
                "violations": 0,
            }
            for z in zone_list
        ],
        "last_quarter": {
            name: {
                "mean_speed_mps": float(speed[-steps // 4 :, a].mean()),
                "mean_yaw_rate_radps": float(yaw_rate[-steps // 4 :, a].mean()),
                "mean_heading_deg": float(np.degrees(heading[-steps // 4 :, a]).mean()),
            }
            for a, name in enumerate(names)
        },
        "timing": {"wall_time_s": 1.0, "solve_time_median_s": 0.02, "solve_time_p95_s": 0.03},
        "phases": phase_list,
    }  # fmt: skip
    (folder / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return folder


def _solve_summary(
    solved: np.ndarray, labels: list[list[str]], time_s: np.ndarray, phases: list[dict[str, Any]]
) -> dict[str, Any]:
    def count(mask: np.ndarray) -> dict[str, Any]:
        per: dict[str, int] = {}
        for t in np.flatnonzero(mask & solved):
            for label in labels[t]:
                per[label] = per.get(label, 0) + 1
        return {"total": int((mask & solved).sum()), "steps": int(mask.sum()),
                "per_condition": per}  # fmt: skip

    whole = count(np.ones_like(solved))
    return {
        "total": whole["total"],
        "without_triggering": int(solved.size),
        "per_condition": whole["per_condition"],
        "per_phase": {
            p["name"]: count((time_s >= p["start_s"]) & (time_s < p["end_s"])) for p in phases
        },
    }


def _write_csv(path: Path, header: tuple[str, ...], rows: Any, *more_rows: Any) -> None:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)
        for extra in more_rows:
            writer.writerows(extra)
