"""Animation of a run (GIF, or MP4 through ffmpeg): the formation flying, trails and zones.

The view shows the whole track, or (``follow``) a window centred on the formation centre that
moves with it, for a formation that is a dot on its long track; by default the one in which the
formation is larger. Each frame shows the UAVs, their trails, the desired slots (open circles),
the reference point, the links (thinned when there are more than two per UAV) and the zones.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from swarmpc import interrupts
from swarmpc.errors import SwarmpcError
from swarmpc.io.noreplace import rename_noreplace
from swarmpc.io.read import RunData
from swarmpc.viz.common import (
    REFERENCE_STYLE,
    ZONE_COLOUR,
    proxy_line,
    temporary_sibling,
    uav_colour,
)
from swarmpc.viz.many import is_many
from swarmpc.viz.track_draw import (
    desired_slots,
    reference_at,
    track_bounds_km,
    track_extent_km,
    track_panel_size_in,
)
from swarmpc.viz.zone_draw import ZonePatches

__all__ = [
    "MAX_FPS",
    "check_animation_path",
    "follow_is_better",
    "frame_steps",
    "write_animation",
]

_log = logging.getLogger(__name__)

#: Largest frame rate accepted (GIF viewers ignore faster rates, MP4 players need a sane one).
MAX_FPS = 60
_FORMATS = (".gif", ".mp4")


def _is_animation(path: Path) -> bool:
    """Whether ``path`` holds a GIF or an MP4 (by its first bytes), so --force may replace it."""
    try:
        with path.open("rb") as handle:
            head = handle.read(12)
    except OSError:
        return False
    return head[:6] in (b"GIF87a", b"GIF89a") or head[4:8] == b"ftyp"


def check_animation_path(path: str | Path, force: bool = False) -> Path:
    """Check that ``path`` can be written before anything is drawn; return it as a Path.

    Raises
    ------
    SwarmpcError
        If the suffix is neither ``.gif`` nor ``.mp4``, or it is ``.mp4`` and no ``ffmpeg``
        is on PATH (matplotlib writes MP4 through it); if ``path`` exists and ``force`` is
        false, or with ``force`` is anything but a GIF or MP4 file (never a link or a folder);
        if its parent is a file or cannot be written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if path.name in ("", ".", "..") or suffix not in _FORMATS:
        raise SwarmpcError(
            f"--out {path}: expected a file ending in .gif or .mp4, got {suffix or 'no suffix'!r}"
        )
    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        raise SwarmpcError(
            f"--out {path}: writing MP4 needs ffmpeg on PATH, and there is none; install "
            "ffmpeg (e.g. apt-get install ffmpeg) or write a .gif"
        )
    if os.path.lexists(path):
        if not force:
            raise SwarmpcError(f"animation {path} exists; pass --force to replace it")
        if path.is_symlink() or not path.is_file() or not _is_animation(path):
            raise SwarmpcError(
                f"animation {path} is not a GIF or MP4 file; --force replaces only an animation, "
                "so it was left untouched"
            )
    base = Path(os.path.abspath(path)).parent
    while not os.path.lexists(base) and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise SwarmpcError(f"cannot write animation {path}: {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise SwarmpcError(f"cannot write animation {path}: {base} is not writable")
    return path


def frame_steps(run: RunData, max_frames: int) -> list[int]:
    """Steps shown as frames, 0..T (T is the final state): all, or ``max_frames`` spread evenly.

    The first and the last (final state) are always included.
    """
    if max_frames < 1:
        raise ValueError(f"max_frames must be ≥ 1, got {max_frames}")
    count = min(run.steps + 1, max_frames)
    return sorted(set(np.linspace(0, run.steps, count).round().astype(int).tolist()))


def follow_is_better(run: RunData) -> bool:
    """Whether the view that follows the formation shows it larger than the whole-track view:
    when the formation's widest spread is below a fifth of the track's extent."""
    width_km, height_km = track_extent_km(run)
    spread = 2.0 * np.abs(run.track - run.track.mean(axis=1, keepdims=True)).max() * 1e-3
    return bool(spread < 0.2 * max(width_km, height_km))


def _thinned_links(run: RunData) -> list[tuple[str, str]]:
    """The links drawn: all, or evenly chosen ones down to two per UAV (a web at 50 UAVs)."""
    links = list(run.link_pairs)
    limit = 2 * len(run.uavs)
    if len(links) <= limit:
        return links
    keep = np.linspace(0, len(links) - 1, limit).round().astype(int)
    return [links[k] for k in sorted(set(keep.tolist()))]


def _follow_half_m(run: RunData) -> float:
    """Half the side of the window that follows the formation, m: its widest spread, plus room."""
    track = run.track
    spread = np.abs(track - track.mean(axis=1, keepdims=True)).max()
    return 1.4 * max(float(spread), 100.0)


def write_animation(
    run: RunData,
    path: str | Path,
    fps: int = 15,
    max_frames: int = 200,
    trail_s: float | None = None,
    dpi: int = 100,
    follow: bool | None = None,
    force: bool = False,
) -> Path:
    """Write a GIF or MP4 of the formation flying: tracks so far, links, reference, zones.

    Parameters
    ----------
    run
        The run.
    path
        Output file ending in ``.gif`` or ``.mp4`` (MP4 needs ffmpeg on PATH, see
        :func:`check_animation_path`). Written atomically (temporary file, then rename).
    fps
        Frames per second, 1 to :data:`MAX_FPS`.
    max_frames
        Upper bound on the number of frames; steps are sub-sampled evenly to meet it. The last
        frame is the final state.
    trail_s
        Length of the trail behind each UAV, s; ``None`` draws the whole track so far.
    dpi
        Resolution of the frames.
    follow
        A square view centred on the formation centre that moves with it (in metres from the
        centre), instead of the whole track; ``None`` picks the view in which the formation is
        larger (:func:`follow_is_better`).
    force
        Replace an existing animation at ``path``; without it an existing ``path`` is an error,
        also when it appears while the frames are drawn (checked at the final rename).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SwarmpcError
        For an unusable ``path`` or an ``fps`` outside 1..MAX_FPS, before anything is drawn.
    """
    path = check_animation_path(path, force)
    if isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= MAX_FPS:
        raise SwarmpcError(f"fps: got {fps!r}, expected an integer from 1 to {MAX_FPS}")
    steps = frame_steps(run, max_frames)
    track = run.track  # (T+1, A, 2): every step and the final state
    km = 1e-3
    many = is_many(len(run.uavs))
    if follow is None:
        follow = follow_is_better(run)
    # A fixed layout (margins in inches) keeps the axes still from frame to frame; the legend
    # sits on the right.
    width, height = (6.0, 6.0) if follow else track_panel_size_in(run, longest_in=8.0)
    left, bottom, top, right = 0.85, 0.65, 0.45, 2.0
    # Whole pixels in even numbers: the H.264 encoder needs even frame sizes.
    fig_width = 2 * np.ceil((width + left + right) * dpi / 2) / dpi
    fig_height = 2 * np.ceil((height + bottom + top) * dpi / 2) / dpi
    fig = Figure(figsize=(fig_width, fig_height))
    ax = fig.add_axes((left / fig_width, bottom / fig_height, width / fig_width,
                       height / fig_height))  # fmt: skip
    scale = 1.0 if follow else km  # follow: metres from the centre; else km in the world
    origin = np.zeros(2)
    zone_patches = [ZonePatches(ax, zone, scale, label=False) for zone in run.zones]
    (reference_line,) = ax.plot(run.reference[:, 0] * scale, run.reference[:, 1] * scale,
                                alpha=0.6, **REFERENCE_STYLE)  # fmt: skip
    (reference_dot,) = ax.plot([], [], marker="x", color="0.1", linestyle="none", markersize=8,
                               markeredgewidth=1.8, zorder=6)  # fmt: skip
    (slot_marks,) = ax.plot([], [], linestyle="none", marker="o", markerfacecolor="none",
                            markeredgecolor="0.35", markersize=5 if many else 8,
                            zorder=3)  # fmt: skip
    index = {uav: a for a, uav in enumerate(run.uavs)}
    drawn_links = _thinned_links(run)
    link_lines = [ax.plot([], [], color="0.45", linewidth=0.6 if many else 1.0,
                          alpha=0.6 if many else 1.0)[0] for _ in drawn_links]  # fmt: skip
    trails = [ax.plot([], [], color=uav_colour(a), linewidth=0.8 if many else 1.4)[0]
              for a in range(len(run.uavs))]  # fmt: skip
    heads = [ax.plot([], [], color=uav_colour(a), marker="o", markersize=4 if many else 7,
                     zorder=5)[0] for a in range(len(run.uavs))]  # fmt: skip
    if follow:
        half = _follow_half_m(run)
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_xlabel("east of the formation centre (m)")
        ax.set_ylabel("north of the formation centre (m)")
    else:
        low, high = track_bounds_km(run)
        margin = 0.05 * float(np.max(high - low))
        ax.set_xlim(low[0] - margin, high[0] + margin)
        ax.set_ylim(low[1] - margin, high[1] + margin)
        ax.set_xlabel("x (km)")
        ax.set_ylabel("y (km)")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.3)
    handles: list[Artist] = [] if many else [proxy_line(color=uav_colour(a), marker="o", label=uav)
                               for a, uav in enumerate(run.uavs)]  # fmt: skip
    if many:
        handles.append(proxy_line(color=uav_colour(0), marker="o", markersize=4,
                                  label=f"{len(run.uavs)} UAVs"))  # fmt: skip
    handles += [
        proxy_line(color="0.35", marker="o", markerfacecolor="none", linestyle="none",
                   label="desired slot"),
        proxy_line(color="0.1", marker="x", linestyle="none", label="reference now"),
        proxy_line(color="0.45", label="link" if len(drawn_links) == len(run.link_pairs)
                   else f"{len(drawn_links)} of {len(run.link_pairs)} links"),
    ]  # fmt: skip
    if run.zones:
        handles.append(Patch(facecolor=ZONE_COLOUR, alpha=0.35, label="no-fly zone"))
    anchor = ((left + width + 0.1) / fig_width, 1 - top / fig_height)
    fig.legend(handles=handles, loc="upper left", fontsize="small", frameon=False,
               bbox_to_anchor=anchor, ncols=2 if len(handles) > 16 else 1)  # fmt: skip
    title = ax.set_title(run.name)
    trail_steps = None if trail_s is None else max(1, round(trail_s / run.dt_s))

    path.parent.mkdir(parents=True, exist_ok=True)
    # The writers pick the format from the suffix, so the temporary name keeps it.
    temporary = temporary_sibling(path)
    writer: FFMpegWriter | PillowWriter
    if path.suffix.lower() == ".mp4":
        writer = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    else:
        writer = PillowWriter(fps=fps)
    try:
        with writer.saving(fig, temporary, dpi):
            for step in steps:
                interrupts.check()
                if follow:
                    origin = track[step].mean(axis=0)
                for patches in zone_patches:  # a moving zone where it is now
                    patches.place(float(run.time_s[0] + step * run.dt_s), origin)
                if follow:
                    shifted = run.reference - origin
                    reference_line.set_data(shifted[:, 0], shifted[:, 1])
                first = 0 if trail_steps is None else max(0, step - trail_steps)
                for a, (trail, head) in enumerate(zip(trails, heads, strict=True)):
                    segment = (track[first : step + 1, a] - origin) * scale
                    trail.set_data(segment[:, 0], segment[:, 1])
                    head.set_data([segment[-1, 0]], [segment[-1, 1]])
                slots = desired_slots(run, step)
                if slots is not None:
                    shown = (slots - origin) * scale
                    slot_marks.set_data(shown[:, 0], shown[:, 1])
                for line, (uav_i, uav_j) in zip(link_lines, drawn_links, strict=True):
                    pair = (track[step, [index[uav_i], index[uav_j]]] - origin) * scale
                    line.set_data(pair[:, 0], pair[:, 1])
                now = (reference_at(run, step)[0] - origin) * scale
                reference_dot.set_data([now[0]], [now[1]])
                time_s = (
                    float(run.time_s[step])
                    if step < run.steps
                    else (float(run.time_s[-1]) + run.dt_s)
                )  # the final state
                title.set_text(f"{run.name}   t = {time_s:.1f} s")
                writer.grab_frame()
        interrupts.check()
        if force and os.path.lexists(path):
            check_animation_path(path, force)
            os.replace(temporary, path)
        else:
            try:
                rename_noreplace(temporary, path)
            except FileExistsError:
                raise SwarmpcError(
                    f"animation {path} was created by another process meanwhile; left as it is"
                ) from None
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    _log.debug("wrote %s (%d frames)", path, len(steps))
    return path
