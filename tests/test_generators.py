"""Generated formation shapes and communication topologies (SPEC section 10)."""

from __future__ import annotations

import itertools
import math
import tomllib

import pytest

from swarmpc.config import generators as gen
from swarmpc.config.load import dump_scenario, parse_scenario
from swarmpc.core.topology import components
from swarmpc.errors import ScenarioError

SIZES = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13, 20, 30, 50, 100)


def _dist(p, q):
    return math.hypot(p[0] - q[0], p[1] - q[1])


@pytest.mark.parametrize("shape", gen.SHAPES)
@pytest.mark.parametrize("n", SIZES)
def test_shapes_are_centred_with_n_distinct_slots_at_least_the_spacing_apart(shape, n):
    s = 250.0
    slots = gen.shape_offsets(shape, n, s)
    assert len(slots) == n
    assert abs(sum(a for a, _ in slots) / n) < 1e-6
    assert abs(sum(b for _, b in slots) / n) < 1e-6
    if n >= 2:
        closest, _, _ = gen.closest_pair(slots)
        # A vee at 45 deg has its closest pair on the wings (s) or across the apex (2 s cos 45).
        assert closest == pytest.approx(s, rel=1e-9) or closest > s


@pytest.mark.parametrize("n", (2, 5, 10))
def test_line_and_column_are_straight_with_uav1_left_and_in_front(n):
    line = gen.shape_offsets("line", n, 100.0)
    assert all(a == 0 for a, _ in line)
    assert [b for _, b in line] == sorted((b for _, b in line), reverse=True)
    column = gen.shape_offsets("column", n, 100.0)
    assert all(b == 0 for _, b in column)
    assert column[0][0] == max(a for a, _ in column)
    assert all(_dist(p, q) == pytest.approx(100.0) for p, q in itertools.pairwise(line))


@pytest.mark.parametrize("angle", (0.0, 30.0, 45.0, 80.0))
def test_vee_wings_are_swept_back_by_the_angle_with_the_apex_in_front(angle):
    slots = gen.shape_offsets("vee", 7, 100.0, angle)
    apex = slots[3]
    assert apex[0] == max(a for a, _ in slots)
    for k, p in enumerate(slots):
        if k != 3:
            rank = abs(k - 3)
            assert _dist(p, apex) == pytest.approx(100.0 * rank)
            sweep = math.degrees(math.atan2(apex[0] - p[0], abs(p[1] - apex[1])))
            assert sweep == pytest.approx(angle, abs=1e-6)
            assert (p[1] > apex[1]) == (k < 3)  # slots run left to right


def test_vee_of_three_is_the_paper_case_b_shape():
    slots = gen.shape_offsets("vee", 3, 1000.0, 45.0)
    back = 1000.0 / math.sqrt(2)
    assert slots[1][0] - slots[0][0] == pytest.approx(back)
    assert slots[0][1] - slots[1][1] == pytest.approx(back)
    assert slots[2][1] - slots[1][1] == pytest.approx(-back)


@pytest.mark.parametrize("n", (4, 6, 8, 10, 12))
def test_box_is_a_hollow_rectangle_on_the_lattice(n):
    slots = gen.shape_offsets("box", n, 100.0)
    alongs = sorted({round(a, 6) for a, _ in slots})
    lefts = sorted({round(b, 6) for _, b in slots})
    # Every slot lies on the outer edge of the bounding rectangle.
    for a, b in slots:
        assert round(a, 6) in (alongs[0], alongs[-1]) or round(b, 6) in (lefts[0], lefts[-1])
    assert abs(len(alongs) - len(lefts)) <= 1


def test_grid_fills_rows_from_the_front_and_centres_a_short_last_row():
    slots = gen.shape_offsets("grid", 7, 100.0)  # 3 columns: 3 + 3 + 1
    rows = sorted({round(a, 6) for a, _ in slots}, reverse=True)
    assert len(rows) == 3
    last = [p for p in slots if round(p[0], 6) == rows[-1]]
    assert len(last) == 1 and last[0][1] == pytest.approx(0.0)


