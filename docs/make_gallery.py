"""Make the figure gallery of docs/figures.md: every figure kind for a 3-UAV and a 30-UAV run.

Usage (from the repository root, swarmpc importable)::

    python docs/make_gallery.py          # 3 and 30 UAVs into docs/figures/ and docs/figures.md
    python docs/make_gallery.py --uavs 8 100 --out /tmp/look --no-page   # other sizes, elsewhere

Each run is a short straight-line flight past one no-fly zone with event-triggered re-planning
and two phases, so that every figure kind applies. The scenario of each size is written out as
TOML beside its figures (``scenario-<n>uav.toml``): explicit ``[[uav]]`` entries, offsets and
links, nothing generated at run time. PNGs are drawn at 80 dpi to keep the committed files small.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from swarmpc.config.load import load_scenario
from swarmpc.io.read import RunData
from swarmpc.io.write import write_run
from swarmpc.sim.loop import simulate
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
}


def grid_shape(count: int) -> tuple[int, int]:
    """Rows (across the track) and columns (along it) of a near-square grid of ``count`` slots."""
    rows = max(1, math.isqrt(count))
    while count % rows:
        rows -= 1
    return rows, count // rows


def gallery_scenario(count: int, steps: int, solver_size: int = 20) -> dict[str, Any]:
    """A scenario of ``count`` UAVs in a grid formation flying a line past a no-fly zone."""
    rows, cols = grid_shape(count)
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
        scatter = rng.normal(0.0, 120.0, size=2)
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
        "name": f"gallery-{count}uav-v1",
        "description": f"Gallery: {count} UAVs in a {rows}x{cols} grid, line at 30 deg past a "
        "no-fly zone, event-triggered",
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


def make(
    count: int, steps: int, out: Path, dpi: int, solver_size: int = 20
) -> tuple[RunData, float, float]:
    """Run the gallery scenario of ``count`` UAVs; figures into ``out/<count>uav/``.

    Returns the run, the simulation time and the time to draw every figure, s.
    """
    target = out / f"{count}uav"
    target.mkdir(parents=True, exist_ok=True)
    toml_path = out / f"scenario-{count}uav.toml"
    toml_path.write_text(
        tomli_w.dumps(gallery_scenario(count, steps, solver_size)), encoding="utf-8"
    )
    t0 = time.perf_counter()
    log = simulate(load_scenario(toml_path))
    simulated = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as scratch:
        folder = write_run(log, Path(scratch) / "run")
        run = RunData.load(folder)
        t0, cpu0 = time.perf_counter(), time.process_time()
        written = save_run_figures(run, folder, dpi=dpi)
        drawn = time.perf_counter() - t0
        print(f"{count} UAVs: figures took {time.process_time() - cpu0:.1f} s of CPU time",
              file=sys.stderr)  # fmt: skip
        for old in target.glob("*.png"):
            old.unlink()
        for path in written:
            shutil.copy(path, target / path.name)
    return run, simulated, drawn


def page(runs: dict[int, RunData]) -> str:
    """The Markdown of docs/figures.md for the runs made."""
    sizes = sorted(runs)
    lines = [
        "# Figure gallery",
        "",
        "Every figure `swarmpc run` (or `swarmpc plot FOLDER`) draws into a run folder's",
        "`figures/`, for a small and a large formation. Made by `python docs/make_gallery.py`",
        "(the scenarios are `docs/figures/scenario-<n>uav.toml`); drawn at 80 dpi here, 120 dpi",
        "in a run folder. With more than 10 UAVs or links the per-UAV and per-link figures show",
        "the median and the envelope (min to max) and highlight the worst few instead of",
        "one line each.",
        "",
    ]
    for name in run_figure_names(runs[sizes[0]]):
        lines += [f"## {name}.png", "", CAPTIONS.get(name, ""), ""]
        for size in sizes:
            image = f"figures/{size}uav/{name}.png"
            lines += [f"**{size} UAVs**", "", f"![{name}, {size} UAVs]({image})", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", type=int, nargs="+", default=[3, 30])
    parser.add_argument("--steps", type=int, default=160, help="steps per run (default 160)")
    parser.add_argument("--out", type=Path, default=HERE / "figures")
    parser.add_argument("--dpi", type=int, default=80)
    parser.add_argument("--solver-size", type=int, default=20,
                        help="population and iterations of CGWO (default 20)")  # fmt: skip
    parser.add_argument("--no-page", action="store_true", help="do not write docs/figures.md")
    args = parser.parse_args(argv)
    runs = {}
    for count in args.uavs:
        run, simulated, drawn = make(count, args.steps, args.out, args.dpi, args.solver_size)
        runs[count] = run
        print(f"{count} UAVs: simulated in {simulated:.1f} s, figures drawn in {drawn:.1f} s "
              f"(wall clock)",
              file=sys.stderr)  # fmt: skip
    if not args.no_page:
        (HERE / "figures.md").write_text(page(runs), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
