"""Expand ``[formation] shape`` and ``[communication] topology`` keys into explicit lists.

A file may give the formation as ``offsets_m`` or as ``shape`` + ``spacing_m`` (+
``vee_angle_deg``), and the links as ``links`` or as ``topology`` (+ ``neighbours``) or
``range_m``; never both forms. Expansion happens on the raw tables before validation, so the
validated :class:`~swarmpc.config.schema.Scenario` (and the resolved ``scenario.toml`` of every
run) always holds the explicit ``offsets_m`` and ``links``, with a note saying where they came
from. The geometry is in :mod:`swarmpc.config.generators`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from swarmpc.config import generators
from swarmpc.config.schema import (
    MISSING,
    check_choice,
    check_float,
    check_int,
    check_table,
)
from swarmpc.errors import ScenarioError

__all__ = ["GENERATOR_KEYS", "expand_communication", "expand_formation"]

GENERATOR_KEYS: dict[str, dict[str, tuple[str, str, str]]] = {
    "formation": {
        "shape": ("str", "—", "formation shape: " + " | ".join(generators.SHAPES)),
        "spacing_m": ("float > 0, m", "required with shape", "distance between neighbouring slots"),
        "vee_angle_deg": (
            "float in [0, 90), deg",
            "45",
            "sweep of each wing of a vee behind line abreast (0: a line; towards 90: two trails)",
        ),
    },
    "communication": {
        "topology": ("str", "—", "generated links: " + " | ".join(generators.TOPOLOGIES)),
        "neighbours": ("int ≥ 1", "2", 'k of topology = "nearest": links to the k nearest slots'),
        "range_m": (
            "float > 0, m",
            "—",
            "instead of topology: link every pair of UAVs whose slots are at most this far apart",
        ),
    },
}
"""Input-only keys of ``[formation]`` and ``[communication]``: table → key → (type, default,
meaning), for the docs."""


def _both(table: str, explicit: str, raw: Mapping[str, Any]) -> None:
    """Refuse ``explicit`` (e.g. ``offsets_m``) together with a generator key of ``table``."""
    generated = tuple(GENERATOR_KEYS[table])
    given = [key for key in generated if key in raw]
    if explicit in raw and given:
        raise ScenarioError(
            f"{table}.{given[0]}",
            raw[given[0]],
            f"either {table}.{explicit} or {' / '.join(generated)}, not both",
        )


def expand_formation(raw: Any, names: Sequence[str]) -> tuple[dict[str, Any], str | None]:
    """``[formation]`` with ``shape`` keys replaced by ``offsets_m``; and a note, if expanded.

    Parameters
    ----------
    raw
        The ``[formation]`` table as read.
    names
        UAV names in ``[[uav]]`` order (slot k belongs to ``names[k]``).
    """
    table = dict(check_table(raw, "formation"))
    _both("formation", "offsets_m", table)
    if "shape" not in table:
        for key in ("spacing_m", "vee_angle_deg"):
            if key in table:
                raise ScenarioError(f"formation.{key}", table[key], "formation.shape to go with it")
        return table, None
    shape = check_choice("formation.shape", table.pop("shape"), generators.SHAPES)
    spacing = check_float("formation.spacing_m", table.pop("spacing_m", MISSING), gt=0, le=1e7)
    angle = check_float("formation.vee_angle_deg", table.pop("vee_angle_deg", 45.0), ge=0, lt=90)
    offsets = generators.shape_offsets(shape, len(names), spacing, angle)
    table["offsets_m"] = {name: list(o) for name, o in zip(names, offsets, strict=True)}
    extra = f", vee_angle_deg = {angle:g}" if shape == "vee" else ""
    note = f"formation.offsets_m: generated from shape = {shape!r}, spacing_m = {spacing:g}{extra}"
    return table, note


def expand_communication(
    raw: Any, names: Sequence[str], offsets: Mapping[str, Any]
) -> tuple[dict[str, Any], str | None]:
    """``[communication]`` with ``topology`` / ``range_m`` replaced by ``links``; and a note.

    Parameters
    ----------
    raw
        The ``[communication]`` table as read.
    names
        UAV names in ``[[uav]]`` order.
    offsets
        The (expanded) ``formation.offsets_m`` table, name → [along, left] in m; range and
        nearest links are measured between these slots.

    Raises
    ------
    ScenarioError
        For both forms at once, an unknown topology, or a generated graph that is not connected.
    """
    table = dict(check_table(raw, "communication"))
    _both("communication", "links", table)
    if "topology" in table and "range_m" in table:
        raise ScenarioError(
            "communication.range_m", table["range_m"], "either topology or range_m, not both"
        )
    if "topology" not in table and "range_m" not in table:
        if "neighbours" in table:
            raise ScenarioError(
                "communication.neighbours", table["neighbours"], 'topology = "nearest" with it'
            )
        return table, None
    slots = _slots(names, offsets)
    if "topology" in table:
        topology = check_choice(
            "communication.topology", table.pop("topology"), generators.TOPOLOGIES
        )
        if "neighbours" in table and topology != "nearest":
            raise ScenarioError(
                "communication.neighbours", table["neighbours"], 'topology = "nearest" with it'
            )
        k = check_int("communication.neighbours", table.pop("neighbours", 2), ge=1)
        links = generators.topology_links(topology, slots, neighbours=k)
        how = f"topology = {topology!r}" + (f", neighbours = {k}" if topology == "nearest" else "")
    else:
        range_m = check_float("communication.range_m", table.pop("range_m"), gt=0)
        links = generators.topology_links(None, slots, range_m=range_m)
        how = f"range_m = {range_m:g}"
    generators.check_connected(names, links, how)
    table["links"] = [[names[i], names[j]] for i, j in links]
    return table, f"communication.links: generated from {how}"


def _slots(names: Sequence[str], offsets: Mapping[str, Any]) -> list[tuple[float, float]]:
    slots = []
    for name in names:
        value = offsets.get(name)
        if (
            not isinstance(value, list | tuple)
            or len(value) != 2
            or not all(isinstance(v, int | float) and math.isfinite(v) for v in value)
        ):
            # The formation's own check reports it better; generated links need every slot.
            raise ScenarioError(
                f"formation.offsets_m.{name}", value, "[along, left] in m for every UAV"
            )
        slots.append((float(value[0]), float(value[1])))
    return slots
