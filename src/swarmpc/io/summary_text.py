"""One-screen text summary of a run's metrics (for the terminal).

Every figure printed says what it is: which quantity, over which part of the run, in which
unit. With many UAVs or links (more than :data:`LIST_AT_MOST`) the per-UAV and per-link lines
are summarised as median and range, with the worst ones named, so the summary stays one screen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["LIST_AT_MOST", "format_summary"]

#: Up to this many UAVs (or links) get a line each; beyond it they are summarised.
LIST_AT_MOST = 10


def _spread(values: Sequence[float], fmt: str) -> str:
    ordered = sorted(values)
    median = ordered[len(ordered) // 2]
    return f"median {median:{fmt}}, range {ordered[0]:{fmt}} to {ordered[-1]:{fmt}}"


def _tracking_lines(s: Mapping[str, Any]) -> list[str]:
    tr = s["tracking"]
    tolerance = tr["threshold_m"]
    steps, dt = s["steps"], s["dt_s"]
    quarter = max(1, steps // 4)
    lines = ["centre error (distance of the formation centre from the reference):"]
    converged = tr.get("convergence_time_s")
    if converged is None:
        lines.append(
            f"  did not converge (centre error above {tolerance:g} m at the end; "
            f"final {tr['final_error_m']:.3g} m)"
        )
    else:
        after = tr.get("max_after_convergence_m")
        lines.append(
            f"  converged at {converged:g} s: within {tolerance:g} m from then on "
            f"(largest afterwards {after:.3g} m)"
        )
    lines.append(
        f"  final RMS {tr['final_rms_m']:.3g} m (root mean square over the last quarter, "
        f"t >= {(steps - quarter) * dt:g} s)"
    )
    return lines


def _uav_lines(s: Mapping[str, Any]) -> list[str]:
    steps = s["steps"]
    names = list(s["uavs"])
    solves = {n: s["solves"][n]["total"] for n in names}
    last = s["last_quarter"]
    header = f"solves: local problems solved in {steps} steps"
    if len(names) <= LIST_AT_MOST:
        lines = [
            f"per UAV ({header}; speed, yaw rate: means over the last quarter):",
            f"  {'uav':10s} {'solves':>7s} {'speed m/s':>10s} {'yaw rate rad/s':>15s}",
        ]
        for name in names:
            lq = last[name]
            lines.append(
                f"  {name:10s} {solves[name]:7d} {lq['mean_speed_mps']:10.2f} "
                f"{lq['mean_yaw_rate_radps']:15.5f}"
            )
        return lines
    return [
        f"{len(names)} UAVs ({header}):",
        f"  solves per UAV: {_spread(list(solves.values()), 'd')}",
        "  mean speed over the last quarter: "
        + _spread([last[n]["mean_speed_mps"] for n in names], ".2f")
        + " m/s",
    ]


def _link_lines(s: Mapping[str, Any]) -> list[str]:
    links = s["links"]
    if not links:
        return []
    if len(links) <= LIST_AT_MOST:
        lines = ["links (means over the last quarter):"]
        for link, m in links.items():
            lines.append(
                f"  {link}: distance {m['mean_distance_last_quarter_m']:.1f} m "
                f"(desired {m['desired_distance_m']:.1f} m), bearing error "
                f"{m['mean_abs_angle_error_last_quarter_rad']:.4f} rad"
            )
        return lines
    errors = {
        link: abs(m["mean_distance_last_quarter_m"] - m["desired_distance_m"])
        for link, m in links.items()
    }
    worst = sorted(errors, key=errors.__getitem__, reverse=True)[:3]
    angles = [m["mean_abs_angle_error_last_quarter_rad"] for m in links.values()]
    return [
        f"{len(links)} links (means over the last quarter):",
        f"  |distance - desired|: {_spread(list(errors.values()), '.1f')} m; worst "
        + ", ".join(f"{link} {errors[link]:.1f} m" for link in worst),
        f"  bearing error: {_spread(angles, '.4f')} rad",
    ]


def _zone_lines(s: Mapping[str, Any]) -> list[str]:
    lines = []
    for k, z in enumerate(s["no_fly_zones"]):
        lines.append(
            f"no-fly zone {k}: closest approach {z['min_clearance_m']:.0f} m from its edge "
            f"(negative = inside); violations {z['violations']} "
            "(UAV-steps inside the zone)"
        )
    return lines


def format_summary(s: Mapping[str, Any]) -> str:
    """Format ``summary.json`` content as a short, self-explaining text.

    Parameters
    ----------
    s
        The summary, as returned by :func:`swarmpc.io.write.run_summary`.

    Returns
    -------
    str
        Lines without a trailing newline.
    """
    steps, dt = s["steps"], s["dt_s"]
    lines = [
        f"{s['name']}  (seed {s['seed']}, {s['algorithm']}, {steps} steps of {dt:g} s "
        f"= {steps * dt:g} s)",
        *_tracking_lines(s),
        *_uav_lines(s),
        *_link_lines(s),
        *_zone_lines(s),
    ]
    t = s["timing"]
    median = t["solve_time_median_s"]
    solve = f", median solve {median * 1e3:.3g} ms" if median is not None else ""
    lines.append(f"wall time {t['wall_time_s']:.1f} s, {t['uav_solves']} UAV-solves{solve}")
    return "\n".join(lines)
