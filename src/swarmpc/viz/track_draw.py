"""Drawing ground tracks: the whole flight in km, with the reference, zones, snapshots, the UAVs
the summary names and the places two UAVs came closer than the minimum.

Shared by the ground-track figure (:mod:`swarmpc.viz.tracks`), the comparison figures and the
animation (sizes and bounds).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib import patheffects
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection

from swarmpc.io.read import RunData, Zone
from swarmpc.viz.common import REFERENCE_STYLE, proxy_line, uav_colour, uav_marker
from swarmpc.viz.many import is_many
from swarmpc.viz.safety import approaches, min_separation_m, named_uavs
from swarmpc.viz.zone_draw import closest_time_s, draw_zone, zone_bounds

__all__ = [
    "LABEL_OUTLINE",
    "VIOLATION_STYLE",
    "desired_slots",
    "draw_ground_tracks",
    "reference_at",
    "snapshot_interval_s",
    "snapshot_steps",
    "track_bounds_km",
    "track_extent_km",
    "track_panel_size_in",
]

#: Ring around the place two UAVs came closer than the minimum.
VIOLATION_STYLE: dict[str, object] = {"marker": "o", "markersize": 14, "markerfacecolor": "none",
                                      "markeredgecolor": "#d62728", "markeredgewidth": 2.0,
                                      "linestyle": "none"}  # fmt: skip
#: A white edge under the reference line keeps it visible over 50 tracks.
REFERENCE_OUTLINE = [patheffects.withStroke(linewidth=3.2, foreground="white")]
#: A white edge around a UAV's name keeps light colours readable on tracks and grid.
LABEL_OUTLINE = [patheffects.withStroke(linewidth=2.5, foreground="white")]


def snapshot_interval_s(run: RunData, count: int) -> float:
    """A round time interval giving about ``count`` formation snapshots over the run, s."""
    raw = max(float(run.time_s[-1] - run.time_s[0]), run.dt_s) / max(count - 1, 1)
    decade = 10.0 ** np.floor(np.log10(raw))
    nice = [m * decade for m in (1.0, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.5, 8.0, 10.0)]
    return max(value for value in nice if value <= raw * (1 + 1e-9))


def snapshot_steps(run: RunData, count: int) -> list[int]:
    """Steps at multiples of :func:`snapshot_interval_s` from the first step (none if count < 1)."""
    if count <= 0 or run.steps == 0:
        return []
    interval = snapshot_interval_s(run, count)
    wanted = np.arange(run.time_s[0], run.time_s[-1] + 1e-9, interval)
    return sorted({int(np.argmin(np.abs(run.time_s - t))) for t in wanted})


def track_bounds_km(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corners ``(2,)`` of tracks, reference and safe rings, km."""
    points = [run.track.reshape(-1, 2), run.reference]
    for zone in run.zones:  # a moving zone where the UAVs came closest to it
        t = _zone_time_s(run, zone)
        points.append(zone_bounds(zone, t, t))
    stacked = np.concatenate(points) * 1e-3
    return stacked.min(axis=0), stacked.max(axis=0)


def track_extent_km(run: RunData) -> tuple[float, float]:
    """Width and height of everything the ground-track plot shows, km."""
    low, high = track_bounds_km(run)
    return max(float(high[0] - low[0]), 1e-3), max(float(high[1] - low[1]), 1e-3)


def track_panel_size_in(run: RunData, longest_in: float = 6.0) -> tuple[float, float]:
    """Size of an equal-aspect ground-track panel whose longer side is ``longest_in``, inches.

    Sizing the figure to the data keeps equal-aspect axes from leaving wide empty margins (or
    squeezing an outside legend off the canvas).
    """
    width, height = track_extent_km(run)
    if width >= height:
        return longest_in, max(longest_in * height / width, 2.5)
    return max(longest_in * width / height, 3.0), longest_in


