"""Read a finished run folder back into arrays, for plots, animations and reports.

A run folder is written by ``swarmpc run`` (see the README). This module only reads it: it never
re-runs anything, so any figure can be regenerated from the folder alone.

Shapes are time-major: T simulation steps, A UAVs (in the scenario's ``[[uav]]`` order), L
communication links (in the order they first appear in ``links.csv``), I optimizer iterations.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmpc.errors import SwarmpcError, check_argument
from swarmpc.io.columns import CENTRE_COLUMNS, REFERENCE_COLUMNS
from swarmpc.io.read_checks import check_same_times, check_scenario, check_summary
from swarmpc.io.read_files import (
    FloatArray,
    Phase,
    Zone,
    _frozen,
    _phases,
    _read_json,
    _read_links,
    _read_per_step,
    _read_toml,
    _read_traces,
    _read_trajectory,
    _scenario_uavs,
    _scenario_zones,
)

__all__ = ["Phase", "RunData", "Zone"]


@dataclass(frozen=True, eq=False, repr=False)
class RunData:
    """Everything a run folder holds, as read-only arrays.

    Build it with :meth:`RunData.load`. All arrays are read-only.

    Attributes
    ----------
    folder
        The run folder.
    name
        Versioned scenario name.
    uavs
        UAV names, ``(A,)``, scenario order.
    dt_s
        Sampling period, s.
    time_s
        Time of each step, ``(T,)``, s.
    positions
        UAV positions at the start of each step, ``(T, A, 2)``, m.
    final_positions, final_heading, final_speed
        State after the last input (``trajectory.csv``'s step-T rows): ``(A, 2)`` m,
        ``(A,)`` rad, ``(A,)`` m/s. A folder written before that row existed gives the
        step T-1 state here.
    heading, speed
        Yaw angle ``(T, A)`` rad (as written, not unwrapped) and speed ``(T, A)`` m/s.
    accel, yaw_rate
        Inputs applied during each step, ``(T, A)``, m/s² and rad/s.
    solved
        Whether the UAV solved its local problem at that step, ``(T, A)`` bool.
    triggers
        Labels of the conditions that fired, nested tuples indexed ``[t][a]``.
    cost
        Optimal cost of the step's solve, ``(T, A)``; NaN where not solved.
    solve_time_s, evaluations
        Wall time of the solve ``(T, A)`` s (NaN if not solved) and objective evaluations
        ``(T, A)`` int.
    reference, reference_heading
        Reference position ``(T, 2)`` m and heading ``(T,)`` rad.
    centre, centre_error
        Formation centre ``(T, 2)`` m and its distance to the reference ``(T,)`` m.
    links
        Link names ``(L,)``, e.g. ``"uav1-uav2"``.
    link_pairs
        ``(uav_i, uav_j)`` of each link ``(L,)``.
    distance
        Distance between the two UAVs of each link, ``(T, L)``, m.
    desired_distance
        Desired distance of each link at step 0, ``(L,)``, m.
    desired_distance_series
        Desired distance per step ``(T, L)``, m (constant unless the formation changes).
    angle_error
        Bearing error of each link relative to the reference heading, ``(T, L)``, rad.
    traces
        UAV name → best-so-far cost per optimizer iteration ``(I+1,)`` of the solve at step 0.
    zones
        No-fly zones.
    phases
        Labelled phases, possibly empty.
    summary
        ``summary.json`` as parsed.
    scenario
        ``scenario.toml`` as parsed.
    plant_columns
        The optional columns of ``trajectory.csv`` the run has (what the controller measured,
        the inputs the plant achieved, a plant's extra states; names in
        :data:`swarmpc.core.schema.PLANT_COLUMNS`), name → ``(T, A)``; empty for the paper's
        plant with exact sensing in still air.
    """

    folder: Path
    name: str
    uavs: tuple[str, ...]
    dt_s: float
    time_s: FloatArray
    positions: FloatArray
    final_positions: FloatArray
    final_heading: FloatArray
    final_speed: FloatArray
    heading: FloatArray
    speed: FloatArray
    accel: FloatArray
    yaw_rate: FloatArray
    solved: NDArray[np.bool_]
    triggers: tuple[tuple[tuple[str, ...], ...], ...]
    cost: FloatArray
    solve_time_s: FloatArray
    evaluations: NDArray[np.int64]
    reference: FloatArray
    reference_heading: FloatArray
    centre: FloatArray
    centre_error: FloatArray
    links: tuple[str, ...]
    link_pairs: tuple[tuple[str, str], ...]
    distance: FloatArray
    desired_distance: FloatArray
    desired_distance_series: FloatArray
    angle_error: FloatArray
    traces: Mapping[str, FloatArray]
    zones: tuple[Zone, ...]
    phases: tuple[Phase, ...]
    summary: Mapping[str, Any]
    scenario: Mapping[str, Any]
    plant_columns: Mapping[str, FloatArray] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"RunData(name={self.name!r}, folder={str(self.folder)!r}, steps={self.steps}, "
            f"uavs={self.uavs!r}, algorithm={self.algorithm!r})"
        )

    @property
    def steps(self) -> int:
        """Number of simulation steps T."""
        return int(self.time_s.shape[0])

    @property
    def track(self) -> FloatArray:
        """Positions of every step and the final state, ``(T+1, A, 2)``, m (for ground tracks)."""
        return np.concatenate([self.positions, self.final_positions[None]])

    @property
    def algorithm(self) -> str:
        """Optimizer name, e.g. ``"cgwo"``."""
        solver = self.scenario.get("solver", {})
        return str(self.summary.get("algorithm", solver.get("algorithm", "?")))

    @property
    def trigger_enabled(self) -> bool:
        """Whether event-triggered re-planning was on."""
        return bool(self.scenario.get("trigger", {}).get("enabled", False))

    @property
    def trigger_rule(self) -> str:
        """The trigger rule, or ``""`` when triggering is off."""
        if not self.trigger_enabled:
            return ""
        return str(self.scenario.get("trigger", {}).get("rule", ""))

    @property
    def tracking_threshold_m(self) -> float:
        """Convergence tolerance of the centre error, m (``[metrics] convergence_m``).

        As used by the summary (``tracking.threshold_m``); folders written before
        ``[metrics]`` existed used the trigger's ε_p.
        """
        tracking = self.summary.get("tracking", {})
        default = self.scenario.get("metrics", {}).get("convergence_m", 6.0)
        return float(tracking.get("threshold_m", default))

    @property
    def angle_threshold_rad(self) -> float:
        """Link angle threshold ε_β, rad."""
        return float(self.scenario.get("trigger", {}).get("angle_rad", 0.02))

    @property
    def convergence_time_s(self) -> float | None:
        """Time after which the centre error stays below ε_p, s; ``None`` if never."""
        value = self.summary.get("tracking", {}).get("convergence_time_s")
        return None if value is None else float(value)

    def solve_counts(self) -> dict[str, int]:
        """Solves per UAV over the whole run."""
        return {uav: int(self.solved[:, a].sum()) for a, uav in enumerate(self.uavs)}

    @classmethod
    def load(cls, folder: str | Path) -> RunData:
        """Read a run folder.

        Parameters
        ----------
        folder
            Folder written by ``swarmpc run``.

        Returns
        -------
        RunData

        Raises
        ------
        SwarmpcError
            If a file is missing or malformed; the message names the file.
        """
        check_argument("RunData.load", "folder", folder, (str, os.PathLike), "a path")
        folder = Path(folder)
        if not folder.is_dir():
            raise SwarmpcError(f"run folder {folder} does not exist or is not a folder")
        try:
            return cls._load(folder)
        except (TypeError, ValueError, KeyError, IndexError, AttributeError, OverflowError,
                RecursionError) as exc:  # fmt: skip
            # A hand-edited file of a shape no check above foresaw: still an input error.
            text = " ".join(str(exc).split())[:200]
            raise SwarmpcError(
                f"run folder {folder}: a file is malformed ({type(exc).__name__}: {text})"
            ) from None

    @classmethod
    def _load(cls, folder: Path) -> RunData:
        scenario = _read_toml(folder / "scenario.toml")
        summary = _read_json(folder / "summary.json")
        uavs = _scenario_uavs(scenario, folder / "scenario.toml")
        traj = _read_trajectory(folder / "trajectory.csv", uavs)
        steps = traj["time_s"].shape[0]
        ref = _read_per_step(folder / "reference.csv", REFERENCE_COLUMNS, steps)
        centre = _read_per_step(folder / "centre.csv", CENTRE_COLUMNS, steps)
        links = _read_links(folder / "links.csv", steps, set(uavs))
        for path, table in (("reference.csv", ref), ("centre.csv", centre), ("links.csv", links)):
            check_same_times(folder / path, table["time_s"], table["lines"], traj["time_s"])
        check_scenario(folder / "scenario.toml", scenario, steps, traj["dt_s"], links["pairs"])
        check_summary(folder / "summary.json", summary, uavs, steps, traj["dt_s"])
        traces = _read_traces(folder / "traces.csv", set(uavs))
        zones = _scenario_zones(scenario, folder / "scenario.toml")
        phases = _phases(scenario, summary, float(traj["time_s"][-1]), float(traj["dt_s"]))
        return cls(
            folder=folder,
            name=str(summary.get("name", scenario.get("name", folder.name))),
            uavs=uavs,
            dt_s=float(traj["dt_s"]),
            time_s=_frozen(traj["time_s"]),
            positions=_frozen(traj["positions"]),
            final_positions=_frozen(traj["final"][:, 0:2]),
            final_heading=_frozen(traj["final"][:, 2]),
            final_speed=_frozen(traj["final"][:, 3]),
            heading=_frozen(traj["heading"]),
            speed=_frozen(traj["speed"]),
            accel=_frozen(traj["accel"]),
            yaw_rate=_frozen(traj["yaw_rate"]),
            solved=_frozen(traj["solved"]),
            triggers=traj["triggers"],
            cost=_frozen(traj["cost"]),
            solve_time_s=_frozen(traj["solve_time_s"]),
            evaluations=_frozen(traj["evaluations"]),
            reference=_frozen(np.stack([ref["x_m"], ref["y_m"]], axis=-1)),
            reference_heading=_frozen(ref["heading_rad"]),
            centre=_frozen(np.stack([centre["x_m"], centre["y_m"]], axis=-1)),
            centre_error=_frozen(centre["error_m"]),
            links=links["names"],
            link_pairs=links["pairs"],
            distance=_frozen(links["distance"]),
            desired_distance=_frozen(links["desired"][0].copy()),
            desired_distance_series=_frozen(links["desired"]),
            angle_error=_frozen(links["angle"]),
            traces={uav: _frozen(trace) for uav, trace in traces.items()},
            zones=zones,
            phases=phases,
            summary=summary,
            scenario=scenario,
            plant_columns={c: _frozen(v) for c, v in traj["plant"].items()},
        )