def test_circle_neighbours_are_the_spacing_apart():
    slots = gen.shape_offsets("circle", 12, 100.0)
    for k in range(12):
        assert _dist(slots[k], slots[(k + 1) % 12]) == pytest.approx(100.0)
    assert slots[0][1] == pytest.approx(0.0) and slots[0][0] > 0


def test_bad_shape_arguments():
    with pytest.raises(ValueError, match="unknown shape"):
        gen.shape_offsets("diamond", 4, 100.0)
    with pytest.raises(ValueError):
        gen.shape_offsets("line", 0, 100.0)


def _degrees(n, links):
    deg = [0] * n
    for i, j in links:
        deg[i] += 1
        deg[j] += 1
    return deg


@pytest.mark.parametrize("n", (2, 3, 4, 7, 16, 30, 100))
@pytest.mark.parametrize("topology", gen.TOPOLOGIES)
def test_topologies_are_simple_connected_graphs_with_their_degrees(n, topology):
    slots = gen.shape_offsets("grid", n, 100.0)
    links = gen.topology_links(topology, slots, neighbours=2)
    assert all(0 <= i < j < n for i, j in links)
    assert len(set(links)) == len(links)
    assert len(components(range(n), links)) == 1
    deg = _degrees(n, links)
    expected_max = {"chain": 2, "ring": 2, "star": n - 1, "complete": n - 1}
    if topology in expected_max:
        assert max(deg) == min(expected_max[topology], n - 1)
    if topology == "grid":
        assert max(deg) <= 4 and (n < 9 or max(deg) == 4)
    if topology == "ring" and n >= 3:
        assert set(deg) == {2}
    if topology == "star":
        assert deg[0] == n - 1 and set(deg[1:]) == {1}
    if topology == "complete":
        assert len(links) == n * (n - 1) // 2
    if topology == "nearest":
        assert min(deg) >= min(2, n - 1)


def test_grid_topology_links_the_grid_shape_s_lattice_neighbours():
    slots = gen.shape_offsets("grid", 9, 100.0)
    for i, j in gen.topology_links("grid", slots):
        assert _dist(slots[i], slots[j]) == pytest.approx(100.0)


def test_range_links_are_exactly_the_pairs_within_range():
    slots = gen.shape_offsets("grid", 16, 100.0)
    links = set(gen.topology_links(None, slots, range_m=150.0))
    for i in range(16):
        for j in range(i + 1, 16):
            assert ((i, j) in links) == (_dist(slots[i], slots[j]) <= 150.0)


def test_nearest_can_split_into_groups():
    slots = [(0.0, 0.0), (0.0, 10.0), (0.0, 20.0), (0.0, 1000.0), (0.0, 1010.0), (0.0, 1020.0)]
    links = gen.topology_links("nearest", slots, neighbours=2)
    assert components(range(6), links) == [[0, 1, 2], [3, 4, 5]]


# --- in scenario files -------------------------------------------------------------------------


def swarm(n: int, formation: dict, communication: dict) -> dict:
    return {
        "name": "gen-v1",
        "simulation": {"steps": 10},
        "uav": [
            {"name": f"u{k}", "position_m": [0, -300 * k], "heading_deg": 0, "speed_mps": 135}
            for k in range(n)
        ],
        "communication": communication,
        "reference": {"kind": "line", "start_m": [0, 0], "heading_deg": 0, "speed_mps": 135},
        "formation": formation,
    }