def reference_at(run: RunData, step: int) -> tuple[np.ndarray, float]:
    """Reference point ``(2,)`` m and heading (rad) at ``step``, 0..T.

    ``reference.csv`` ends at the last step (T − 1); the final state's reference (step T) is
    extrapolated one step along the last two (a 6 km circle at 135 m/s: 0.4 m off).
    """
    if step < run.steps:
        return np.asarray(run.reference[step]), float(run.reference_heading[step])
    if run.steps < 2:
        return np.asarray(run.reference[-1]), float(run.reference_heading[-1])
    point = 2.0 * run.reference[-1] - run.reference[-2]
    turn = math.remainder(float(run.reference_heading[-1] - run.reference_heading[-2]), math.tau)
    return np.asarray(point), float(run.reference_heading[-1]) + turn


def desired_slots(run: RunData, step: int) -> np.ndarray | None:
    """Where each UAV should be at ``step`` (0..T): reference + turned offset, ``(A, 2)`` m.

    Offsets are re-centred to average zero, as the formation does, so the slots sit around the
    reference point the centre tracks; they are those of the formation flown at ``step`` (a
    ``[[phase]]`` with a formation changes them from the step its ``start_s`` rounds to).
    ``None`` when the scenario lists no offset for some UAV.
    """
    offsets = run.scenario.get("formation", {}).get("offsets_m", {})
    for phase in run.scenario.get("phase", []):
        changed = phase.get("formation", {}).get("offsets_m") if isinstance(phase, dict) else None
        if changed is not None and round(float(phase.get("start_s", 0.0)) / run.dt_s) <= step:
            offsets = changed
    if not isinstance(offsets, dict) or any(uav not in offsets for uav in run.uavs):
        return None
    along_left = np.array([offsets[uav] for uav in run.uavs], dtype=float).reshape(-1, 2)
    along_left -= along_left.mean(axis=0)
    point, heading = reference_at(run, step)
    c, s = math.cos(heading), math.sin(heading)
    turned = along_left @ np.array([[c, s], [-s, c]])
    return np.asarray(point + turned)


def _draw_zones(ax: Axes, run: RunData, km: float) -> None:
    # A moving zone when the UAVs came closest to it, with faint outlines of where it was.
    start, end = float(run.time_s[0]), float(run.time_s[-1]) + run.dt_s  # the final state
    for zone_index, zone in enumerate(run.zones):
        draw_zone(ax, zone, _zone_time_s(run, zone), km, label=zone_index == 0,
                  trace=(start, end))  # fmt: skip


def _zone_time_s(run: RunData, zone: Zone) -> float:
    """When the UAVs came closest to ``zone`` (s; the start for a static zone)."""
    times = run.time_s[0] + np.arange(run.positions.shape[0]) * run.dt_s
    return closest_time_s(zone, run.positions, times)


