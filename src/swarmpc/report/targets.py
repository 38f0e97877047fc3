"""The targets of the reproduction: each statement, the paper's value, ours, and a verdict.

docs/results.md lists them with what each one checks.
"""

from __future__ import annotations

from collections.abc import Mapping

from swarmpc.io.summary import Summary

__all__ = ["TARGET_HEADERS", "combine_over_seeds", "targets_rows"]

TARGET_HEADERS = ("example", "statement", "paper / target", "ours", "difference", "verdict")


def _fmt(v: float | None, unit: str = "", digits: int = 1) -> str:
    return "never" if v is None else f"{v:.{digits}f}{unit}"


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("met" if ok else "not met")


class TargetRow(list[str]):
    """A row of the targets table that also carries its verdict and the numbers behind it.

    ``values``: (name, value) pairs, e.g. ``(("CGWO", 33.0), ("PSO", 34.5))``; ``None`` means
    never reached. With two values the claim compares them (a paired test over seeds).
    """

    ok: bool | None
    values: tuple[tuple[str, float | None], ...]
    unit: str


def _row(
    example: str,
    what: str,
    paper: str,
    ours: str,
    diff: str,
    ok: bool | None,
    values: Mapping[str, float | None] | None = None,
    unit: str = "",
) -> list[str]:
    row = TargetRow([example, what, paper, ours, diff, _verdict(ok)])
    row.ok, row.values, row.unit = ok, tuple((values or {}).items()), unit
    return row


def _solves(s: Summary) -> list[int]:
    return [s.solves[u].total for u in s.uavs]


def _first_below(s: Summary) -> float | None:
    return s.tracking.first_below_threshold_s


def targets_rows(summaries: Mapping[str, Summary]) -> list[list[str]]:
    """Rows of the targets table for the runs present in ``summaries`` (label → summary)."""
    rows: list[list[str]] = []
    e1 = summaries.get("example1-cgwo")
    if e1:
        conv = e1.tracking.convergence_time_s
        rows.append(
            _row(
                "1",
                "centre error below 6 m within 40 s and staying",
                "< 40 s",
                _fmt(conv, " s"),
                "",
                conv is not None and conv <= 40.0,
                {"": conv},
                " s",
            )
        )
        for u, paper, rigid in zip(e1.uavs, (158, 134, 114), (157.5, 135.0, 112.5), strict=False):
            v = e1.last_quarter[u].mean_speed_mps
            rows.append(
                _row(
                    "1",
                    f"{u} speed, last quarter",
                    f"{paper} m/s (rigid {rigid})",
                    f"{v:.2f} m/s",
                    f"{v - paper:+.2f} m/s vs paper",
                    abs(v - rigid) <= 3.0,
                    {"": v},
                    " m/s",
                )
            )
        w = [e1.last_quarter[u].mean_yaw_rate_radps for u in e1.uavs]
        worst = max(w, key=lambda x: abs(x + 0.0225))
        rows.append(
            _row(
                "1",
                "yaw rate, last quarter (all UAVs)",
                "≈ −0.022 rad/s (rigid −0.0225)",
                ", ".join(f"{x:.4f}" for x in w),
                f"{worst + 0.022:+.4f} vs paper",
                all(abs(x + 0.0225) <= 0.001 for x in w),
            )
        )
        dists = [m.mean_distance_last_quarter_m for m in e1.links.values()]
        rows.append(
            _row(
                "1",
                "link distances, last quarter",
                "1000 m",
                ", ".join(f"{x:.1f}" for x in dists),
                "",
                all(abs(x - 1000.0) <= 15.0 for x in dists),
            )
        )
        pso = summaries.get("example1-pso")
        if pso:
            c2 = pso.tracking.convergence_time_s
            ok = conv is not None and (c2 is None or conv <= c2)
            row = _row(
                "1",
                "CGWO converges faster than PSO (closed loop)",
                "CGWO faster (the paper's claim; a single seed is no evidence either way, "
                "see 'CGWO against PSO')",
                f"CGWO {_fmt(conv, ' s')}, PSO {_fmt(c2, ' s')}",
                "",
                ok,
                {"CGWO": conv, "PSO": c2},
                " s",
            )
            # One seed: say so in the verdict itself (over seeds it becomes "k / K seeds").
            row[5] = f"{row[5]} on this seed"
            rows.append(row)
    a, b = summaries.get("example2-case-a"), summaries.get("example2-case-b")
    for label, s, paper_conv in (("A", a, 22.0), ("B", b, 51.0)):
        if not s:
            continue
        first = _first_below(s)
        rows.append(
            _row(
                "2",
                f"Case {label}: centre error first below 6 m",
                f"≈ {paper_conv:.0f} s",
                _fmt(first, " s"),
                "" if first is None else f"{first - paper_conv:+.1f} s",
                None,
                {"": first},
                " s",
            )
        )
        conv = s.tracking.convergence_time_s
        rows.append(
            _row(
                "2",
                f"Case {label}: time after which the error stays below 6 m",
                "(paper: stays within 6 m)",
                _fmt(conv, " s"),
                "",
                conv is not None,
                {"": conv},
                " s",
            )
        )
        rows.append(
            _row(
                "2",
                f"Case {label}: max centre error, second half",
                "≤ 8 m (our target)",
                f"{s.tracking.max_second_half_m:.2f} m",
                "",
                s.tracking.max_second_half_m <= 8.0,
                {"": s.tracking.max_second_half_m},
                " m",
            )
        )
        sv = _solves(s)
        rows.append(
            _row(
                "2",
                f"Case {label}: solves per UAV (of {s.steps})",
                "≈ 200",
                " / ".join(map(str, sv)),
                f"{sum(sv) / len(sv) - 200:+.0f} mean",
                max(sv) <= 0.625 * s.steps,
                {"mean": sum(sv) / len(sv)},
            )
        )
    if a and b:
        fa, fb = _first_below(a), _first_below(b)
        rows.append(
            _row(
                "2",
                "B converges more slowly than A",
                "B slower",
                f"A {_fmt(fa, ' s')}, B {_fmt(fb, ' s')}",
                "",
                fa is not None and (fb is None or fb > fa),
                {"A": fa, "B": fb},
                " s",
            )
        )
        rows.append(
            _row(
                "2",
                "B solves more than A",
                "B more",
                f"A {sum(_solves(a))}, B {sum(_solves(b))}",
                "",
                sum(_solves(b)) > sum(_solves(a)),
                {"A": sum(_solves(a)), "B": sum(_solves(b))},
            )
        )
    c, d = summaries.get("example2-case-c"), summaries.get("example2-case-d")
    if c:
        rows.append(
            _row("2", "Case C: solves per UAV", "≈ 300", " / ".join(map(str, _solves(c))), "", None)
        )
    if d:
        rows.append(
            _row(
                "2",
                "Case D: solves per UAV",
                "125 / 192 / 141",
                " / ".join(map(str, _solves(d))),
                "",
                None,
            )
        )
    if a and c and d:
        ta, tc, td = (sum(_solves(x)) for x in (a, c, d))
        rows.append(
            _row(
                "2",
                "total solves C > A > D",
                "C > A > D",
                f"C {tc}, A {ta}, D {td}",
                "",
                tc > ta > td,
            )
        )
    e3 = summaries.get("example3")
    if e3:
        viol = sum(z.violations for z in e3.no_fly_zones)
        clear = min(z.min_clearance_m for z in e3.no_fly_zones)
        rows.append(
            _row(
                "3",
                "no zone entered",
                "0 violations",
                f"{viol} (min clearance {clear:.0f} m)",
                "",
                viol == 0,
                {"min clearance": clear},
                " m",
            )
        )
        first = e3.links_all.distance_first_within_s
        rows.append(
            _row(
                "3",
                "link distances converge",
                "≈ 30 s (our target: within 60 s)",
                _fmt(first, " s"),
                "" if first is None else f"{first - 30:+.1f} s",
                first is not None and first <= 60,
                {"": first},
                " s",
            )
        )
        for u in e3.uavs:
            lq = e3.last_quarter[u]
            ok = abs(lq.mean_speed_mps - 135) <= 3 and abs(lq.mean_heading_deg - 30) <= 1
            rows.append(
                _row(
                    "3",
                    f"{u} speed and yaw, last quarter",
                    "≈ 135 m/s, ≈ 30°",
                    f"{lq.mean_speed_mps:.1f} m/s, {lq.mean_heading_deg:.2f}°",
                    "",
                    ok,
                )
            )
        e1_out = sum(
            v.per_condition["E1"]
            for u in e3.uavs
            for name, v in e3.solves[u].per_phase.items()
            if name not in ("phase2", "phase4")
        )
        rows.append(
            _row(
                "3",
                "E1 fires only near the zones (phases 2 and 4)",
                "only phases 2, 4",
                f"{e1_out} E1 solves outside them",
                "",
                e1_out == 0,
                {"": e1_out},
            )
        )
    return rows


