"""Closed loop: generality, determinism, triggering and the E7 bound."""

import copy
import csv
import io

import numpy as np
import pytest

from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario, parse_scenario
from swarmpc.io.metrics import compute_series
from swarmpc.io.write import run_files
from swarmpc.sim.loop import simulate


def _base(n, links, kind="line", steps=30, **solver):
    uavs = []
    for k in range(n):
        left = (n - 1) / 2 * 400.0 - 400.0 * k
        uavs.append(
            {
                "name": f"u{k}",
                "position_m": [-60.0 * (k % 2), left + 30.0],
                "heading_deg": 0.0,
                "speed_mps": 130.0 + k,
            }
        )
    ref = (
        {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": 130.0}
        if kind == "line"
        else {
            "kind": "circle",
            "center_m": [0.0, -8000.0],
            "radius_m": 8000.0,
            "speed_mps": 130.0,
            "clockwise": True,
            "start_angle_deg": 90.0,
        }
    )
    return {
        "name": f"test-{n}-{kind}",
        "simulation": {"dt_s": 0.5, "steps": steps, "seed": 0},
        "uav": uavs,
        "communication": {"links": links},
        "reference": ref,
        "formation": {
            "offsets_m": {
                u["name"]: [0.0, (n - 1) / 2 * 400.0 - 400.0 * k] for k, u in enumerate(uavs)
            }
        },
        "solver": {"algorithm": "cgwo", "population": 12, "iterations": 8, **solver},
        # The paper's weights: the tracking term itself scales by N/3, keeping the balance
        # of the 3-UAV paper examples (see docs/method.md). A small control-rate penalty smooths
        # the small-budget plans (as in the Example 2 and 3 files); without it convergence with
        # this tiny budget depends on the seed. No slot term, no separation (paper terms only).
        "cost": {"tracking": 1.0, "terminal": 5.0, "rate": 0.2, "slot": 0.0},
        "safety": {"min_separation_m": 0.0},
        "mpc": {"horizon": 10, "block_steps": 1},
    }


def _series(log):
    return compute_series(
        log.scenario, log.names, log.states[:-1, :, :2], log.reference, log.reference_heading
    )


@pytest.mark.parametrize("kind", ["line", "circle"])
def test_five_uav_chain_converges(kind):
    names = [f"u{k}" for k in range(5)]
    links = [[names[k], names[k + 1]] for k in range(4)]
    log = simulate(parse_scenario(_base(5, links, kind, steps=80)))
    s = _series(log)
    # Small solver budget (fast test), so the tolerance is loose; with the unscaled weights the
    # error grows past 25 m instead (see docs/method.md).
    assert s.centre_error[0] > 30.0
    assert s.centre_error[-20:].max() < 8.0
    assert np.abs(s.distance[-10:] - s.desired_distance).max() < 25.0


@pytest.mark.parametrize(("delay", "centre_tol", "distance_tol"), [(0, 6.0, 10.0), (2, 8.0, 10.0)])
def test_four_uav_star_converges(delay, centre_tol, distance_tol):
    # Leaves of the star hear each other only through the hub; with a relay delay their
    # estimates of each other are 2 steps old (rolled forward), which costs accuracy.
    links = [["u0", "u1"], ["u0", "u2"], ["u0", "u3"]]
    data = _base(4, links, steps=100)
    data["communication"]["relay_delay_steps"] = delay
    log = simulate(parse_scenario(data))
    s = _series(log)
    assert s.centre_error[0] > 40.0
    assert s.centre_error[-40:].max() < centre_tol
    assert np.abs(s.distance[-10:] - s.desired_distance).max() < distance_tol


def _trajectory_without_timing(log):
    text = run_files(log)["trajectory.csv"]
    rows = list(csv.DictReader(io.StringIO(text)))
    for r in rows:
        r.pop("solve_time_s")
    return rows


def test_same_seed_is_bit_identical_and_other_seed_differs():
    data = _base(3, [["u0", "u1"], ["u1", "u2"]], steps=12)
    a = _trajectory_without_timing(simulate(parse_scenario(data)))
    b = _trajectory_without_timing(simulate(parse_scenario(copy.deepcopy(data))))
    assert a == b
    data["simulation"]["seed"] = 1
    c = _trajectory_without_timing(simulate(parse_scenario(data)))
    assert a != c


def test_uav_order_in_the_file_changes_only_row_order():
    data = _base(3, [["u0", "u1"], ["u1", "u2"]], steps=12)
    shuffled = copy.deepcopy(data)
    shuffled["uav"] = [data["uav"][k] for k in (2, 0, 1)]
    key = lambda r: (int(r["step"]), r["uav"])  # noqa: E731
    a = sorted(_trajectory_without_timing(simulate(parse_scenario(data))), key=key)
    b = sorted(_trajectory_without_timing(simulate(parse_scenario(shuffled))), key=key)
    assert a == b


def test_triggered_run_solves_less_and_respects_the_e7_bound():
    sc = load_scenario(
        resolve_scenario_path("example2-circle-case-a-v1"),
        ["simulation.steps=80", "solver.population=12", "solver.iterations=10"],
    )
    log = simulate(sc)
    untriggered = simulate(
        load_scenario(
            resolve_scenario_path("example2-circle-case-a-v1"),
            [
                "simulation.steps=80",
                "solver.population=12",
                "solver.iterations=10",
                "trigger.enabled=false",
            ],
        )
    )
    assert log.solved.sum() < untriggered.solved.sum() == 80 * 3
    k_max = sc.trigger.max_interval_steps
    for a in range(3):
        idx = np.flatnonzero(log.solved[:, a])
        assert idx[0] == 0
        gaps = np.diff(np.append(idx, log.steps))
        assert gaps.max() <= k_max
    # every solve says why it happened
    for t in range(log.steps):
        for a in range(3):
            assert bool(log.triggers[t][a]) == bool(log.solved[t, a])
