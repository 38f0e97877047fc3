"""``[swarm]``: generate the ``[[uav]]`` table from a count and a start pattern.

A file gives either ``[[uav]]`` entries or a ``[swarm]`` table, never both. The reader turns
``[swarm]`` into explicit ``[[uav]]`` entries before validation, so the validated scenario (and
the resolved ``scenario.toml`` of every run) lists every UAV, with a note saying how they were
generated.

Start patterns, all placed around the reference's start point ``r(0)`` and turned to its start
heading ``θ_ref(0)`` (frame: [along-track, left]):

- ``slots``: each UAV on its formation slot (``[formation]``, slot k for UAV k);
- ``line``: line abreast, ``spacing_m`` apart;
- ``block``: a filled lattice ``spacing_m`` apart, ``ceil(sqrt(N))`` columns (the ``grid`` shape);
- ``random``: uniformly in the disc of radius ``scatter_m``.

Each start (but for ``random``, which is scattered already) is then moved by a uniform random
point of the disc of radius ``scatter_m``, and each heading by a uniform draw in
``±heading_scatter_deg``. Draws come from ``default_rng([seed, SWARM_STREAM])`` (the
scenario's seed; a stream of its own, so no other draw moves). **Separation**: no two starts are
ever nearer than ``[safety] min_separation_m``. ``line`` and ``block`` refuse a ``spacing_m``
below it; every scattered draw that would come nearer than it to a start already placed is
rejected and drawn again (at most :data:`MAX_DRAWS` times per UAV), and a set-up where that
does not succeed (the disc too small for the count, slots nearer than the minimum without
scatter) is refused with a message saying what to change.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from swarmpc.config import generators
from swarmpc.config.checks import (
    MISSING,
    check_choice,
    check_float,
    check_int,
    check_keys,
    check_str,
    check_table,
    check_uav_name,
)
from swarmpc.errors import ScenarioError

__all__ = ["MAX_DRAWS", "STARTS", "SWARM_KEYS", "SWARM_STREAM", "generate_uavs", "swarm_names"]

STARTS = ("slots", "line", "block", "random")
SWARM_STREAM = zlib.crc32(b"swarm-start")
"""Key of the start draws' random stream: ``default_rng([seed, SWARM_STREAM])``."""
MAX_DRAWS = 1000
"""Draws per UAV before a scattered start that keeps the separation counts as impossible."""
MAX_COUNT = 10_000

SWARM_KEYS: dict[str, tuple[str, str, str]] = {
    "count": ("int ≥ 2", "required", "number of UAVs"),
    "name_prefix": (
        "str", '`"uav"`',
        "UAV k is named prefix + k, zero-padded to the width of count (`uav01` … `uav20`)"),
    "start": ("str", '`"slots"`', "start pattern: " + ", ".join(f'`"{s}"`' for s in STARTS)),
    "spacing_m": (
        "float ≥ `safety.min_separation_m`, m", "2 · `safety.min_separation_m`",
        '`line` and `block`: distance between neighbouring starts'),
    "scatter_m": (
        "float ≥ 0, m", "`0.0`",
        "each start moved by a uniform random point of a disc of this radius (`random`: the "
        "disc, around the reference start, that all starts are drawn in; required > 0)"),
    "heading_scatter_deg": (
        "float in [0, 180], deg", "`0.0`",
        "each start heading is the reference's plus a uniform draw in ± this"),
    "speed_mps": ("float > 0, m/s", "the reference speed at t = 0", "every UAV's start speed"),
}  # fmt: skip
"""The ``[swarm]`` keys: key → (type, default, meaning), for the docs."""


def swarm_names(raw: Any) -> list[str]:
    """UAV names of a ``[swarm]`` table (checking ``count`` and ``name_prefix``)."""
    table = check_table(raw, "swarm")
    check_keys(table, "swarm", tuple(SWARM_KEYS))
    count = check_int("swarm.count", table.get("count", MISSING), ge=2, le=MAX_COUNT)
    prefix = check_str("swarm.name_prefix", table.get("name_prefix", "uav"))
    width = len(str(count))
    names = [f"{prefix}{k + 1:0{width}d}" for k in range(count)]
    check_uav_name("swarm.name_prefix", names[0])
    return names