def draw_ground_tracks(ax: Axes, run: RunData, snapshots: int = 5) -> list[Artist]:
    """Draw tracks, reference, zones and formation snapshots of ``run`` into ``ax`` (km).

    Tracks end at the final state (after the last input). With more than ten UAVs the tracks
    are drawn thin in 20 colours and share one legend entry, and the UAVs the summary names
    (:func:`~swarmpc.viz.safety.named_uavs`) are drawn bold and labelled by name. The reference
    is drawn above the tracks; each stretch where two UAVs came closer than the minimum is
    ringed in red at its closest point and labelled with the pair.

    Parameters
    ----------
    ax
        Target axes.
    run
        The run.
    snapshots
        About how many instants the formation is drawn at (lines along the links), at a round
        interval.

    Returns
    -------
    list of Artist
        Legend handles (the caller places the legend: equal-aspect axes and an outside axes
        legend defeat constrained layout, a figure legend does not).
    """
    km = 1e-3
    _draw_zones(ax, run, km)
    ax.plot(run.reference[:, 0] * km, run.reference[:, 1] * km, label="reference", zorder=6,
            path_effects=REFERENCE_OUTLINE, **REFERENCE_STYLE)  # fmt: skip
    index = {uav: a for a, uav in enumerate(run.uavs)}
    steps = snapshot_steps(run, snapshots)
    pairs = np.array([[index[i], index[j]] for i, j in run.link_pairs], dtype=int).reshape(-1, 2)
    track_all = run.track * km  # (T+1, A, 2)
    many = is_many(len(run.uavs))
    for step in steps:
        # One collection per instant: a plot call per link is slow with hundreds of links. With
        # many UAVs the snapshots' links would overlap into a mesh hiding the reference: dots
        # only (the zoom panels show the links).
        if not many:
            segments = track_all[step][pairs]  # (L, 2, 2)
            ax.add_collection(LineCollection(segments, colors="0.45", linewidths=0.9, zorder=3))
        ax.plot(track_all[step, :, 0], track_all[step, :, 1], linestyle="none", marker=".",
                color="0.3", markersize=2.5 if many else 4, zorder=3)  # fmt: skip
    named = named_uavs(run) if many else {}
    for a, uav in enumerate(run.uavs):
        track = track_all[:, a]
        bold = uav in named
        ax.plot(track[:, 0], track[:, 1], color=uav_colour(a),
                linewidth=(1.8 if bold else 0.6) if many else 1.5, alpha=1.0 if bold or not many
                else 0.7, label=None if many else uav, zorder=4 if bold else 2)  # fmt: skip
    size = 3.5 if many else 6
    colours = [uav_colour(a) for a in range(len(run.uavs))]
    markers = [uav_marker(a) if many else "" for a in range(len(run.uavs))]
    for marker in sorted(set(markers)):  # one scatter per marker: fast for 100 UAVs
        group = [a for a, m in enumerate(markers) if m == marker]
        ax.scatter(track_all[0, group, 0], track_all[0, group, 1], s=size**2, zorder=4,
                   c=[colours[a] for a in group], marker=marker or "o")  # fmt: skip
        ax.scatter(track_all[-1, group, 0], track_all[-1, group, 1], s=size**2, zorder=4,
                   facecolors="white", edgecolors=[colours[a] for a in group], marker=marker or "s",
                   linewidths=1.2)  # fmt: skip
    for uav in named:
        end = track_all[-1, index[uav]]
        ax.annotate(uav, tuple(end), xytext=(4, 4), textcoords="offset points", fontsize="small",
                    color=uav_colour(index[uav]), fontweight="bold", zorder=7,
                    path_effects=LABEL_OUTLINE)  # fmt: skip
    handles: list[Artist] = []
    found = approaches(run)
    for approach in sorted(found, key=lambda a: a.closest_m)[:4]:
        pair = track_all[approach.step, [index[approach.pair[0]], index[approach.pair[1]]]]
        middle = pair.mean(axis=0)
        ax.plot(*middle, zorder=8, **VIOLATION_STYLE)  # type: ignore[arg-type]
        ax.annotate(f"{approach.pair[0]}–{approach.pair[1]} {approach.closest_m:.0f} m\n"
                    f"t = {approach.time_s:g} s", tuple(middle), xytext=(10, -18),
                    textcoords="offset points", fontsize="small", color="#d62728", zorder=8,
                    bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "alpha": 0.8,
                          "edgecolor": "none"})  # fmt: skip
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.grid(True, alpha=0.3)
    handles += list(ax.get_legend_handles_labels()[0])
    if many:
        handles.append(proxy_line(color=uav_colour(0), linewidth=0.7,
                                  label=f"tracks of {len(run.uavs)} UAVs"))  # fmt: skip
        handles += [proxy_line(color=uav_colour(index[uav]), linewidth=1.8,
                               label=f"{uav}: {why}") for uav, why in named.items()]  # fmt: skip
    handles += [
        proxy_line(color="0.2", marker="o", linestyle="none",
                   label="start (filled)" if many else "start"),
        proxy_line(color="0.2", marker="o" if many else "s", markerfacecolor="white",
                   linestyle="none", label="end (open)" if many else "end"),
    ]  # fmt: skip
    if found:
        handles.append(proxy_line(label=f"closer than {min_separation_m(run):g} m",
                                  **VIOLATION_STYLE))  # fmt: skip
    if steps:
        interval = snapshot_interval_s(run, snapshots)
        handles.append(proxy_line(color="0.45", marker=".", linewidth=0 if many else 0.9,
                                  label=f"formation every {interval:g} s"))  # fmt: skip
    return handles