def test_shape_and_topology_resolve_to_explicit_lists_that_round_trip():
    data = swarm(6, {"shape": "vee", "spacing_m": 300}, {"topology": "nearest", "neighbours": 3})
    s = parse_scenario(data)
    assert s.formation.offsets_m == tuple(
        (f"u{k}", o) for k, o in enumerate(gen.shape_offsets("vee", 6, 300.0))
    )
    assert len(s.communication.links) >= 6
    assert any("shape = 'vee'" in n for n in s.notes)
    assert any("topology = 'nearest', neighbours = 3" in n for n in s.notes)
    text = dump_scenario(s)
    resolved = tomllib.loads(text)
    assert "shape" not in resolved["formation"] and "offsets_m" in resolved["formation"]
    assert "topology" not in resolved["communication"] and resolved["communication"]["links"]
    assert parse_scenario(resolved) == s


def test_range_links_in_a_file():
    s = parse_scenario(swarm(4, {"shape": "line", "spacing_m": 200}, {"range_m": 250}))
    assert s.communication.links == (("u0", "u1"), ("u1", "u2"), ("u2", "u3"))


@pytest.mark.parametrize(
    ("formation", "communication", "field", "fragment"),
    [
        ({"shape": "line", "spacing_m": 200, "offsets_m": {}}, {"topology": "chain"},
         "formation.shape", "not both"),
        ({"shape": "line", "spacing_m": 200}, {"topology": "chain", "links": []},
         "communication.topology", "not both"),
        ({"shape": "line", "spacing_m": 200}, {"topology": "ring", "range_m": 5},
         "communication.range_m", "not both"),
        ({"shape": "hexagon", "spacing_m": 200}, {"topology": "chain"},
         "formation.shape", "one of line"),
        ({"shape": "line"}, {"topology": "chain"}, "formation.spacing_m", "required"),
        ({"shape": "vee", "spacing_m": 200, "vee_angle_deg": 90}, {"topology": "chain"},
         "formation.vee_angle_deg", "< 90"),
        ({"spacing_m": 200, "offsets_m": {}}, {"topology": "chain"},
         "formation.spacing_m", "not both"),
        ({"spacing_m": 200}, {"topology": "chain"}, "formation.spacing_m", "formation.shape"),
        ({"shape": "line", "spacing_m": 200}, {"topology": "mesh"},
         "communication.topology", "one of chain"),
        ({"shape": "line", "spacing_m": 200}, {"topology": "chain", "neighbours": 3},
         "communication.neighbours", "nearest"),
        ({"shape": "line", "spacing_m": 200}, {"topology": "nearest", "neighbours": 0},
         "communication.neighbours", ">= 1"),
        ({"shape": "line", "spacing_m": 200}, {"range_m": 100},
         "communication", "splits them into 4 groups"),
    ],
)  # fmt: skip
def test_generator_errors_name_the_field(formation, communication, field, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(swarm(4, formation, communication))
    assert info.value.field == field
    assert fragment in str(info.value)


def test_both_forms_exit_2_from_the_cli_and_run_folders_list_the_explicit_forms(tmp_path, capsys):
    import tomli_w

    from swarmpc.cli import main

    data = swarm(3, {"shape": "line", "spacing_m": 300, "offsets_m": {}}, {"topology": "chain"})
    bad = tmp_path / "bad.toml"
    bad.write_text(tomli_w.dumps(data), encoding="utf-8")
    assert main(["validate", str(bad)]) == 2
    assert "formation.shape" in capsys.readouterr().err
    del data["formation"]["offsets_m"]
    good = tmp_path / "good.toml"
    good.write_text(tomli_w.dumps(data), encoding="utf-8")
    out = tmp_path / "run"
    argv = ["-q", "run", str(good), "--out", str(out), "--no-figures",
            "--set", "simulation.steps=2", "--set", "solver.population=4",
            "--set", "solver.iterations=1"]  # fmt: skip
    assert main(argv) == 0
    resolved = tomllib.loads((out / "scenario.toml").read_text(encoding="utf-8"))
    assert set(resolved["formation"]["offsets_m"]) == {"u0", "u1", "u2"}
    assert resolved["communication"]["links"] == [["u0", "u1"], ["u1", "u2"]]
    assert "shape" not in resolved["formation"] and "topology" not in resolved["communication"]