def generate_uavs(
    raw: Any,
    offsets: Mapping[str, Sequence[float]],
    start: tuple[float, float],
    heading_rad: float,
    speed_mps: float,
    min_separation_m: float,
    seed: int,
) -> tuple[list[dict[str, Any]], str]:
    """The ``[[uav]]`` entries of ``[swarm]`` table ``raw``, and a note saying how.

    Parameters
    ----------
    raw
        The ``[swarm]`` table as read.
    offsets
        The expanded formation slots, name → [along, left] in m (used by ``start = "slots"``).
    start, heading_rad, speed_mps
        The reference's start point (m), heading (rad) and speed (m/s) at t = 0.
    min_separation_m
        ``[safety] min_separation_m``: no two starts nearer.
    seed
        The scenario's master seed.

    Raises
    ------
    ScenarioError
        For a bad key or value, or starts that cannot keep the separation.
    """
    table = check_table(raw, "swarm")
    names = swarm_names(table)
    n = len(names)
    pattern = check_choice("swarm.start", table.get("start", "slots"), STARTS)
    scatter = check_float("swarm.scatter_m", table.get("scatter_m", 0.0), ge=0, le=1e7)
    turn = check_float("swarm.heading_scatter_deg", table.get("heading_scatter_deg", 0.0),
                       ge=0, le=180)  # fmt: skip
    speed = check_float("swarm.speed_mps", table.get("speed_mps", speed_mps), gt=0)
    spacing = 2.0 * min_separation_m if min_separation_m > 0 else 200.0
    if "spacing_m" in table:
        if pattern not in ("line", "block"):
            raise ScenarioError("swarm.spacing_m", table["spacing_m"],
                                'start = "line" or "block" to go with it')  # fmt: skip
        spacing = check_float("swarm.spacing_m", table["spacing_m"], gt=0, le=1e7)
        if spacing < min_separation_m:
            raise ScenarioError(
                "swarm.spacing_m", spacing,
                f"at least safety.min_separation_m ({min_separation_m:g} m): starts nearer "
                "than the minimum")  # fmt: skip
    rng = np.random.default_rng([seed, SWARM_STREAM])
    if pattern == "random":
        if scatter <= 0:
            raise ScenarioError("swarm.scatter_m", scatter, 'a radius > 0 with start = "random"')
        # Random sequential packing of discs fills about half the area at best.
        need = n * (min_separation_m / 2) ** 2 * math.pi / 0.5
        if need > math.pi * scatter**2:
            raise ScenarioError(
                "swarm.scatter_m", scatter,
                f"at least {math.sqrt(need / math.pi):.0f} m: {n} starts at least "
                f"{min_separation_m:g} m apart do not fit in a disc of {scatter:g} m")  # fmt: skip
        base = np.zeros((n, 2))
    else:
        if pattern == "slots":
            local = [(float(offsets[n][0]), float(offsets[n][1])) for n in names]
        else:
            shape = "line" if pattern == "line" else "grid"
            local = generators.shape_offsets(shape, n, spacing)
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        base = np.array([(a * c - b * s, a * s + b * c) for a, b in local])
    base = base + np.asarray(start, dtype=float)
    placed = _scatter(base, scatter, min_separation_m, rng, pattern)
    headings = math.degrees(heading_rad) + rng.uniform(-turn, turn, n) if turn else None
    uavs = []
    for k, name in enumerate(names):
        heading = math.degrees(heading_rad) if headings is None else float(headings[k])
        uavs.append({"name": name, "position_m": [round(float(v), 6) for v in placed[k]],
                     "heading_deg": round(heading, 9), "speed_mps": speed})  # fmt: skip
    how = f"count = {n}, start = {pattern!r}"
    if pattern in ("line", "block"):
        how += f", spacing_m = {spacing:g}"
    how += f", scatter_m = {scatter:g}, heading_scatter_deg = {turn:g}, seed = {seed}"
    return uavs, f"uav: generated from [swarm] {how}"


def _scatter(
    base: np.ndarray, radius: float, minimum: float, rng: np.random.Generator, pattern: str
) -> np.ndarray:
    """``base (N, 2)`` each moved by a uniform point of the disc ``radius``, by rejection so
    that no two are nearer than ``minimum``."""
    out = np.empty_like(base)
    draws = MAX_DRAWS if radius > 0 else 1
    for k in range(len(base)):
        for _ in range(draws):
            p = base[k].copy()
            if radius > 0:
                r, phi = radius * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
                p += (r * math.cos(phi), r * math.sin(phi))
            if k == 0 or float(np.min(np.hypot(*(out[:k] - p).T))) >= minimum:
                out[k] = p
                break
        else:
            raise ScenarioError(
                "swarm.start", pattern,
                f"starts at least safety.min_separation_m = {minimum:g} m apart, but UAV {k + 1} "
                f"found no place that far from the others ({draws} draws, scatter_m = "
                f"{radius:g}): space the slots wider or change scatter_m")  # fmt: skip
    return out
