"""The columns of a run folder's CSV files, once: the writer writes them, the readers require
them, and tests that fake a run folder build their headers from them.

State and input names come from :mod:`swarmpc.core.schema`; a plant's optional columns of
``trajectory.csv`` follow :data:`TRAJECTORY_COLUMNS` (:mod:`swarmpc.io.plant_columns`).
"""

from __future__ import annotations

from swarmpc.core.schema import INPUT_NAMES, STATE_NAMES

__all__ = [
    "CENTRE_COLUMNS",
    "LINK_COLUMNS",
    "REFERENCE_COLUMNS",
    "TRACE_COLUMNS",
    "TRAJECTORY_COLUMNS",
    "TRAJECTORY_REQUIRED",
]

TRAJECTORY_REQUIRED: tuple[str, ...] = (
    "step", "time_s", "uav", *STATE_NAMES, *INPUT_NAMES,
    "solved", "triggers", "cost", "solve_time_s", "evaluations",
)  # fmt: skip
"""The columns a reader requires of ``trajectory.csv`` (files written before ``fallback``
existed have only these)."""

TRAJECTORY_COLUMNS: tuple[str, ...] = (*TRAJECTORY_REQUIRED, "fallback")
"""The columns every ``trajectory.csv`` has, in order. ``fallback`` is 1 where the UAV flew a
plan that breaks a constraint because no feasible one was found (empty on the final row)."""

REFERENCE_COLUMNS: tuple[str, ...] = ("step", "time_s", "x_m", "y_m", "heading_rad")
"""``reference.csv``: the reference point (m) and heading (rad) per step."""

CENTRE_COLUMNS: tuple[str, ...] = ("step", "time_s", "x_m", "y_m", "error_m")
"""``centre.csv``: the formation centre (m) and its distance from the reference (m) per step."""

LINK_COLUMNS: tuple[str, ...] = (
    "step", "time_s", "link", "uav_i", "uav_j", "distance_m", "desired_distance_m",
    "angle_error_rad",
)  # fmt: skip
"""``links.csv``: per step and link, the distance, its desired value (m) and the bearing
error (rad)."""

TRACE_COLUMNS: tuple[str, ...] = ("step", "uav", "iteration", "best_cost")
"""``traces.csv``: the best cost per iteration of the solves at step 0."""
