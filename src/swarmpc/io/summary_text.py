"""One-screen text summary of a run's metrics (for the terminal)."""

from __future__ import annotations

from swarmpc.io.summary import Summary

__all__ = ["format_summary"]


def _num(v: float | None, fmt: str = ".3g") -> str:
    return "—" if v is None else format(v, fmt)


def format_summary(s: Summary) -> str:
    """Format a run's :class:`Summary` as a short table."""
    tr = s.tracking
    lines = [
        f"{s.name}  (seed {s.seed}, {s.algorithm}, {s.steps} steps of {s.dt_s} s)",
        f"centre error: converged {_num(tr.convergence_time_s)} s, final RMS "
        f"{_num(tr.final_rms_m)} m, max after convergence {_num(tr.max_after_convergence_m)} m",
        f"{'uav':10s} {'solves':>7s} {'speed m/s':>10s} {'yaw rate rad/s':>15s} "
        f"{'slot err m':>11s}",
    ]
    for name in s.uavs:
        lq = s.last_quarter[name]
        slot = s.slots.get(name)
        slot_m = None if slot is None else slot.max_last_quarter_m
        lines.append(
            f"{name:10s} {s.solves[name].total:7d} {lq.mean_speed_mps:10.2f} "
            f"{lq.mean_yaw_rate_radps:15.5f} {_num(slot_m, '11.1f')}"
        )
    # A big swarm has many links: show the worst few, not a screenful.
    worst = sorted(s.links.items(), key=lambda kv: -kv[1].max_abs_distance_error_last_quarter_m)[:5]
    for link, m in worst:
        lines.append(
            f"link {link}: distance {m.mean_distance_last_quarter_m:.1f} m "
            f"(desired {m.desired_distance_m:.1f}), angle error "
            f"{m.mean_abs_angle_error_last_quarter_rad:.4f} rad (last quarter)"
        )
    if len(s.links) > len(worst):
        lines.append(f"({len(s.links) - len(worst)} more links in summary.json)")
    sep = s.separation
    if sep is not None and sep.min_distance_m is not None and sep.min_pair is not None:
        lines.append(
            f"separation: closest {sep.min_distance_m:.1f} m ({'-'.join(sep.min_pair)} at "
            f"t = {_num(sep.min_time_s, '.1f')} s), {sep.steps_below} steps below "
            f"{sep.minimum_m:g} m"
        )
    if s.chatter is not None:
        a, w = s.chatter.accel, s.chatter.yaw_rate
        lines.append(
            f"chatter (mean |du| per step / range): accel {a.overall:.3f}, yaw rate "
            f"{w.overall:.3f}; after convergence {_num(a.after_convergence)}, "
            f"{_num(w.after_convergence)}"
        )
    for k, z in enumerate(s.no_fly_zones):
        lines.append(
            f"zone {k}: min clearance {z.min_clearance_m:.0f} m, violations {z.violations}"
        )
    t = s.timing
    median = None if t.solve_time_median_s is None else t.solve_time_median_s * 1e3
    lines.append(
        f"wall {t.wall_time_s:.1f} s, {t.uav_solves} solves, median solve {_num(median)} ms"
    )
    return "\n".join(lines)
