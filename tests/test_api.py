"""The Python entry points a newcomer reaches for first (README "From Python")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import swarmpc
from swarmpc.errors import SwarmpcError

SEED_NAME = "example1-circle-cgwo-v1"
SHORT = ["simulation.steps=3", "solver.population=6", "solver.iterations=2"]


def test_package_exports_the_entry_points() -> None:
    from swarmpc.api import write_run
    from swarmpc.config.load import load_scenario
    from swarmpc.io.read import RunData
    from swarmpc.io.write import run_summary
    from swarmpc.sim.loop import simulate

    assert swarmpc.load_scenario is load_scenario
    assert swarmpc.simulate is simulate
    assert swarmpc.write_run is write_run
    assert swarmpc.run_summary is run_summary
    assert swarmpc.RunData is RunData
    assert {"load_scenario", "simulate", "write_run", "run_summary", "RunData"} <= set(
        swarmpc.__all__
    )
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = swarmpc.nothing  # type: ignore[attr-defined]


def test_import_swarmpc_stays_cheap() -> None:
    code = "import sys, swarmpc; print('numpy' in sys.modules, 'swarmpc.sim.loop' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True)  # fmt: skip
    assert done.stdout.split() == ["False", "False"]


def test_load_scenario_accepts_a_shipped_name() -> None:
    scenario = swarmpc.load_scenario(SEED_NAME, SHORT)
    assert scenario.name == SEED_NAME and scenario.simulation.steps == 3
    assert swarmpc.load_scenario(SEED_NAME + ".toml").name == SEED_NAME


def test_load_scenario_prefers_an_existing_file(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    Path(f"{SEED_NAME}.toml").write_text("not toml [", encoding="utf-8")
    with pytest.raises(SwarmpcError, match="valid TOML"):
        swarmpc.load_scenario(f"{SEED_NAME}.toml")


def test_load_scenario_of_a_missing_file_is_an_error() -> None:
    with pytest.raises(SwarmpcError, match="an existing TOML file"):
        swarmpc.load_scenario("no-such-scenario")


def test_log_repr_is_one_short_line_and_write_run_names_the_argument(tmp_path: Path) -> None:
    log = swarmpc.simulate(swarmpc.load_scenario(SEED_NAME, SHORT))
    text = repr(log)
    assert len(text) < 200 and "\n" not in text
    assert text.startswith(f"SimulationLog('{SEED_NAME}', 3 steps of 0.5 s, 3 UAVs, 9 solves")
    assert "x (m), y (m), heading (rad" in (type(log).__doc__ or "")
    summary = swarmpc.run_summary(log)
    assert summary.tracking.threshold_m == 6.0
    out = swarmpc.write_run(log, tmp_path / "run", figures=False)
    with pytest.raises(SwarmpcError, match=r"pass force=True"):
        swarmpc.write_run(log, out, figures=False)
    swarmpc.write_run(log, out, figures=False, force=True)
    run = swarmpc.RunData.load(out)
    assert run.steps == 3
    assert run.final_positions.tolist() == log.states[-1, :, :2].tolist()
