"""Reading the mission tables of a file: ``[swarm]``, per-UAV ``limits`` and phase formations.

Helpers of :func:`swarmpc.config.load.parse_scenario`, on the raw tables before validation: a
``[swarm]`` table becomes ``[[uav]]`` entries (:mod:`swarmpc.config.swarm`), a UAV's partial
``limits`` table is completed from the scenario's ``[limits]``, and a phase's ``formation``
table (a shape or explicit offsets, as ``[formation]``) becomes a
:class:`~swarmpc.config.tables.FormationConfig`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from swarmpc.config.build_table import build, located
from swarmpc.config.checks import check_table, check_table_list
from swarmpc.config.expand import expand_formation
from swarmpc.config.schema import PhaseConfig
from swarmpc.config.swarm import generate_uavs, swarm_names
from swarmpc.config.tables import (
    FormationConfig,
    LimitsConfig,
    ReferenceConfig,
    WaypointsReferenceConfig,
)
from swarmpc.errors import ScenarioError

__all__ = ["read_phases", "read_swarm", "read_uav_limits"]

SwarmMaker = Callable[..., tuple[list[dict[str, Any]], str]]


def read_swarm(top: Mapping[str, Any]) -> tuple[list[str], SwarmMaker] | None:
    """With ``[swarm]``: the UAV names it generates, and the function that generates the
    ``[[uav]]`` entries once the formation is expanded; ``None`` without it."""
    if "swarm" not in top:
        return None
    if "uav" in top:
        raise ScenarioError("swarm", dict(check_table(top["swarm"], "swarm")),
                            "either [swarm] or [[uav]] entries, not both")  # fmt: skip
    return swarm_names(top["swarm"]), _swarm_maker(top["swarm"])


def _swarm_maker(raw: Any) -> SwarmMaker:
    def make(
        formation: Mapping[str, Any],
        reference: ReferenceConfig,
        limits: LimitsConfig,
        top: Mapping[str, Any],
        seed: int,
    ) -> tuple[list[dict[str, Any]], str]:
        from swarmpc.config.mission import TURN_FRACTION, yaw_rate_limit
        from swarmpc.core.reference import make_reference, min_turn_radius

        if isinstance(reference, WaypointsReferenceConfig) and reference.turn_radius_m is None:
            radius = min_turn_radius(max(reference.speed_mps), yaw_rate_limit(limits),
                                     TURN_FRACTION)  # fmt: skip
            reference = dataclasses.replace(reference, turn_radius_m=radius)
        ref = make_reference(reference)
        x, y = (float(v) for v in ref.position(0.0))
        speeds = getattr(reference, "speed_mps", 0.0)
        speed = float(speeds[0] if isinstance(speeds, tuple) else speeds)
        safety = check_table(top.get("safety", {}), "safety")
        minimum = safety.get("min_separation_m", 100.0)
        if not isinstance(minimum, int | float) or isinstance(minimum, bool):
            minimum = 100.0  # the [safety] table reports it
        offsets = formation.get("offsets_m", {})
        offsets = offsets if isinstance(offsets, Mapping) else {}
        names = swarm_names(raw)
        if top.get("swarm", {}).get("start", "slots") == "slots":
            for name in names:
                if name not in offsets:
                    raise ScenarioError("swarm.start", "slots",
                                        f"a formation slot for {name} (formation.offsets_m)")
        return generate_uavs(raw, offsets, (x, y), float(ref.heading(0.0)), speed,
                             float(minimum), seed)  # fmt: skip

    return make


def read_uav_limits(uav_raw: Any, top: Mapping[str, Any]) -> Any:
    """``uav_raw`` with each entry's partial ``limits`` table completed from ``[limits]`` and
    built into a :class:`LimitsConfig` (errors named ``uav[k].limits.<field>``)."""
    if not isinstance(uav_raw, list):
        return uav_raw
    out = []
    for k, entry in enumerate(uav_raw):
        if isinstance(entry, Mapping) and "limits" in entry:
            own = dict(check_table(entry["limits"], f"uav[{k}].limits"))
            base = dict(check_table(top.get("limits", {}), "limits"))
            with located("limits", f"uav[{k}].limits"):
                limits = build(LimitsConfig, {**base, **own}, f"uav[{k}].limits")
            entry = {**entry, "limits": limits}
        out.append(entry)
    return out


def read_phases(
    raw: Any, names: Sequence[str], formation: Mapping[str, Any]
) -> tuple[tuple[Any, ...], list[str]]:
    """The ``[[phase]]`` records, each ``formation`` expanded (bands default to
    ``[formation]``'s), and the notes of the expansions."""
    notes: list[str] = []
    phases = []
    for k, entry in enumerate(check_table_list(raw, "phase")):
        where = f"phase[{k}]"
        entry = dict(entry)
        if "formation" in entry:
            own = check_table(entry["formation"], f"{where}.formation")
            for key in ("distance_band_m", "angle_band_deg"):
                if key in own:
                    raise ScenarioError(f"{where}.formation.{key}", own[key],
                                        "no band here: [formation]'s bands hold in every phase")
            with located("formation", f"{where}.formation"):
                table, note = expand_formation(entry["formation"], names)
                offsets = check_table(table.get("offsets_m"), "formation.offsets_m")
                table["offsets_m"] = tuple(offsets.items())
                bands = {key: formation[key] for key in ("distance_band_m", "angle_band_deg")
                         if key in formation}  # fmt: skip
                entry["formation"] = build(FormationConfig, {**bands, **table}, "formation")
            if note:
                notes.append(f"{where}.{note}")
        with located("phase", where):
            phases.append(build(PhaseConfig, entry, where))
    return tuple(phases), notes


def phase_formation(phase: Any) -> FormationConfig | None:
    """A phase's formation, if it changes it."""
    f = getattr(phase, "formation", None)
    return f if isinstance(f, FormationConfig) else None
