"""One-screen text summary of a run's metrics (for the terminal).

Every figure printed says what it is: which quantity, over which part of the run, in which
unit. With many UAVs or links (more than :data:`LIST_AT_MOST`) the per-UAV and per-link lines
are summarised as median and range, with the worst ones named, so the summary stays one screen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from swarmpc.io.summary import Summary, last_quarter_start

__all__ = ["LIST_AT_MOST", "format_summary"]

#: Up to this many UAVs (or links) get a line each; beyond it they are summarised.
LIST_AT_MOST = 10


def _num(v: float | None, fmt: str = ".3g") -> str:
    return "—" if v is None else format(v, fmt)


def _deg(radians: float) -> str:
    """A bearing error in degrees (as the angles figure) with the radians in brackets."""
    return f"{math.degrees(radians):.3g} deg ({radians:.4f} rad)"


def _spread(values: Sequence[float], fmt: str) -> str:
    ordered = sorted(values)
    median = ordered[len(ordered) // 2]
    return f"median {median:{fmt}}, range {ordered[0]:{fmt}} to {ordered[-1]:{fmt}}"


def _tracking_lines(s: Summary) -> list[str]:
    tr = s.tracking
    lines = ["centre error (distance of the formation centre from the reference):"]
    if tr.convergence_time_s is None:
        lines.append(
            f"  did not converge (centre error above {tr.threshold_m:g} m at the end; "
            f"final {tr.final_error_m:.3g} m)"
        )
    else:
        lines.append(
            f"  converged at {tr.convergence_time_s:g} s: within {tr.threshold_m:g} m from then "
            f"on (largest afterwards {_num(tr.max_after_convergence_m)} m)"
        )
    lines.append(
        f"  final RMS {tr.final_rms_m:.3g} m (root mean square over the last quarter, "
        f"t >= {last_quarter_start(s.steps) * s.dt_s:g} s)"
    )
    return lines


def _slot_m(s: Summary, name: str) -> float | None:
    slot = s.slots.get(name)
    return None if slot is None else slot.max_last_quarter_m


def _uav_lines(s: Summary) -> list[str]:
    names = list(s.uavs)
    solves = {n: s.solves[n].total for n in names}
    last = s.last_quarter
    header = f"solves: local problems solved in {s.steps} steps"
    if len(names) <= LIST_AT_MOST:
        has_slots = bool(s.slots)
        slot_note = (
            "; slot error: largest distance from its formation slot over the last quarter"
            if has_slots else ""
        )
        lines = [
            f"per UAV ({header}; speed, yaw rate: means over the last quarter{slot_note}):",
            f"  {'uav':10s} {'solves':>7s} {'speed m/s':>10s} {'yaw rate rad/s':>15s}"
            + (f" {'slot err m':>11s}" if has_slots else ""),
        ]
        for name in names:
            lq = last[name]
            slot = _slot_m(s, name)
            lines.append(
                f"  {name:10s} {solves[name]:7d} {lq.mean_speed_mps:10.2f} "
                f"{lq.mean_yaw_rate_radps:15.5f}"
                + (f" {_num(slot, '11.1f')}" if has_slots else "")
            )
        return lines
    lines = [
        f"{len(names)} UAVs ({header}):",
        f"  solves per UAV: {_spread(list(solves.values()), 'd')}",
        "  mean speed over the last quarter: "
        + _spread([last[n].mean_speed_mps for n in names], ".2f")
        + " m/s",
    ]
    slots = {n: v for n in names if (v := _slot_m(s, n)) is not None}
    if slots:
        worst = sorted(slots, key=slots.__getitem__, reverse=True)[:3]
        lines.append(
            f"  slot error over the last quarter: {_spread(list(slots.values()), '.1f')} m; "
            "worst " + ", ".join(f"{n} {slots[n]:.1f} m" for n in worst)
        )
    return lines


def _link_lines(s: Summary) -> list[str]:
    links = s.links
    if not links:
        return []
    if len(links) <= LIST_AT_MOST:
        lines = ["links (means over the last quarter):"]
        for link, m in links.items():
            lines.append(
                f"  {link}: distance {m.mean_distance_last_quarter_m:.1f} m "
                f"(desired {m.desired_distance_m:.1f} m), bearing error "
                f"{_deg(m.mean_abs_angle_error_last_quarter_rad)}"
            )
        return lines
    errors = {
        link: abs(m.mean_distance_last_quarter_m - m.desired_distance_m)
        for link, m in links.items()
    }
    worst = sorted(errors, key=errors.__getitem__, reverse=True)[:3]
    angles = [m.mean_abs_angle_error_last_quarter_rad for m in links.values()]
    return [
        f"{len(links)} links (means over the last quarter):",
        f"  |distance - desired|: {_spread(list(errors.values()), '.1f')} m; worst "
        + ", ".join(f"{link} {errors[link]:.1f} m" for link in worst),
        f"  bearing error: {_spread([math.degrees(a) for a in angles], '.3g')} deg "
        f"({_spread(angles, '.4f')} rad)",
    ]


def _safety_lines(s: Summary) -> list[str]:
    lines = []
    sep = s.separation
    if sep is not None and sep.min_distance_m is not None and sep.min_pair is not None:
        lines.append(
            f"separation: closest pair {sep.min_distance_m:.1f} m apart ({'-'.join(sep.min_pair)}"
            f" at t = {_num(sep.min_time_s, '.1f')} s); {sep.steps_below} steps with some pair "
            f"closer than {sep.minimum_m:g} m"
        )
    if s.chatter is not None:
        a, w = s.chatter.accel, s.chatter.yaw_rate
        after = (
            "not converged" if a.after_convergence is None or w.after_convergence is None
            else f"{a.after_convergence:.3f}, {w.after_convergence:.3f}"
        )
        lines.append(
            f"chatter (mean |change of input| per step, as a fraction of its range): accel "
            f"{a.overall:.3f}, yaw rate {w.overall:.3f}; after convergence {after}"
        )
    for k, z in enumerate(s.no_fly_zones):
        lines.append(
            f"no-fly zone {k}{'' if getattr(z, 'polygon_m', None) is None else ' (polygon)'}"
            f"{'' if getattr(z, 'velocity_mps', None) is None else ' (moving)'}: closest approach "
            f"{z.min_clearance_m:.0f} m from its edge "
            f"(negative = inside); violations {z.violations} (UAV-steps inside the zone)"
        )
    return lines


def _network_lines(s: Summary) -> list[str]:
    """The transport and what the messages suffered (lost, refused, late), if recorded."""
    net = getattr(s, "network", None)  # a summary record without message accounting: none
    if net is None:
        return []
    t = net.total
    faults = t.lost or t.dropped or t.late_controls or net.events
    if net.transport == "inprocess" and not faults:
        return []  # a plain in-process run: nothing was lost, nothing to say
    name = "in-process" if net.transport == "inprocess" else net.transport
    lines = [
        f"network: {name} transport; {t.sent} plan messages sent, {t.received} "
        f"received; lost {t.lost} ({t.lost / max(t.sent, 1):.1%} of sent), refused "
        f"{t.dropped}, late controls {t.late_controls} (UAV-steps whose control missed the "
        "deadline)"
    ]
    if net.events:
        shown = "; ".join(net.events[:3])
        more = f" (and {len(net.events) - 3} more)" if len(net.events) > 3 else ""
        lines.append(f"  agent events: {shown}{more}")
    return lines


def format_summary(s: Summary) -> str:
    """Format a run's :class:`Summary` as a short, self-explaining text.

    Returns
    -------
    str
        Lines without a trailing newline.
    """
    lines = [
        f"{s.name}  (seed {s.seed}, {s.algorithm}, {s.steps} steps of {s.dt_s:g} s "
        f"= {s.steps * s.dt_s:g} s)",
        *_tracking_lines(s),
        *_uav_lines(s),
        *_link_lines(s),
        *_safety_lines(s),
        *_network_lines(s),
    ]
    t = s.timing
    median = t.solve_time_median_s
    solve = f", median solve {median * 1e3:.3g} ms" if median is not None else ""
    lines.append(f"wall time {t.wall_time_s:.1f} s, {t.uav_solves} UAV-solves{solve}")
    return "\n".join(lines)
