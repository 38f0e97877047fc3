"""Figures and run folders with polygonal and moving zones: the reader gives each zone its
shape and motion, the figures draw them, and the slot errors follow a formation change."""

from __future__ import annotations

import tomllib

import numpy as np
import tomli_w

from fake_runs import make_fake_run
from swarmpc.io.read import RunData
from swarmpc.viz.run import plot_zone_clearance
from swarmpc.viz.safety import slot_error_series, slot_errors
from swarmpc.viz.tracks import plot_ground_tracks
from swarmpc.viz.zone_draw import closest_time_s


def _rewrite(folder, change):
    path = folder / "scenario.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    change(data)
    path.write_text(tomli_w.dumps(data), encoding="utf-8")


def test_polygon_and_moving_zones_are_read_and_drawn(tmp_path):
    folder = make_fake_run(tmp_path, steps=60, uavs=3, zones=True)

    def zones(data):
        data["no_fly_zone"] = [
            {"polygon_m": [[500, 300], [900, 300], [900, 700], [700, 500], [500, 700]]},
            {"center_m": [400, 2000], "radius_m": 100, "velocity_mps": [0, -40]},
        ]

    _rewrite(folder, zones)
    run = RunData.load(folder)
    polygon, moving = run.zones
    assert polygon.polygon is not None and not polygon.moving
    assert moving.polygon is None and moving.moving
    # a concave pentagon: (700, 400) inside, (700, 600) in its notch (outside)
    assert polygon.signed_distance(np.array([700.0, 400.0])) > 0
    assert polygon.signed_distance(np.array([700.0, 600.0])) < 0
    # the moving circle is 40 m further south each second
    here = np.array([400.0, 1600.0])
    assert abs(moving.signed_distance(here, 10.0) - 100.0) < 1e-9
    assert moving.outline(10.0)[:, 1].mean() < moving.outline(0.0)[:, 1].mean() - 399
    times = np.arange(run.positions.shape[0]) * run.dt_s
    assert run.time_s[0] <= closest_time_s(moving, run.positions, times) <= times[-1]
    for figure in (plot_ground_tracks(run), plot_zone_clearance(run)):
        figure.savefig(tmp_path / "f.png")
        assert (tmp_path / "f.png").stat().st_size > 1000


def test_slot_errors_follow_a_formation_change(tmp_path):
    folder = make_fake_run(tmp_path, steps=40, uavs=3, zones=False)
    start = 10.0

    def change(data):
        offsets = data["formation"]["offsets_m"]
        swapped = {name: [-a, -b] for name, (a, b) in offsets.items()}
        changed = {"name": "b", "start_s": start, "formation": {"offsets_m": swapped}}
        data["phase"] = [{"name": "a", "start_s": 0.0}, changed]

    _rewrite(folder, change)
    run = RunData.load(folder)
    errors = slot_errors(run)
    first = round(start / run.dt_s)
    offsets = run.scenario["formation"]["offsets_m"]
    before = np.array([offsets[u] for u in run.uavs], dtype=float)
    after = np.array([run.scenario["phase"][1]["formation"]["offsets_m"][u] for u in run.uavs])
    expected_before = slot_error_series(run.positions, run.reference_heading, before)
    expected_after = slot_error_series(run.positions, run.reference_heading, after)
    np.testing.assert_array_equal(errors[:first], expected_before[:first])
    np.testing.assert_array_equal(errors[first:], expected_after[first:])
    assert not np.allclose(expected_before[first:], expected_after[first:])
