"""Make the figure gallery of docs/figures.md: every figure kind for 3, 12 and 50 UAVs and for
6 UAVs whose paths must cross.

Usage (from the repository root, swarmpc importable)::

    python docs/make_gallery.py          # into docs/figures/ and docs/figures.md
    python docs/make_gallery.py --uavs 8 100 --crossing 10 --out /tmp/look --no-page

Each run is a short straight-line flight past one no-fly zone with event-triggered re-planning
and two phases, so that every figure kind applies. In the crossing case the UAVs of a line
abreast start mirrored (the leftmost slot's UAV starts on the right), so every UAV crosses the
middle of the line. The scenario of each size is written out as
TOML beside its figures (``scenario-<n>uav.toml``): explicit ``[[uav]]`` entries, offsets and
links, nothing generated at run time. PNGs are drawn at 80 dpi and stored with 256 colours to keep
the committed files small.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from PIL import Image

from swarmpc.config.load import load_scenario
from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.io.write import write_run
from swarmpc.sim.loop import simulate
from swarmpc.viz.animate import write_animation
from swarmpc.viz.figures import run_figure_names, save_run_figures

HERE = Path(__file__).resolve().parent
HEADING_DEG = 30.0
SPACING_M = 300.0

CAPTIONS = {
    "ground_tracks": "Ground tracks of every UAV with the reference line, the no-fly zone and "
    "its safe ring; the panels below zoom on the formation at five instants, from the start "
    "to the final state.",
    "centre_error": "Distance of the formation centre from the reference (log scale), with the "
    "convergence tolerance `[metrics] convergence_m` and the convergence time.",
    "distances": "Distance of each communication link against its desired distance.",
    "angles": "Bearing error of each link relative to the reference heading.",
    "states": "Speed, acceleration, yaw angle and yaw rate of every UAV, with input limits.",
    "cost": "Optimal cost of each solve per UAV.",
    "convergence": "Best cost so far against optimizer iteration, for each UAV's solve at step 0.",
    "zone_clearance": "Clearance of every UAV to the nearest no-fly zone.",
    "triggers": "When each UAV re-solved, and which trigger conditions fired.",
    "phase_solves": "Solves and trigger conditions per phase.",
    "separation": "Distance of the closest pair of UAVs at every step, against "
    "`[safety] min_separation_m` and `collision_m`; steps below the minimum are shaded and "
    "marked, each stretch of them labelled with the pair that came closest.",
    "slot_error": "Each UAV's distance from its formation slot (the formation centre plus its "
    "offset turned to the reference heading), against `[metrics] slot_m`; the last quarter, "
    "which the formation warning checks, is shaded.",
}


def grid_shape(count: int) -> tuple[int, int]:
    """Rows (across the track) and columns (along it) of a near-square grid of ``count`` slots."""
    rows = max(1, math.isqrt(count))
    while count % rows:
        rows -= 1
    return rows, count // rows


def gallery_scenario(
    count: int, steps: int, solver_size: int = 20, crossing: bool = False
) -> dict[str, Any]:
    """A scenario of ``count`` UAVs in a grid formation flying a line past a no-fly zone.

    ``crossing``: a line abreast whose UAVs start mirrored across the track, so paths cross.
    """
    rows, cols = (count, 1) if crossing else grid_shape(count)
    names = [f"uav{k + 1}" for k in range(count)]
    slot = {}
    for k, name in enumerate(names):
        row, col = divmod(k, cols)
        slot[name] = (-(col - (cols - 1) / 2) * SPACING_M, ((rows - 1) / 2 - row) * SPACING_M)
    links = []
    for k, name in enumerate(names):
        row, col = divmod(k, cols)
        if col + 1 < cols:
            links.append([name, names[k + 1]])
        if row + 1 < rows:
            links.append([name, names[k + cols]])
    heading = math.radians(HEADING_DEG)
    rotation = np.array([[math.cos(heading), -math.sin(heading)],
                         [math.sin(heading), math.cos(heading)]])  # fmt: skip
    rng = np.random.default_rng(count)  # deterministic initial scatter per size
    uavs = []
    for name in names:
        along, left = slot[name]
        scatter = rng.normal(0.0, 40.0 if crossing else 120.0, size=2)
        if crossing:
            left = -left
        x, y = rotation @ np.array([along, left]) + scatter
        uavs.append({
            "name": name,
            "position_m": [round(float(x), 1), round(float(y), 1)],
            "heading_deg": round(HEADING_DEG + float(rng.normal(0.0, 3.0)), 2),
            "speed_mps": round(float(rng.uniform(125.0, 145.0)), 1),
        })  # fmt: skip
    half_width = (rows - 1) / 2 * SPACING_M
    radius = 500.0
    along_zone = 0.55 * 135.0 * steps * 0.5
    side = half_width + 0.9 * radius  # the zone overlaps the outer row's path
    zone_centre = rotation @ np.array([along_zone, side])
    duration = steps * 0.5
    return {
        "name": f"gallery-{count}uav{'-crossing' if crossing else ''}-v1",
        "description": f"Gallery: {count} UAVs in a {rows}x{cols} grid, line at 30 deg past a "
        "no-fly zone, event-triggered" + (", starting mirrored" if crossing else ""),
        "simulation": {"dt_s": 0.5, "steps": steps, "seed": 0},
        "limits": {
            "accel_mps2": [-5.0, 5.0],
            "yaw_rate_radps": [-0.1, 0.1],
            "speed_mps": [80.0, 200.0],
        },
        "uav": uavs,
        "communication": {"links": links},
        "reference": {
            "kind": "line",
            "start_m": [0.0, 0.0],
            "heading_deg": HEADING_DEG,
            "speed_mps": 135.0,
        },
        "formation": {"offsets_m": {name: list(slot[name]) for name in names}},
        "no_fly_zone": [
            {
                "center_m": [round(float(v), 1) for v in zone_centre],
                "radius_m": radius,
                "safe_factor": 1.5,
            }
        ],
        "cost": {"rate": 0.2},
        "mpc": {"horizon": 10},
        "solver": {"algorithm": "cgwo", "population": solver_size, "iterations": solver_size},
        "trigger": {"enabled": True, "rule": "E1 | (E6 & (E2 | E4 | E5)) | E7"},
        "phase": [
            {"name": "form up", "start_s": 0.0},
            {"name": "pass the zone", "start_s": round(0.4 * duration, 1)},
        ],
    }


def case_name(count: int, crossing: bool) -> str:
    """Folder name of a gallery case: ``12uav`` or ``6uav-crossing``."""
    return f"{count}uav{'-crossing' if crossing else ''}"


def make(
    count: int,
    steps: int,
    out: Path,
    dpi: int,
    solver_size: int = 20,
    crossing: bool = False,
    gif: bool = False,
    runs: Path | None = None,
) -> tuple[RunData, float, float]:
    """Run the gallery scenario of ``count`` UAVs; figures into ``out/<case>/``.

    With ``gif``, also ``out/<case>/formation.gif`` (not committed: for looking at). With
    ``runs``, the run folder is kept as ``runs/<case>`` and, if it is already there with the
    same scenario, reused instead of simulated again (to redraw after a change to a figure).
    Returns the run, the simulation time and the time to draw every figure, s.
    """
    case = case_name(count, crossing)
    target = out / case
    target.mkdir(parents=True, exist_ok=True)
    toml_path = out / f"scenario-{case}.toml"
    toml_path.write_text(
        tomli_w.dumps(gallery_scenario(count, steps, solver_size, crossing)), encoding="utf-8"
    )
    with tempfile.TemporaryDirectory() as scratch:
        folder = (runs if runs is not None else Path(scratch)) / case
        t0 = time.perf_counter()
        scenario = load_scenario(toml_path)
        if not _same_run(folder, scenario):
            write_run(simulate(scenario), folder, force=folder.exists())
        simulated = time.perf_counter() - t0
        run = RunData.load(folder)
        t0, cpu0 = time.perf_counter(), time.process_time()
        written = save_run_figures(run, folder, dpi=dpi)
        drawn = time.perf_counter() - t0
        print(f"{count} UAVs: figures took {time.process_time() - cpu0:.1f} s of CPU time",
              file=sys.stderr)  # fmt: skip
        for old in target.glob("*.png"):
            old.unlink()
        for path in written:
            _small_png(path, target / path.name)
        if gif:
            write_animation(run, target / "formation.gif", force=True)
    return run, simulated, drawn


def _small_png(source: Path, target: Path) -> None:
    """Copy a figure as a 256-colour PNG: the same to the eye, about a third of the bytes (the
    gallery is committed, so the repository stays small)."""
    with Image.open(source) as image:
        image.convert("RGB").quantize(256, dither=Image.Dither.NONE).save(target, optimize=True)


def _same_run(folder: Path, scenario: Any) -> bool:
    """Whether ``folder`` holds a finished run of ``scenario`` (its resolved file, the same)."""
    try:
        kept = load_scenario(folder / "scenario.toml")
    except SwarmpcError:  # missing or unreadable: simulate
        return False
    return (folder / "summary.json").is_file() and kept == scenario


def page(runs: dict[str, RunData]) -> str:
    """The Markdown of docs/figures.md for the runs made (case name → run)."""
    lines = [
        "# Figure gallery",
        "",
        "Every figure `swarmpc run` (or `swarmpc plot FOLDER`) draws into a run folder's",
        "`figures/`, for formations of 3, 12 and 50 UAVs and for 6 UAVs that start mirrored",
        "(every UAV has to cross the middle of the line, so paths cross). Made by",
        "`python docs/make_gallery.py` (the scenarios are `docs/figures/scenario-<case>.toml`);",
        "drawn at 80 dpi and stored with 256 colours here, 120 dpi in a run folder. With more",
        "than 10 UAVs or links the",
        "per-UAV and per-link figures show the median and the envelope (min to max) and name the",
        "worst few instead of one line each; the ground tracks then label by name the UAVs the",
        "terminal summary's warnings would name (the closest pair, the three furthest from",
        "their slots).",
        "",
    ]
    first = next(iter(runs.values()))
    names = list(dict.fromkeys(n for run in runs.values() for n in run_figure_names(run)))
    names.sort(key=lambda n: run_figure_names(first).index(n) if n in run_figure_names(first)
               else len(names))  # fmt: skip
    for name in names:
        lines += [f"## {name}.png", "", CAPTIONS.get(name, ""), ""]
        for case, run in runs.items():
            if name not in run_figure_names(run):
                continue
            image = f"figures/{case}/{name}.png"
            title = case.replace("uav", " UAVs").replace("-crossing", ", starting mirrored")
            lines += [f"**{title}**", "", f"![{name}, {title}]({image})", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", type=int, nargs="*", default=[3, 12, 50])
    parser.add_argument("--crossing", type=int, nargs="*", default=[6],
                        help="sizes of the mirrored line abreast (default 6)")  # fmt: skip
    parser.add_argument("--steps", type=int, default=160, help="steps per run (default 160)")
    parser.add_argument("--out", type=Path, default=HERE / "figures")
    parser.add_argument("--dpi", type=int, default=80)
    parser.add_argument("--solver-size", type=int, default=20,
                        help="population and iterations of CGWO (default 20)")  # fmt: skip
    parser.add_argument("--gif", action="store_true", help="also write formation.gif per case")
    parser.add_argument("--runs", type=Path, default=None,
                        help="keep run folders here; reuse those of the same scenario")  # fmt: skip
    parser.add_argument("--no-page", action="store_true", help="do not write docs/figures.md")
    args = parser.parse_args(argv)
    runs = {}
    cases = [(count, False) for count in args.uavs] + [(count, True) for count in args.crossing]
    for count, crossing in cases:
        run, simulated, drawn = make(count, args.steps, args.out, args.dpi, args.solver_size,
                                     crossing, args.gif, args.runs)  # fmt: skip
        runs[case_name(count, crossing)] = run
        print(f"{case_name(count, crossing)}: simulated in {simulated:.1f} s, figures drawn in "
              f"{drawn:.1f} s (wall clock)", file=sys.stderr)  # fmt: skip
    if not args.no_page:
        (HERE / "figures.md").write_text(page(runs), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
