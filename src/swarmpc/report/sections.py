"""Sections of the reproduction report: comparison figures, the paper's tables, targets."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from matplotlib.figure import Figure

from swarmpc.control.rules import LABELS
from swarmpc.io.read import RunData
from swarmpc.io.summary import Summary
from swarmpc.report.document import ReportSection, Table
from swarmpc.report.run_folders import load_summaries, seed_label
from swarmpc.report.targets import TARGET_HEADERS, combine_over_seeds, targets_rows
from swarmpc.viz import compare as pc
from swarmpc.viz.common import save_figure
from swarmpc.viz.figures import (
    plot_centre_error,
    plot_distances,
    plot_ground_tracks,
    plot_states,
    plot_zone_clearance,
)
from swarmpc.viz.triggers import plot_phase_solves, plot_triggers, plot_triggers_comparison

__all__ = ["build_sections"]


def _figures(
    folder: Path, prefix: str, makers: Mapping[str, Callable[[], Figure]]
) -> tuple[tuple[Path, ...], tuple[str, ...]]:
    """Draw each figure and save it as ``figures/<prefix>_<name>.png``, in the given order;
    return the files and their captions (:data:`CAPTIONS`: what to see in each)."""
    paths = tuple(
        save_figure(make(), folder / "figures" / f"{prefix}_{name}.png")
        for name, make in makers.items()
    )
    return paths, tuple(CAPTIONS.get(f"{prefix}_{name}", CAPTIONS.get(name, "")) for name in makers)


def _figure_section(
    folder: Path,
    prefix: str,
    title: str,
    text: str,
    makers: Mapping[str, Callable[[], Figure]],
    tables: tuple[Table, ...] = (),
) -> ReportSection:
    """A section of ``tables`` and the figures of ``makers`` (drawn and saved by
    :func:`_figures`), after ``text``."""
    figs, captions = _figures(folder, prefix, makers)
    return ReportSection(title, text, tables=tables, figures=figs, captions=captions)


#: What to look for in each figure: by ``<prefix>_<name>`` first, then by ``<name>``.
CAPTIONS = {
    "ground_tracks": "Ground tracks (km) with the reference (dashed) and formation snapshots. "
    "See: the UAVs join the reference and fly it in formation.",
    "centre_error": "Distance of the formation centre from the reference (log scale) with "
    "the 6 m tolerance. See: when each run falls below it and stays; the legend gives the "
    "convergence times.",
    "distances": "Distance of each link against its desired distance (dashed). See: every "
    "link settles on its desired distance.",
    "angles": "Bearing error of each link relative to the reference heading, in degrees. "
    "See: the errors shrink to a fraction of a degree.",
    "states": "Speed, acceleration, yaw angle and yaw rate of every UAV (colour) in each run "
    "(line style). See: each speed settles at its rigid-formation value and the yaw angles turn "
    "together; the inputs stay within their limits but keep switching (chatter; summary.json "
    "→ chatter).",
    "cost": "Optimal cost per step (log scale). See: the cost falls as the formation forms.",
    "convergence": "Best cost against optimizer iteration at step 0, per UAV. See: which "
    "optimizer gets lower within its budget (the paper's Fig. 19).",
    "triggers": "Solve instants of each UAV per case. See: solves are dense while the "
    "formation forms and sparse once it holds; the counts are in the table above.",
    "example2_ab_distances": "Link distances in Cases A (line abreast) and B (a V). See: both "
    "settle on their own desired distances.",
    "example3_ground_tracks": "Ground tracks past the two no-fly zones (filled) and their "
    "safe rings (dotted). See: the formation gives way around both zones and rejoins the "
    "line; the zoomed panels show the shape at five instants.",
    "example3_centre_error": "Centre error of Example 3 (log scale). See: it grows while the "
    "formation gives way to a zone and falls back below the tolerance after each.",
    "example3_zone_clearance": "Clearance of every UAV to the nearest zone edge (d − R). "
    "See: the lowest point is the 'min clearance' of the table above; no UAV goes below 0 "
    "(inside a zone).",
    "example3_distances": "Link distances of Example 3. See: they open while passing a zone "
    "and close again.",
    "example3_states": "States and inputs of Example 3. See: the turns around the zones "
    "stay within the yaw-rate limits.",
    "example3_triggers": "When each UAV re-solved and which condition fired. See: E1 (a zone "
    "ahead) fires near the zones, few solves on the straight line between them.",
    "example3_phase_solves": "Solves per phase with and without triggering (Table 11). See: "
    "triggering saves most solves in the straight phases.",
}


# Example 2's cases: the run with triggering and the same run without it. Cases C and D differ
# from A only in thresholds, which are unused without triggering: A untriggered is their run.
CASES = {
    "A": ("example2-case-a", "example2-case-a-untriggered"),
    "B": ("example2-case-b", "example2-case-b-untriggered"),
    "C": ("example2-case-c", "example2-case-a-untriggered"),
    "D": ("example2-case-d", "example2-case-a-untriggered"),
}


def _solves_table(
    number: int,
    s: Mapping[str, Summary],
    cases: str,
    runs: Mapping[str, tuple[str, str]] = CASES,
) -> Table:
    """Table ``number``: solves per UAV of the ``cases`` (e.g. ``"AB"``) with and without
    triggering (``runs``: case → its two run labels), and the new-plan messages they cost.

    New-plan messages are the broadcasts that carry a plan not sent before (``summary.json`` →
    ``network``, see docs/networking.md); "—" for a summary written before message accounting.
    """

    def new_plans(summary: Summary | None, u: str) -> int | None:
        net = None if summary is None else summary.network
        return None if net is None else net.per_uav[u].new_plans

    rows = []
    for name in cases:
        trig, untrig = runs[name]
        if trig not in s:
            continue
        st = s[trig]
        without = s.get(untrig)
        for u in st.uavs:
            n = st.solves[u].total
            n0 = without.solves[u].total if without else st.solves[u].without_triggering
            m, m0 = new_plans(st, u), new_plans(without, u)
            if m0 is None and without is None:
                m0 = n0  # solving every step, every broadcast carries a new plan
            saved = "—" if m is None or not m0 else f"{m / m0:.0%}"
            row = [name, u, n, n0, f"{n / n0:.0%}", "—" if m is None else m, m0 or "—", saved]
            rows.append(row)
    return Table(
        f"Table {number} — solves per UAV (Cases {' and '.join(cases)})",
        (
            "case",
            "UAV",
            "solves with triggering",
            "without",
            "ratio",
            "new-plan messages with",
            "without",
            "ratio",
        ),
        tuple(map(tuple, rows)),
    )


def _table11(s: Summary, s0: Summary | None) -> Table:
    rows = []
    for u in s.uavs:
        for phase, v in s.solves[u].per_phase.items():
            without = s0.solves[u].per_phase[phase].total if s0 else v.steps
            rows.append([u, phase, v.total, without, *(v.per_condition[lab] for lab in LABELS)])
    return Table(
        "Table 11 — solves per phase and condition, with / without triggering (Example 3)",
        ("UAV", "phase", "with", "without", *LABELS),
        tuple(map(tuple, rows)),
        note=(
            "A solve counts under every condition that fired at it, so the condition columns "
            "can sum to more than 'with'."
        ),
    )


# A finding about the paper, measured by benchmarks/bench_cgwo_readings.py; the numbers are in
# docs/results.md and benchmarks/RESULTS.md section 8, not recomputed by a reproduce run.
CGWO_FINDING = (
    "The paper's central claim is that CGWO solves the local problems better than the PSO-based "
    "approach. We do not reproduce it. The paper's CGWO equations were lost; we implemented "
    "seven readings of its chaotic search consistent with its text (`[solver.cgwo]` options, "
    "docs/method.md) and measured them over 20 seeds. At its default budget (5460 evaluations) "
    "CGWO is further from the optimum than PSO and GWO on both benchmark snapshots "
    "(J/J_ref 1.0067 and 1.0205 against PSO's 1.0009 and 1.0002); the one reading that beats "
    "PSO anywhere (sinusoidal map, search around the best wolf, 1110 evaluations: 1.0124 "
    "against 1.0274 next to a zone) loses on Example 1's snapshot and converges later than PSO "
    "in all 10 closed-loop seeds. No reading's median best-cost curve at step 0 stays below "
    "PSO's beyond the first 2-15 % of its budget. In Example 1's closed loop (seeds 0-9) the "
    "default converges faster than PSO in 5 of 10 seeds, the best reading in 6 of 10, and that "
    "reading breaks Example 2's targets. The default stays our first reading (R0 in "
    "docs/method.md). The targets row 'CGWO converges faster than PSO' compares the one "
    "closed-loop run of this report (one seed): whichever way it goes, one seed decides nothing "
    "about the claim. Evidence: docs/results.md, benchmarks/RESULTS.md section 8; "
    "`swarmpc reproduce --seeds K` states the closed-loop claim over K seeds."
)


def build_sections(
    folder: Path, labels: Sequence[str], walls: Mapping[str, float], seeds: int = 1
) -> tuple[list[ReportSection], str]:
    """Draw the comparison figures and assemble the report sections; also a terminal table.

    With ``seeds`` K > 1 the runs are ``runs/<label>-s<k>``: claims become "k / K seeds",
    per-run figures show seed 0 and the centre-error figures the spread over seeds.
    """
    seed0 = None if seeds == 1 else 0
    runs = {label: RunData.load(folder / "runs" / seed_label(label, seed0)) for label in labels}
    summaries = load_summaries(folder, labels, seed0)
    sections: list[ReportSection] = []
    text = (
        "Each statement of the paper (or a target we set ourselves where the paper gives no "
        "number), the measured value and a verdict. 'n/a' marks a paper number we report but "
        "do not hold ourselves to."
    )
    if seeds == 1:
        text += (
            " Every verdict is of one run (one seed); a comparison of two runs, such as CGWO "
            "against PSO, is not evidence either way (see the next section)."
        )
    if seeds == 1:
        targets = targets_rows(summaries)
    else:
        per_seed = [targets_rows(load_summaries(folder, labels, k)) for k in range(seeds)]
        targets, claims = combine_over_seeds(per_seed)
        text += (
            f" Over {seeds} seeds (0..{seeds - 1}): the verdict counts the seeds where the "
            "statement holds, 'ours' gives medians over seeds and, where two values are "
            "compared, an exact paired Wilcoxon signed-rank p-value (two-sided).\n\n"
            + "\n".join(f"- {c}" for c in claims)
        )
    sections.append(
        ReportSection(
            "Targets: the paper's statements and ours",
            text,
            tables=(Table("Targets", TARGET_HEADERS, tuple(map(tuple, targets))),),
        )
    )
    title = "CGWO against PSO: the paper's claim is not reproduced"
    sections.append(ReportSection(title, CGWO_FINDING))

    def centre(pair: Mapping[str, RunData]) -> Figure:
        if seeds == 1:
            return pc.plot_centre_error_comparison(pair)
        groups = {
            n: [RunData.load(folder / "runs" / seed_label(n, k)) for k in range(seeds)]
            for n in pair
        }
        return pc.plot_centre_error_spread(groups)

    def pick(*names: str) -> dict[str, RunData]:
        return {n: runs[n] for n in names if n in runs}

    if "example1-cgwo" in runs:
        pair = pick("example1-cgwo", "example1-pso")
        sections.append(
            _figure_section(
                folder,
                "example1",
                "Example 1 — circle, solve every step, CGWO and PSO (paper Figs. 14–19)",
                "Three UAVs in a chain fly a line-abreast formation around a 6000 m circle "
                "at 135 m/s.",
                {
                    "ground_tracks": lambda: pc.plot_ground_tracks_comparison(pair),
                    "centre_error": lambda: centre(pair),
                    "distances": lambda: pc.plot_distances_comparison(pair),
                    "angles": lambda: pc.plot_angles_comparison(pair),
                    "states": lambda: pc.plot_states_comparison(pair),
                    "cost": lambda: pc.plot_cost_comparison(pair),
                    "convergence": lambda: pc.plot_convergence(pair),
                },
            )
        )
    ab = pick("example2-case-a", "example2-case-b")
    if ab:
        sections.append(
            _figure_section(
                folder,
                "example2_ab",
                "Example 2, Cases A and B — event-triggered, different angle constraints "
                "(Figs. 21–27)",
                "Rule `E2 | E3 | E4 | E7`. Case A: line abreast; "
                "Case B: a V with wings 45° behind.",
                {
                    "ground_tracks": lambda: pc.plot_ground_tracks_comparison(ab),
                    "centre_error": lambda: centre(ab),
                    "distances": lambda: pc.plot_distances_comparison(ab),
                    "triggers": lambda: plot_triggers_comparison(ab),
                },
                tables=(_solves_table(5, summaries, "AB"),),
            )
        )
    cd = pick("example2-case-c", "example2-case-d")
    if cd:
        sections.append(
            _figure_section(
                folder,
                "example2_cd",
                "Example 2, Cases C and D — event-triggered, different thresholds (Figs. 28–33)",
                "Case C has the lower thresholds, Case D the higher. "
                "Without triggering both are the "
                "same run as Case A untriggered, which is used as their 'without' column.",
                {
                    "centre_error": lambda: centre(cd),
                    "triggers": lambda: plot_triggers_comparison(cd),
                },
                tables=(_solves_table(7, summaries, "CD"),),
            )
        )
    if "example3" in runs:
        r3 = runs["example3"]
        sections.append(
            _figure_section(
                folder,
                "example3",
                "Example 3 — no-fly zones, five phases (Figs. 35–38, Table 11)",
                "Straight line at 30° and 135 m/s past two zones (R = 1500 m); rule "
                "`E1 | (E6 & (E2 | E4 | E5)) | E7`.",
                {
                    "ground_tracks": lambda: plot_ground_tracks(r3),
                    "centre_error": lambda: plot_centre_error(r3),
                    "zone_clearance": lambda: plot_zone_clearance(r3),
                    "distances": lambda: plot_distances(r3),
                    "states": lambda: plot_states(r3),
                    "triggers": lambda: plot_triggers(r3),
                    "phase_solves": lambda: plot_phase_solves(r3),
                },
                tables=(_table11(summaries["example3"], summaries.get("example3-untriggered")),),
            )
        )
    timing_rows = []
    folders = [seed_label(lab, None if seeds == 1 else k) for lab in labels for k in range(seeds)]
    for label in folders:
        t = load_summaries(folder, [label])[label].timing
        med = t.solve_time_median_s
        timing_rows.append(
            [
                label,
                f"{walls.get(label, t.wall_time_s):.1f}",
                t.uav_solves,
                "—" if med is None else f"{med * 1e3:.1f}",
                t.evaluations_total,
            ]
        )
    timing = Table(
        "Runs",
        ("run", "simulation wall s", "UAV solves", "median solve ms", "evaluations"),
        tuple(map(tuple, timing_rows)),
    )
    sections.append(
        ReportSection("Runs and timing", "Measured on this machine in this run.", tables=(timing,))
    )
    return sections, _terminal(targets)


def _terminal(rows: list[list[str]]) -> str:
    width = max(len(r[1]) for r in rows) if rows else 10
    lines = [f"{'ex':3s} {'statement':{width}s}  {'ours':34s} verdict"]
    for r in rows:
        lines.append(f"{r[0]:3s} {r[1]:{width}s}  {r[3][:34]:34s} {r[5]}")
    return "\n".join(lines)
