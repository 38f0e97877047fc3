"""Did a run stay within its tolerances? Checks on a finished run's :class:`Summary`.

A run ends outside its tolerances when

- **convergence**: the formation centre never settled below ``metrics.convergence_m`` (the
  threshold the convergence time of ``summary.json`` is measured against);
- **separation**: two UAVs came closer than ``safety.min_separation_m``;
- **zone**: a UAV entered a no-fly zone (d ≤ R);
- **formation**: over the last quarter of the run a UAV was further from its slot than
  ``metrics.slot_m`` (summary ``slot_tolerance_m``): the centre may track while the formation
  does not hold.

:func:`check_tolerances` returns one :class:`ToleranceWarning` per failed check, each naming
what and when; the CLI prints them as ``WARNING:`` lines and ``swarmpc run --strict`` exits 3.

:func:`check_network` is not a tolerance: it names the payloads a networked run refused (one
line, or none), which the CLI prints as a ``WARNING:`` line without changing the exit code.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmpc.io.summary import Summary, ZoneMetrics, last_quarter_start

__all__ = ["ToleranceWarning", "check_network", "check_tolerances"]


@dataclass(frozen=True)
class ToleranceWarning:
    """One tolerance a run did not hold.

    Attributes
    ----------
    kind
        ``"convergence"``, ``"separation"``, ``"zone"`` or ``"formation"``.
    message
        One line naming what and when, e.g. ``"separation: uav3-uav4 came within 41.2 m
        (minimum 100 m) at t = 37.5 s ..."``.
    time_s
        When it happened (s), if it happened at a time.
    """

    kind: str
    message: str
    time_s: float | None = None


def _convergence(s: Summary) -> list[ToleranceWarning]:
    tr = s.tracking
    if tr.convergence_time_s is not None:
        return []
    end = s.steps * s.dt_s
    return [
        ToleranceWarning(
            "convergence",
            f"convergence: the centre error never settled below {tr.threshold_m:g} m "
            f"(metrics.convergence_m); {tr.final_error_m:.1f} m at the end (t = {end:g} s), "
            f"up to {tr.max_second_half_m:.1f} m in the second half",
        )
    ]


def _separation(s: Summary) -> list[ToleranceWarning]:
    sep = s.separation
    if sep is None or sep.steps_below == 0 or sep.min_pair is None:
        return []
    assert sep.min_distance_m is not None and sep.min_time_s is not None
    first = ""
    if sep.first_below_pair is not None and sep.first_below_s is not None:
        first = f", first {'-'.join(sep.first_below_pair)} at t = {sep.first_below_s:g} s"
    return [
        ToleranceWarning(
            "separation",
            f"separation: {'-'.join(sep.min_pair)} came within {sep.min_distance_m:.1f} m "
            f"(minimum {sep.minimum_m:g} m) at t = {sep.min_time_s:g} s; "
            f"{sep.steps_below} steps below the minimum{first}",
            sep.first_below_s,
        )
    ]


def _zones(s: Summary) -> list[ToleranceWarning]:
    out = []
    for k, z in enumerate(s.no_fly_zones):
        if z.violations == 0:
            continue
        who = "a UAV" if z.first_violation_uav is None else z.first_violation_uav
        when = "" if z.first_violation_s is None else f" at t = {z.first_violation_s:g} s"
        out.append(
            ToleranceWarning(
                "zone",
                f"zone: {who} entered no_fly_zone[{k}] ({_shape(z)}){when}, up to "
                f"{z.max_depth_m:.1f} m deep; {z.violations} UAV-steps inside",
                z.first_violation_s,
            )
        )
    return out


def _shape(z: ZoneMetrics) -> str:
    """``centre [x, y] m, radius R m`` or ``a polygon of V vertices around [x, y] m``."""
    x, y = z.center_m
    text = (
        f"centre [{x:g}, {y:g}] m, radius {z.radius_m:g} m"
        if z.polygon_m is None
        else f"a polygon of {len(z.polygon_m)} vertices around [{x:g}, {y:g}] m"
    )
    if z.velocity_mps is not None:
        text += f" at t = 0, moving at [{z.velocity_mps[0]:g}, {z.velocity_mps[1]:g}] m/s"
    return text


def _formation(s: Summary) -> list[ToleranceWarning]:
    limit = s.slot_tolerance_m
    if limit is None or not s.slots:
        return []
    beyond = {n: e.max_last_quarter_m for n, e in s.slots.items() if e.max_last_quarter_m > limit}
    if not beyond:
        return []
    worst = max(beyond, key=lambda n: beyond[n])
    start = last_quarter_start(s.steps) * s.dt_s
    return [
        ToleranceWarning(
            "formation",
            f"formation: {worst} was up to {beyond[worst]:.1f} m from its slot in the last "
            f"quarter (t >= {start:g} s), beyond metrics.slot_m = {limit:g} m; "
            f"{len(beyond)} of {len(s.slots)} UAVs beyond it",
            start,
        )
    ]


def check_tolerances(summary: Summary) -> tuple[ToleranceWarning, ...]:
    """Every tolerance the run of ``summary`` did not hold (empty when it held them all)."""
    return (
        *_convergence(summary), *_separation(summary), *_zones(summary), *_formation(summary)
    )


def check_network(summary: Summary) -> tuple[str, ...]:
    """One line naming the payloads a networked run refused, by reason (empty when none)."""
    net = summary.network
    rejected = {} if net is None else {r: n for r, n in net.rejected_by_reason.items() if n}
    if not rejected:
        return ()
    parts = ", ".join(f"{n} {reason}" for reason, n in sorted(rejected.items()))
    return (
        f"network: {sum(rejected.values())} payloads refused ({parts}); none reached the plant "
        "or a solver (network.rejected_by_reason in summary.json)",
    )
