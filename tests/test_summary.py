"""The typed summary.json: round trip, the keys users read, and the new metrics on known arrays."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from swarmpc.config.load import parse_scenario
from swarmpc.errors import SwarmpcError
from swarmpc.io.metrics import RunArrays, compute_series, summarise
from swarmpc.io.summary import Summary, read_summary
from swarmpc.io.write import run_summary, write_run
from swarmpc.sim.loop import simulate

# The keys of summary.json before the typed Summary: users' scripts read them.
LEGACY_KEYS = {
    "name", "seed", "version", "algorithm", "steps", "dt_s", "uavs", "triggered", "rule",
    "solves", "tracking", "links", "links_all", "no_fly_zones", "last_quarter", "timing",
    "phases", "kernel", "kernel_threads",
}  # fmt: skip


def scenario(n: int = 2, steps: int = 8, **extra):
    data = {
        "name": "summary-test-v1",
        "simulation": {"steps": steps},
        "uav": [
            {"name": f"u{k}", "position_m": [0, -400 * k], "heading_deg": 0, "speed_mps": 135}
            for k in range(n)
        ],
        "communication": {"topology": "chain"},
        "reference": {"kind": "line", "start_m": [0, -200], "heading_deg": 0, "speed_mps": 135},
        "formation": {"shape": "line", "spacing_m": 400},
        "solver": {"population": 6, "iterations": 2},
        "mpc": {"horizon": 3},
    }
    data.update(extra)
    return parse_scenario(data)


def arrays(s, positions: np.ndarray, controls: np.ndarray | None = None) -> RunArrays:
    """A run whose UAVs were at ``positions (T+1, A, 2)``, heading 0 at 135 m/s."""
    t1, a, _ = positions.shape
    states = np.zeros((t1, a, 4))
    states[..., :2] = positions
    states[..., 3] = 135.0
    steps = t1 - 1
    return RunArrays(
        names=s.uav_names,
        states=states,
        controls=np.zeros((steps, a, 2)) if controls is None else controls,
        solved=np.ones((steps, a), dtype=bool),
        triggers=[[()] * a for _ in range(steps)],
        evaluations=np.ones((steps, a), dtype=int),
        solve_time_s=np.full((steps, a), 0.01),
    )


def summary_of(s, run: RunArrays) -> Summary:
    dt = s.simulation.dt_s
    times = np.arange(run.steps) * dt
    ref = np.stack([s.reference.start_m[0] + 135.0 * times, np.full(run.steps, -200.0)], axis=1)
    series = compute_series(s, run.names, run.states[:-1, :, :2], ref, np.zeros(run.steps))
    return summarise(s, run, series, "test")


def test_a_real_run_round_trips_through_summary_json_and_keeps_the_old_keys(tmp_path):
    log_ = simulate(scenario(n=3, steps=6))
    folder = write_run(log_, tmp_path / "run")
    data = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    assert LEGACY_KEYS <= set(data)
    assert {"separation", "slots", "chatter"} <= set(data)
    back = read_summary(folder)
    assert back == run_summary(log_) == Summary.from_dict(data)
    assert Summary.from_dict(back.to_dict()) == back
    assert back.to_json() == (folder / "summary.json").read_text(encoding="utf-8")
    assert back.uavs == ("u0", "u1", "u2")
    assert set(back.solves["u1"].per_condition) == {f"E{k}" for k in range(1, 9)}


def test_an_older_summary_without_the_new_records_still_reads(tmp_path):
    data = run_summary(simulate(scenario(steps=4))).to_dict()
    for key in ("separation", "slots", "chatter", "kernel", "kernel_threads"):
        del data[key]
    old = Summary.from_dict(data)
    assert old.separation is None and old.slots == {} and old.chatter is None


def test_a_malformed_summary_names_the_key():
    data = run_summary(simulate(scenario(steps=4))).to_dict()
    data["tracking"]["final_rms_m"] = "big"
    with pytest.raises(SwarmpcError, match=r"tracking\.final_rms_m: got 'big', expected a number"):
        Summary.from_dict(data)
    del data["tracking"]
    with pytest.raises(SwarmpcError, match=r"summary\.json\.tracking: .*missing"):
        Summary.from_dict(data)


def test_separation_finds_the_closest_pair_and_counts_the_steps_below():
    s = scenario(n=3, safety={"min_separation_m": 100})
    # u0 and u2 close in from 500 m apart by 100 m per step while u1 stays far away.
    steps = 8
    pos = np.zeros((steps + 1, 3, 2))
    pos[:, 1] = [5000.0, 5000.0]
    gap = np.maximum(500.0 - 100.0 * np.arange(steps + 1), 20.0)
    pos[:, 2, 1] = gap
    sep = summary_of(s, arrays(s, pos)).separation
    assert sep is not None
    assert sep.min_distance_m == pytest.approx(20.0)
    assert sep.min_pair == ("u0", "u2")
    assert sep.min_time_s == pytest.approx(5 * 0.5)  # the first step at 20 m
    assert sep.steps_below == int((gap < 100.0).sum())
    assert sep.first_below_s == pytest.approx(5 * 0.5)
    assert sep.first_below_pair == ("u0", "u2")


def test_slot_error_is_zero_on_the_slots_and_the_offset_distance_off_them():
    s = scenario(n=2, steps=8)
    times = np.arange(9) * 0.5
    pos = np.zeros((9, 2, 2))
    pos[:, :, 0] = 135.0 * times[:, None]
    pos[:, 0, 1], pos[:, 1, 1] = 0.0, -400.0  # the line's slots, 400 m apart: on the slots
    on = summary_of(s, arrays(s, pos)).slots
    assert max(e.max_last_quarter_m for e in on.values()) == pytest.approx(0.0, abs=1e-9)
    pos[:, 1, 1] = -500.0  # 100 m too wide: the centre moves 50 m, each UAV is 50 m off
    off = summary_of(s, arrays(s, pos)).slots
    assert off["u0"].max_last_quarter_m == pytest.approx(50.0)
    assert off["u1"].rms_last_quarter_m == pytest.approx(50.0)


def test_chatter_is_the_mean_step_change_over_the_range():
    s = scenario(n=2, steps=8)
    controls = np.zeros((8, 2, 2))
    controls[::2, :, 0] = 5.0  # acceleration bangs 0 <-> 5 every step: |Δa| = 5 of a 10 range
    controls[:, :, 1] = np.linspace(-0.1, 0.1, 8)[:, None]  # yaw rate ramps over its range
    pos = np.zeros((9, 2, 2))
    pos[:, 1, 1] = -400.0
    ch = summary_of(s, arrays(s, pos, controls)).chatter
    assert ch is not None
    assert ch.accel.overall == pytest.approx(0.5)
    assert ch.yaw_rate.overall == pytest.approx(1.0 / 7.0)


def test_zone_entry_is_timed_and_measured():
    s = scenario(n=2, no_fly_zone=[{"center_m": [1000, 0], "radius_m": 300}])
    pos = np.zeros((9, 2, 2))
    pos[:, 0, 0] = 200.0 * np.arange(9)  # u0 flies through the zone's centre at step 5
    pos[:, 1] = [0.0, -5000.0]
    (zone,) = summary_of(s, arrays(s, pos)).no_fly_zones
    assert zone.first_violation_uav == "u0"
    assert zone.first_violation_s == pytest.approx(4 * 0.5)  # 800 m: 200 m inside
    assert zone.max_depth_m == pytest.approx(300.0)
    assert zone.violations == 3  # 800, 1000, 1200 m
    assert math.isclose(zone.min_clearance_m, -300.0)
