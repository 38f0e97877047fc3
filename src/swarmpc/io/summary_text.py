"""One-screen text summary of a run's metrics (for the terminal)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["format_summary"]


def _num(v: Any, fmt: str = ".3g") -> str:
    return "—" if v is None else format(v, fmt)


def format_summary(s: Mapping[str, Any]) -> str:
    """Format ``summary.json`` content as a short table."""
    tr = s["tracking"]
    lines = [
        f"{s['name']}  (seed {s['seed']}, {s['algorithm']}, {s['steps']} steps of {s['dt_s']} s)",
        f"centre error: converged {_num(tr['convergence_time_s'])} s, final RMS "
        f"{_num(tr['final_rms_m'])} m, "
        f"max after convergence {_num(tr['max_after_convergence_m'])} m",
        f"{'uav':10s} {'solves':>7s} {'speed m/s':>10s} {'yaw rate rad/s':>15s}",
    ]
    for name in s["uavs"]:
        lq = s["last_quarter"][name]
        lines.append(
            f"{name:10s} {s['solves'][name]['total']:7d} {lq['mean_speed_mps']:10.2f} "
            f"{lq['mean_yaw_rate_radps']:15.5f}"
        )
    for link, m in s["links"].items():
        lines.append(
            f"link {link}: distance {m['mean_distance_last_quarter_m']:.1f} m "
            f"(desired {m['desired_distance_m']:.1f}), angle error "
            f"{m['mean_abs_angle_error_last_quarter_rad']:.4f} rad (last quarter)"
        )
    for k, z in enumerate(s["no_fly_zones"]):
        lines.append(
            f"zone {k}: min clearance {z['min_clearance_m']:.0f} m, violations {z['violations']}"
        )
    t = s["timing"]
    lines.append(
        f"wall {t['wall_time_s']:.1f} s, {t['uav_solves']} solves, median solve "
        f"{_num(t['solve_time_median_s'] and t['solve_time_median_s'] * 1e3)} ms"
    )
    return "\n".join(lines)
