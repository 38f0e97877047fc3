"""``[swarm]``: generated starts — names, patterns, seeding, separation, and the errors."""

from __future__ import annotations

import itertools
import math
import tomllib

import numpy as np
import pytest

from swarmpc.config.load import dump_scenario, load_scenario, parse_scenario
from swarmpc.config.swarm import SWARM_STREAM
from swarmpc.errors import ScenarioError


def _data(**swarm) -> dict:
    return {
        "name": "swarm-v1",
        "simulation": {"steps": 10, "seed": 3},
        "swarm": {"count": 12, **swarm},
        "communication": {"topology": "chain"},
        "reference": {"kind": "line", "start_m": [1000, 2000], "heading_deg": 30,
                      "speed_mps": 135},
        "formation": {"shape": "line", "spacing_m": 200},
    }  # fmt: skip


def _closest(s) -> float:
    p = [u.position_m for u in s.uavs]
    return min(math.dist(a, b) for a, b in itertools.combinations(p, 2))


def test_slots_start_each_uav_on_its_slot_at_the_reference_start():
    s = parse_scenario(_data())
    assert s.uav_names == tuple(f"uav{k:02d}" for k in range(1, 13))
    heading = math.radians(30)
    for uav in s.uavs:
        along, left = s.formation.offset(uav.name)
        x = 1000 + along * math.cos(heading) - left * math.sin(heading)
        y = 2000 + along * math.sin(heading) + left * math.cos(heading)
        assert uav.position_m == pytest.approx((x, y), abs=1e-5)
        assert uav.heading_deg == pytest.approx(30)
        assert uav.speed_mps == 135
    assert any(n.startswith("uav: generated from [swarm] count = 12") for n in s.notes)


@pytest.mark.parametrize("start", ["slots", "line", "block", "random"])
def test_every_pattern_keeps_the_minimum_separation_and_is_seeded(start):
    swarm = {"start": start, "scatter_m": 1500 if start == "random" else 80,
             "heading_scatter_deg": 10}  # fmt: skip
    s = parse_scenario(_data(**swarm))
    assert _closest(s) >= s.safety.min_separation_m
    assert all(abs(u.heading_deg - 30) <= 10 for u in s.uavs)
    again = parse_scenario(_data(**swarm))
    assert again.uavs == s.uavs
    other = _data(**swarm)
    other["simulation"]["seed"] = 4
    assert parse_scenario(other).uavs != s.uavs


def test_the_stream_is_keyed_by_seed_and_purpose():
    s = parse_scenario(_data(start="random", scatter_m=1500))
    rng = np.random.default_rng([3, SWARM_STREAM])
    r, phi = 1500 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    first = (1000 + r * math.cos(phi), 2000 + r * math.sin(phi))
    assert s.uavs[0].position_m == pytest.approx(first, abs=1e-5)


def test_block_and_line_spacing():
    s = parse_scenario(_data(start="block", spacing_m=300))
    assert _closest(s) == pytest.approx(300)
    xs = sorted({round(u.position_m[0], 3) for u in parse_scenario(_data(start="line")).uavs})
    assert len(xs) == 12  # a line abreast across a 30° heading: every x differs


@pytest.mark.parametrize(
    ("swarm", "field", "fragment"),
    [
        ({"start": "block", "spacing_m": 50}, "swarm.spacing_m", "at least safety.min_sep"),
        ({"start": "random", "scatter_m": 200}, "swarm.scatter_m", "do not fit in a disc"),
        ({"start": "random"}, "swarm.scatter_m", "a radius > 0"),
        ({"start": "slots", "spacing_m": 300}, "swarm.spacing_m", '"line" or "block"'),
        ({"start": "ring"}, "swarm.start", "one of"),
        ({"count": 1}, "swarm.count", ">= 2"),
        ({"colour": "red"}, "swarm.colour", "a key of [swarm]"),
    ],
)
def test_bad_swarms_name_the_field(swarm, field, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_data(**swarm))
    assert info.value.field == field, str(info.value)
    assert fragment in str(info.value)


def test_slots_nearer_than_the_minimum_without_scatter_are_refused():
    data = _data()
    data["formation"]["spacing_m"] = 60
    with pytest.raises(ScenarioError, match="found no place that far"):
        parse_scenario(data)


def test_swarm_and_uav_entries_together_are_an_error():
    data = _data()
    data["uav"] = [{"name": "a", "position_m": [0, 0], "heading_deg": 0, "speed_mps": 135}]
    with pytest.raises(ScenarioError, match=r"either \[swarm\] or \[\[uav\]\]"):
        parse_scenario(data)


def test_the_resolved_file_lists_the_uavs_and_reads_back_the_same():
    s = parse_scenario(_data(start="block", scatter_m=40))
    text = dump_scenario(s)
    assert "\n[swarm]\n" not in text and text.count("[[uav]]") == 12
    assert parse_scenario(tomllib.loads(text)) == s


def test_load_scenario_takes_a_mapping_validated_like_a_file():
    s = load_scenario(_data(), overrides=["simulation.steps=7"])
    assert s.simulation.steps == 7 and len(s.uavs) == 12
    bad = _data()
    bad["simulation"]["steps"] = 0
    with pytest.raises(ScenarioError) as info:
        load_scenario(bad)
    assert info.value.field == "simulation.steps"
    assert any("<mapping>" in note for note in info.value.__notes__)
