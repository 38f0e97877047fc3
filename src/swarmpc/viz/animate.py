"""Animated GIF of a run: the formation flying along its reference, with trails and zones."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from swarmpc.io.read import RunData
from swarmpc.viz.common import (
    REFERENCE_STYLE,
    ZONE_COLOUR,
    proxy_line,
    temporary_sibling,
    uav_colour,
)
from swarmpc.viz.run import track_bounds_km, track_panel_size_in

__all__ = ["frame_steps", "write_animation"]

_log = logging.getLogger(__name__)


def frame_steps(run: RunData, max_frames: int) -> list[int]:
    """Steps shown as frames: all of them, or ``max_frames`` spread evenly (last included)."""
    if max_frames < 1:
        raise ValueError(f"max_frames must be ≥ 1, got {max_frames}")
    count = min(run.steps, max_frames)
    return sorted(set(np.linspace(0, run.steps - 1, count).round().astype(int).tolist()))


def write_animation(
    run: RunData,
    path: str | Path,
    fps: int = 15,
    max_frames: int = 200,
    trail_s: float | None = None,
    dpi: int = 80,
) -> Path:
    """Write a GIF of the formation flying: tracks so far, links, reference and no-fly zones.

    Parameters
    ----------
    run
        The run.
    path
        Output file; should end in ``.gif``. Written atomically (temporary file, then rename).
    fps
        Frames per second of the GIF.
    max_frames
        Upper bound on the number of frames; steps are sub-sampled evenly to meet it.
    trail_s
        Length of the trail behind each UAV, s; ``None`` draws the whole track so far.
    dpi
        Resolution of the frames.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    steps = frame_steps(run, max_frames)
    km = 1e-3
    # A fixed layout (margins in inches) keeps the axes still from frame to frame.
    width, height = track_panel_size_in(run, longest_in=6.0)
    left, bottom, top, right = 0.75, 0.6, 0.4, 1.5
    fig_width, fig_height = width + left + right, height + bottom + top
    fig = Figure(figsize=(fig_width, fig_height))
    ax = fig.add_axes((left / fig_width, bottom / fig_height, width / fig_width,
                       height / fig_height))  # fmt: skip
    for zone in run.zones:
        ax.add_patch(Circle(tuple(zone.centre * km), zone.radius * km, facecolor=ZONE_COLOUR,
                            alpha=0.35, edgecolor=ZONE_COLOUR))  # fmt: skip
        ax.add_patch(Circle(tuple(zone.centre * km), zone.safe_radius * km, fill=False,
                            edgecolor=ZONE_COLOUR, linestyle=":"))  # fmt: skip
    ax.plot(run.reference[:, 0] * km, run.reference[:, 1] * km, alpha=0.6, **REFERENCE_STYLE)
    (reference_dot,) = ax.plot([], [], marker="x", color="0.2", linestyle="none", markersize=7)
    index = {uav: a for a, uav in enumerate(run.uavs)}
    link_lines = [ax.plot([], [], color="0.4", linewidth=1.0)[0] for _ in run.link_pairs]
    trails = [ax.plot([], [], color=uav_colour(a), linewidth=1.4)[0] for a in range(len(run.uavs))]
    heads = [ax.plot([], [], color=uav_colour(a), marker="o", markersize=6)[0]
             for a in range(len(run.uavs))]  # fmt: skip
    low, high = track_bounds_km(run)
    margin = 0.05 * float(np.max(high - low))
    ax.set_xlim(low[0] - margin, high[0] + margin)
    ax.set_ylim(low[1] - margin, high[1] + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.grid(True, alpha=0.3)
    handles = [proxy_line(color=uav_colour(a), marker="o", label=uav)
               for a, uav in enumerate(run.uavs)]  # fmt: skip
    handles.append(proxy_line(color="0.2", marker="x", linestyle="none", label="reference now"))
    fig.legend(handles=handles, loc="upper left", fontsize="small", frameon=False,
               bbox_to_anchor=((left + width + 0.1) / fig_width, 1 - top / fig_height))  # fmt: skip
    title = ax.set_title(f"{run.name}   t = {run.time_s[0]:.1f} s")
    trail_steps = None if trail_s is None else max(1, round(trail_s / run.dt_s))

    path.parent.mkdir(parents=True, exist_ok=True)
    # Pillow picks the format from the suffix, so the temporary name keeps ".gif".
    temporary = temporary_sibling(path.with_suffix(".gif"))
    writer = PillowWriter(fps=fps)
    try:
        with writer.saving(fig, temporary, dpi):
            for step in steps:
                first = 0 if trail_steps is None else max(0, step - trail_steps)
                for a, (trail, head) in enumerate(zip(trails, heads, strict=True)):
                    segment = run.positions[first : step + 1, a] * km
                    trail.set_data(segment[:, 0], segment[:, 1])
                    head.set_data([segment[-1, 0]], [segment[-1, 1]])
                for line, (uav_i, uav_j) in zip(link_lines, run.link_pairs, strict=True):
                    pair = run.positions[step, [index[uav_i], index[uav_j]]] * km
                    line.set_data(pair[:, 0], pair[:, 1])
                reference_dot.set_data([run.reference[step, 0] * km],
                                       [run.reference[step, 1] * km])  # fmt: skip
                title.set_text(f"{run.name}   t = {run.time_s[step]:.1f} s")
                writer.grab_frame()
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    _log.debug("wrote %s (%d frames)", path, len(steps))
    return path