def _median_text(values: list[float | None], unit: str) -> str:
    import math

    import numpy as np

    x = [math.inf if v is None else float(v) for v in values]
    m = float(np.median(x))
    return "never" if math.isinf(m) else f"{m:.4g}{unit}"


def combine_over_seeds(per_seed: list[list[list[str]]]) -> tuple[list[list[str]], list[str]]:
    """The targets table over K seeds, and one claim line per statement.

    ``per_seed``: :func:`targets_rows` of each seed (same runs, so the same statements in the
    same order). The verdict becomes "k / K seeds" (seeds where the statement holds); "ours"
    the median over seeds of the numbers behind it; a statement comparing two values adds an
    exact paired Wilcoxon signed-rank test over seeds (a value never reached ranks last).
    """
    from swarmpc.report.stats import wilcoxon_exact

    k_seeds = len(per_seed)
    rows: list[list[str]] = []
    claims: list[str] = []
    for index, first in enumerate(per_seed[0]):
        group = [seed_rows[index] for seed_rows in per_seed]
        oks = [getattr(r, "ok", None) for r in group]
        verdict = "n/a" if oks[0] is None else f"{sum(bool(o) for o in oks)} / {k_seeds} seeds"
        values = getattr(first, "values", ())
        unit = getattr(first, "unit", "")
        if values:
            series = [
                [dict(getattr(r, "values", ())).get(name) for r in group] for name, _ in values
            ]
            medians = [_median_text(v, unit) for v in series]
            names = [name for name, _ in values]
            if len(values) == 2:
                ours = f"median {medians[0]} vs {medians[1]}"
                inf = float("inf")
                a = [inf if v is None else v for v in series[0]]
                b = [inf if v is None else v for v in series[1]]
                ours += f", paired Wilcoxon p = {wilcoxon_exact(a, b).p_value:.2g}"
                ours += f" ({names[0]} vs {names[1]})"
            else:
                label = f"{names[0]} " if names[0] else ""
                ours = f"median {label}{medians[0]}"
        else:
            ours = f"seed 0: {first[3]}"
        rows.append([first[0], first[1], first[2], ours, "", verdict])
        claims.append(f"Example {first[0]}: {first[1]}: {verdict}, {ours}")
    return rows, claims
