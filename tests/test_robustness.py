"""The robustness section of ``reproduce --robustness``: its cases run, its table has a row per
case and target, and the targets are computed from the run (not assumed)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.config.load import load_scenario
from swarmpc.report.robustness import CASES, robustness_section, run_targets
from swarmpc.sim.loop import simulate

TINY = ("simulation.steps=8", "solver.population=8", "solver.iterations=4")


def test_run_targets_measure_the_run() -> None:
    log_ = simulate(load_scenario("example3-line-nofly-v1", TINY))
    got = run_targets(log_)
    positions = log_.states[:, :, :2]
    pair = np.linalg.norm(positions[:, 0] - positions[:, 1], axis=-1).min()
    assert got.closest_m <= pair
    assert got.zone_steps == 0 and got.met["zones"]
    assert got.link_error_m > 20.0 and not got.met["link"]  # 4 s in: not yet in formation


def test_robustness_section_has_every_case_and_target(tmp_path) -> None:
    pytest.importorskip("jsbsim")
    drawn = []

    def figure(folder):
        drawn.append(folder)
        return folder / "figures" / "plant_tracking.png"

    section = robustness_section(tmp_path / "robustness", 1, TINY, figure)
    rows = section.tables[0].rows
    assert {r[0] for r in rows} == {c.label for c in CASES}
    assert len(rows) == 4 * len(CASES)
    assert all(r[2] in ("0/1", "1/1") for r in rows)
    assert drawn == [tmp_path / "robustness" / "example1-jsbsim-s0"]
    assert (tmp_path / "robustness" / "example3-wind-s0" / "trajectory.csv").exists()
    bare = robustness_section(tmp_path / "again", 1, TINY)  # no figure asked for: none drawn
    assert bare.figures == () and bare.tables[0].rows == rows
