"""Tests of scenario validation, overrides and the TOML round trip (SPEC section 7)."""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpc.config.load import (
    apply_overrides,
    dump_scenario,
    load_scenario,
    parse_scenario,
    scenario_to_dict,
    with_seed,
)
from swarmpc.config.schema import (
    REFERENCE_KINDS,
    CircleReferenceConfig,
    LineReferenceConfig,
    SimulationConfig,
    TriggerConfig,
    UAVConfig,
    WaypointsReferenceConfig,
)
from swarmpc.control.rules import RuleError
from swarmpc.errors import ScenarioError
from swarmpc.optimizers import registry


def minimal() -> dict:
    """Three UAVs in a chain on a circle: the smallest scenario with every required key."""
    return {
        "name": "test-chain-v1",
        "simulation": {"steps": 40},
        "uav": [
            {"name": "uav1", "position_m": [-300, 7300], "heading_deg": 3, "speed_mps": 130},
            {"name": "uav2", "position_m": [-500, 6000], "heading_deg": 0, "speed_mps": 140},
            {"name": "uav3", "position_m": [-200, 4700], "heading_deg": -3, "speed_mps": 125},
        ],
        "communication": {"links": [["uav1", "uav2"], ["uav2", "uav3"]]},
        "reference": {
            "kind": "circle",
            "center_m": [0, 0],
            "radius_m": 6000,
            "speed_mps": 135,
            "clockwise": True,
            "start_angle_deg": 90,
        },
        "formation": {"offsets_m": {"uav1": [0, 1000], "uav2": [0, 0], "uav3": [0, -1000]}},
    }


def rich() -> dict:
    """Every table present, with non-default values."""
    data = minimal()
    data.update(
        description="all tables\nsecond line",
        simulation={"dt_s": 0.25, "steps": 600, "seed": 7},
        limits={"accel_mps2": [-4, 6], "yaw_rate_radps": [-0.2, 0.15], "speed_mps": [90, 210]},
        reference={"kind": "line", "start_m": [0, 6000], "heading_deg": 30, "speed_mps": 135},
        cost={"effort": 0.5, "rate": 0.25, "terminal": 3},
        no_fly_zone=[
            {"center_m": [8000, 10000], "radius_m": 1500},
            {"center_m": [20000, 20000], "radius_m": 1500, "safe_factor": 2},
        ],
        mpc={"horizon": 12, "integrator": "rk4"},
        solver={"algorithm": "pso", "population": 20, "pso": {"inertia": 0.6}, "gwo": {}},
        trigger={
            "enabled": True,
            "rule": "E1 | (E6 & (E2 | E4 | E5)) | E7",
            "max_interval_steps": 8,
            "predict_steps": 3,
        },
        phase=[{"name": "cruise", "start_s": 0}, {"name": "zone 1", "start_s": 30.5}],
        notes=["hand-written note"],
    )
    data["communication"]["relay_delay_steps"] = 1
    data["formation"].update(distance_band_m=5, angle_band_deg=1)
    return data


def fails(data: dict, field: str, fragment: str) -> ScenarioError:
    """Assert that ``data`` is rejected on ``field`` with ``fragment`` in a short message."""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    error = info.value
    assert error.field == field, str(error)
    assert fragment in str(error)
    assert 1 <= len(str(error).splitlines()) <= 3
    return error


def edited(edit) -> dict:
    data = minimal()
    edit(data)
    return data


# --- valid scenarios ---------------------------------------------------------------------------


def test_minimal_scenario_loads_with_defaults():
    s = parse_scenario(minimal())
    assert s.name == "test-chain-v1"
    assert s.simulation == SimulationConfig(dt_s=0.5, steps=40, seed=0)
    assert s.limits.speed_mps == (80.0, 200.0)
    assert s.uav_names == ("uav1", "uav2", "uav3")
    assert s.uavs[0] == UAVConfig(
        name="uav1", position_m=(-300.0, 7300.0), heading_deg=3.0, speed_mps=130.0
    )
    assert isinstance(s.reference, CircleReferenceConfig)
    assert s.reference.kind == "circle"
    assert s.formation.offset("uav1") == (0.0, 1000.0)
    assert (s.mpc.horizon, s.mpc.block_steps) == (40, 4)  # v2 defaults (docs/method.md)
    assert s.mpc.integrator == "euler"
    assert s.safety.min_separation_m == 100.0
    assert (s.cost.slot, s.cost.rate, s.cost.no_fly_depth) == (1.0, 10.0, 1.0)
    assert s.solver.algorithm == "cgwo"
    assert s.solver.params == registry.params_type("cgwo")()
    assert dict(s.solver.tables) == {"cgwo": s.solver.params}
    assert s.trigger.enabled is False
    assert s.trigger.max_interval_steps == 40  # = mpc.horizon
    assert s.trigger.parsed_rule is None
    assert s.no_fly_zones == ()
    assert s.phases == ()
    assert s.notes == ()
    assert s.duration_s == 20.0


def test_ints_are_accepted_for_floats_and_stored_as_floats():
    s = parse_scenario(minimal())
    assert type(s.uavs[0].heading_deg) is float
    assert type(s.reference.radius_m) is float
    assert all(type(v) is float for v in s.uavs[0].position_m)


def test_everything_is_tuples_and_the_scenario_is_hashable_and_frozen():
    s = parse_scenario(rich())
    assert isinstance(s.uavs, tuple)
    assert isinstance(s.communication.links[0], tuple)
    assert isinstance(s.formation.offsets_m, tuple)
    assert hash(s) == hash(parse_scenario(rich()))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.name = "other"  # type: ignore[misc]


def test_rich_scenario_values():
    s = parse_scenario(rich())
    assert isinstance(s.reference, LineReferenceConfig)
    assert s.solver.algorithm == "pso"
    assert s.solver.population == 20
    assert s.solver.params == registry.params_type("pso")(inertia=0.6)
    assert [name for name, _ in s.solver.tables] == ["gwo", "pso"]
    assert s.trigger.parsed_rule is not None
    assert s.trigger.parsed_rule.labels == {"E1", "E2", "E4", "E5", "E6", "E7"}
    assert s.no_fly_zones[1].safe_radius_m == 3000.0
    assert [p.name for p in s.phases] == ["cruise", "zone 1"]


def test_single_uav_is_refused():
    # Issue 16: a single UAV passed validation and then failed after building the run; there
    # is no formation to keep, so the loader refuses it (validate and run give this message).
    data = minimal()
    data["uav"] = data["uav"][:1]
    data["communication"]["links"] = []
    data["formation"]["offsets_m"] = {"uav1": [0, 0]}
    with pytest.raises(ScenarioError, match="at least two"):
        parse_scenario(data)


def test_max_interval_defaults_to_the_horizon():
    data = minimal()
    data["mpc"] = {"horizon": 15}
    assert parse_scenario(data).trigger.max_interval_steps == 15


def test_offsets_are_recentred_with_a_note():
    data = minimal()
    data["formation"]["offsets_m"] = {"uav1": [30, 1000], "uav2": [30, 0], "uav3": [30, -700]}
    s = parse_scenario(data)
    assert s.formation.offset("uav1") == (0.0, 900.0)
    assert s.formation.offset("uav3") == (0.0, -800.0)
    assert s.formation.mean_offset() == (0.0, 0.0)
    assert len(s.notes) == 1
    assert s.notes[0].startswith("formation.offsets_m: offsets re-centred")
    assert "(30, 100)" in s.notes[0]


def test_centred_offsets_give_no_note():
    assert parse_scenario(minimal()).notes == ()


def test_disabled_trigger_may_keep_a_valid_rule():
    data = minimal()
    data["trigger"] = {"enabled": False, "rule": "E2 | E7"}
    assert str(parse_scenario(data).trigger.parsed_rule) == "E2 | E7"


def test_reference_kinds_registry():
    assert REFERENCE_KINDS == {
        "circle": CircleReferenceConfig,
        "line": LineReferenceConfig,
        "waypoints": WaypointsReferenceConfig,
    }


def test_with_seed_and_replace_revalidate():
    s = parse_scenario(minimal())
    assert with_seed(s, 5).simulation.seed == 5
    assert with_seed(s, 5).uavs == s.uavs
    with pytest.raises(ScenarioError, match=r"simulation\.seed"):
        with_seed(s, -1)
    with pytest.raises(ScenarioError, match=r"simulation\.dt_s"):
        dataclasses.replace(s.simulation, dt_s=0)
    with pytest.raises(ScenarioError, match=r"trigger\.max_interval_steps"):
        dataclasses.replace(s, mpc=dataclasses.replace(s.mpc, horizon=5))


def test_replacing_the_algorithm_resolves_its_params():
    s = parse_scenario(rich())
    cgwo = dataclasses.replace(s.solver, algorithm="cgwo")
    assert cgwo.params == registry.params_type("cgwo")()
    # The PSO sub-table is kept, so switching back restores it.
    assert dataclasses.replace(cgwo, algorithm="pso").params == s.solver.params


def test_config_classes_report_their_table_when_built_directly():
    with pytest.raises(ScenarioError) as info:
        UAVConfig(name="a", position_m=(0, 0), heading_deg=0, speed_mps=-1)
    assert info.value.field == "uav.speed_mps"


def test_uav_order_changes_only_the_uav_tuple():
    data = rich()
    data["formation"]["offsets_m"]["uav1"] = [12.5, 1000]  # forces a re-centring note
    reference = parse_scenario(data)
    for order in itertools.permutations(range(3)):
        shuffled = copy.deepcopy(data)
        shuffled["uav"] = [data["uav"][i] for i in order]
        s = parse_scenario(shuffled)
        assert s.uavs == tuple(reference.uavs[i] for i in order)
        assert dataclasses.replace(s, uavs=reference.uavs) == reference


# --- validation --------------------------------------------------------------------------------


def _set(path: str, value):
    """An edit that sets ``path`` (dots; ``uav.1`` indexes a list) to ``value``."""

    def edit(data):
        *parents, last = path.split(".")
        node = data
        for part in parents:
            node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value

    return edit


def _drop(path: str):
    def edit(data):
        *parents, last = path.split(".")
        node = data
        for part in parents:
            node = node[part]
        del node[last]

    return edit


NAN = math.nan
INF = math.inf

CASES = [
    # unknown keys
    ("unknown top key", _set("colour", "red"), "colour", "a key of the top level"),
    ("unknown key", _set("simulation.dt", 0.5), "simulation.dt", "did you mean 'dt_s'?"),
    ("unknown uav key", _set("uav.1.speed", 3), "uav[1].speed", "a key of [uav[1]]"),
    ("key of other kind", _set("reference.heading_deg", 3), "reference.heading_deg", "center_m"),
    ("unknown trigger key", _set("trigger.rules", "E7"), "trigger.rules", "did you mean 'rule'?"),
    # missing keys
    ("missing name", _drop("name"), "name", "(required)"),
    ("missing steps", _drop("simulation.steps"), "simulation.steps", "an integer >= 1 (required)"),
    ("missing simulation", _drop("simulation"), "simulation", "a table [simulation] (required)"),
    ("missing uav", _drop("uav"), "uav", "an array of tables [[uav]] (required)"),
    ("no uav", _set("uav", []), "uav", "at least one [[uav]] entry"),
    ("missing links", _drop("communication.links"), "communication.links", "(required)"),
    ("missing reference", _drop("reference"), "reference", "(required)"),
    ("missing kind", _drop("reference.kind"), "reference.kind",
     "one of circle, line, waypoints (required)"),
    ("missing radius", _drop("reference.radius_m"), "reference.radius_m", "(required)"),
    ("missing formation", _drop("formation"), "formation", "(required)"),
    ("missing offsets", _drop("formation.offsets_m"), "formation.offsets_m", "(required)"),
    # wrong types
    ("bool is no int", _set("simulation.steps", True), "simulation.steps", "an integer"),
    ("float is no int", _set("simulation.steps", 10.0), "simulation.steps", "an integer"),
    ("bool is no float", _set("simulation.dt_s", True), "simulation.dt_s", "a finite number"),
    ("str is no float", _set("simulation.dt_s", "0.5"), "simulation.dt_s", "a finite number"),
    ("table expected", _set("simulation", 3), "simulation", "a table [simulation]"),
    ("array of tables", _set("uav", {"name": "a"}), "uav", "an array of tables [[uav]]"),
    ("bool expected", _set("reference.clockwise", 1), "reference.clockwise", "true or false"),
    ("warm start", _set("solver.warm_start", "yes"), "solver.warm_start", "true or false"),
    ("rule not str", _set("trigger.rule", 7), "trigger.rule", "a string"),
    ("description", _set("description", 3), "description", "a string"),
    ("notes not list", _set("notes", "x"), "notes", "a list of strings"),
    ("note not str", _set("notes", [1]), "notes[0]", "a string"),
    ("integrator", _set("mpc.integrator", "rk45"), "mpc.integrator", "one of euler, rk4"),
    # non-finite numbers
    ("nan dt", _set("simulation.dt_s", NAN), "simulation.dt_s", "a finite number > 0"),
    ("inf position", _set("uav.0.position_m", [INF, 0]), "uav[0].position_m", "finite"),
    ("nan heading", _set("uav.2.heading_deg", NAN), "uav[2].heading_deg", "a finite number"),
    ("nan weight", _set("cost.distance", NAN), "cost.distance", "a finite number >= 0"),
    ("inf limit", _set("limits.speed_mps", [80, INF]), "limits.speed_mps", "finite"),
    ("nan start", _set("reference.start_angle_deg", NAN), "reference.start_angle_deg", "finite"),
    # non-positive counts and periods
    ("dt zero", _set("simulation.dt_s", 0), "simulation.dt_s", "> 0"),
    ("dt negative", _set("simulation.dt_s", -0.5), "simulation.dt_s", "> 0"),
    ("steps zero", _set("simulation.steps", 0), "simulation.steps", ">= 1"),
    ("horizon zero", _set("mpc.horizon", 0), "mpc.horizon", ">= 1"),
    ("block zero", _set("mpc.block_steps", 0), "mpc.block_steps", ">= 1"),
    ("separation negative", _set("safety.min_separation_m", -1.0), "safety.min_separation_m",
     ">= 0"),
    ("slot negative", _set("cost.slot", -0.5), "cost.slot", ">= 0"),
    ("seed negative", _set("simulation.seed", -1), "simulation.seed", ">= 0"),
    # limits
    ("inverted speed", _set("limits.speed_mps", [200, 80]), "limits.speed_mps", "min < max"),
    ("degenerate", _set("limits.speed_mps", [100, 100]), "limits.speed_mps", "min < max"),
    ("negative speed", _set("limits.speed_mps", [-1, 100]), "limits.speed_mps", "0 <= min"),
    ("inverted accel", _set("limits.accel_mps2", [5, -5]), "limits.accel_mps2", "min < 0 < max"),
    ("accel no zero", _set("limits.accel_mps2", [1, 5]), "limits.accel_mps2", "min < 0 < max"),
    ("yaw", _set("limits.yaw_rate_radps", [0.1, 0.1]), "limits.yaw_rate_radps", "min < 0 < max"),
    # pairs
    ("triple", _set("uav.0.position_m", [1, 2, 3]), "uav[0].position_m", "a pair of finite"),
    ("single", _set("uav.0.position_m", [1]), "uav[0].position_m", "a pair"),
    ("string pair", _set("uav.0.position_m", "1,2"), "uav[0].position_m", "a pair"),
    ("bool in pair", _set("uav.0.position_m", [True, 2]), "uav[0].position_m", "a pair"),
    ("text in pair", _set("reference.center_m", [0, "a"]), "reference.center_m", "a pair"),
    # names
    ("duplicate uav", _set("uav.2.name", "uav1"), "uav[2].name", "uav[0] has it"),
    ("empty name", _set("uav.1.name", ""), "uav[1].name", "non-empty printable"),
    ("blank name", _set("uav.1.name", "  "), "uav[1].name", "non-empty printable"),
    ("long name", _set("uav.1.name", "u" * 65), "uav[1].name", "at most 64 characters"),
    ("control char", _set("uav.1.name", "uav\n2"), "uav[1].name", "printable"),
    ("name not str", _set("uav.1.name", 2), "uav[1].name", "printable string"),
    ("scenario name", _set("name", 3), "name", "non-empty printable string"),
    ("empty scenario name", _set("name", ""), "name", "non-empty"),
    # links
    (
        "unknown link",
        _set("communication.links.1", ["uav2", "uav9"]),
        "communication.links[1]",
        "names of [[uav]] entries (uav1, uav2, uav3)",
    ),
    (
        "self link",
        _set("communication.links.1", ["uav2", "uav2"]),
        "communication.links[1]",
        "no self-links",
    ),
    (
        "duplicate link",
        _set("communication.links", [["uav1", "uav2"], ["uav2", "uav1"]]),
        "communication.links[1]",
        "links[0] joins them too",
    ),
    (
        "link triple",
        _set("communication.links.0", ["uav1", "uav2", "uav3"]),
        "communication.links[0]",
        "a pair of UAV names",
    ),
    (
        "links not list",
        _set("communication.links", "uav1-uav2"),
        "communication.links",
        "a list of [name, name] pairs",
    ),
    (
        "disconnected",
        _set("communication.links", [["uav1", "uav2"]]),
        "communication.links",
        "split into 2 groups: {uav1, uav2} | {uav3}",
    ),
    (
        "relay delay",
        _set("communication.relay_delay_steps", -1),
        "communication.relay_delay_steps",
        ">= 0",
    ),
    # formation
    (
        "missing offset",
        _drop("formation.offsets_m.uav3"),
        "formation.offsets_m",
        "an offset for every UAV; missing uav3",
    ),
    (
        "unknown offset",
        _set("formation.offsets_m.uav4", [0, 5]),
        "formation.offsets_m.uav4",
        "the name of a [[uav]] entry",
    ),
    ("bad offset", _set("formation.offsets_m.uav2", [0]), "formation.offsets_m.uav2", "a pair"),
    ("offsets list", _set("formation.offsets_m", [[0, 0]]), "formation.offsets_m", "a table"),
    ("band", _set("formation.distance_band_m", -1), "formation.distance_band_m", ">= 0"),
    ("angle band", _set("formation.angle_band_deg", 180), "formation.angle_band_deg", "< 180"),
    # reference
    ("unknown kind", _set("reference.kind", "spiral"), "reference.kind", "one of circle, line"),
    ("radius zero", _set("reference.radius_m", 0), "reference.radius_m", "> 0"),
    ("speed zero", _set("reference.speed_mps", 0), "reference.speed_mps", "> 0"),
    (
        "too fast",
        _set("reference.speed_mps", 250),
        "reference.speed_mps",
        "inside limits.speed_mps [80.0, 200.0]",
    ),
    # cost
    ("negative weight", _set("cost.terminal", -1), "cost.terminal", ">= 0"),
    ("zero scale", _set("cost.angle_scale_rad", 0), "cost.angle_scale_rad", ">= 1e-06"),
    # no-fly zones
    (
        "zone radius",
        _set("no_fly_zone", [{"center_m": [0, 0], "radius_m": 0}]),
        "no_fly_zone[0].radius_m",
        "> 0",
    ),
    (
        "safe factor",
        _set("no_fly_zone", [{"center_m": [9e3, 0], "radius_m": 5, "safe_factor": 1}]),
        "no_fly_zone[0].safe_factor",
        "> 1",
    ),
    (
        "zone key",
        _set("no_fly_zone", [{"center_m": [9e3, 0], "radius_m": 5, "radius": 1}]),
        "no_fly_zone[0].radius",
        "a key of [no_fly_zone[0]]",
    ),
    (
        "zone no radius",
        _set("no_fly_zone", [{"center_m": [0, 0]}]),
        "no_fly_zone[0].radius_m",
        "(required)",
    ),
    (
        "inside zone",
        _set("no_fly_zone", [{"center_m": [-500, 6100], "radius_m": 100}]),
        "uav[1].position_m",
        "a start outside no_fly_zone[0]",
    ),
    (
        "on zone edge",
        _set("no_fly_zone", [{"center_m": [-500, 6100], "radius_m": 100.0}]),
        "uav[1].position_m",
        "radius 100 m",
    ),
    # solver
    ("algorithm", _set("solver.algorithm", "sa"), "solver.algorithm", "one of cgwo, de, gwo"),
    (
        "unregistered table",
        _set("solver.sa", {"t": 1}),
        "solver.sa",
        "a sub-table of a registered algorithm",
    ),
    ("unknown solver key", _set("solver.wolves", 3), "solver.wolves", "a key of [solver]"),
    (
        "params key",
        _set("solver.pso.speed", 1),
        "solver.pso.speed",
        "a key of [solver.pso]: inertia, cognitive, social, velocity_clamp",
    ),
    ("cgwo key", _set("solver.cgwo.chaos", 1), "solver.cgwo.chaos", "chaotic_map"),
    ("gwo key", _set("solver.gwo.a", 1), "solver.gwo.a", "gwo has no parameters"),
    ("params value", _set("solver.pso.inertia", -1), "solver.pso.inertia", ">"),
    ("params table", _set("solver.pso", 3), "solver.pso", "a table [solver.pso]"),
    ("population", _set("solver.population", 3), "solver.population", ">= 4"),
    ("iterations", _set("solver.iterations", 0), "solver.iterations", ">= 1"),
    # initial state
    (
        "speed outside",
        _set("uav.1.speed_mps", 250.0),
        "uav[1].speed_mps",
        "got 250.0, expected a value inside limits.speed_mps [80.0, 200.0]",
    ),
    ("speed below", _set("uav.0.speed_mps", 79.9), "uav[0].speed_mps", "inside limits.speed_mps"),
    # trigger
    ("enabled no rule", _set("trigger", {"enabled": True}), "trigger.rule", "empty rule"),
    (
        "bad rule",
        _set("trigger", {"enabled": True, "rule": "E2 | E9"}),
        "trigger.rule",
        "unknown condition 'E9' at column 6",
    ),
    ("bad disabled rule", _set("trigger.rule", "E2 |"), "trigger.rule", "expected a condition"),
    ("enabled type", _set("trigger.enabled", "yes"), "trigger.enabled", "true or false"),
    ("tracking", _set("trigger.tracking_m", -1), "trigger.tracking_m", ">= 0"),
    ("state", _set("trigger.neighbour_state_m", -1), "trigger.neighbour_state_m", ">= 0"),
    ("distance", _set("trigger.distance_m", -0.1), "trigger.distance_m", ">= 0"),
    ("angle", _set("trigger.angle_rad", -1), "trigger.angle_rad", ">= 0"),
    ("cost change", _set("trigger.cost_change", -1), "trigger.cost_change", ">= 0"),
    ("interval zero", _set("trigger.max_interval_steps", 0), "trigger.max_interval_steps", ">= 1"),
    (
        "interval long",
        _set("trigger.max_interval_steps", 41),
        "trigger.max_interval_steps",
        "at most mpc.horizon (40)",
    ),
    ("predict negative", _set("trigger.predict_steps", -1), "trigger.predict_steps", ">= 0"),
    (
        "predict long",
        _set("trigger.predict_steps", 41),
        "trigger.predict_steps",
        "at most mpc.horizon (40)",
    ),
    # phases
    (
        "phase order",
        _set("phase", [{"name": "a", "start_s": 10}, {"name": "b", "start_s": 5}]),
        "phase[1].start_s",
        "after phase[0].start_s (10 s)",
    ),
    (
        "phase equal",
        _set("phase", [{"name": "a", "start_s": 10}, {"name": "b", "start_s": 10}]),
        "phase[1].start_s",
        "after phase[0].start_s",
    ),
    ("phase negative", _set("phase", [{"name": "a", "start_s": -1}]), "phase[0].start_s", ">= 0"),
    (
        "phase names",
        _set("phase", [{"name": "a", "start_s": 0}, {"name": "a", "start_s": 5}]),
        "phase[1].name",
        "phase[0] has it",
    ),
    ("phase missing", _set("phase", [{"name": "a"}]), "phase[0].start_s", "(required)"),
]


@pytest.mark.parametrize(
    ("edit", "field", "fragment"), [case[1:] for case in CASES], ids=[case[0] for case in CASES]
)
def test_invalid_scenarios_name_field_and_expectation(edit, field, fragment):
    fails(edited(edit), field, fragment)


def test_missing_uav_entry_key():
    data = minimal()
    del data["uav"][2]["speed_mps"]
    fails(data, "uav[2].speed_mps", "a finite number >= 0 (required)")


def test_rule_errors_keep_the_caret_display():
    data = minimal()
    data["trigger"] = {"enabled": True, "rule": "E2 | E9"}
    error = fails(data, "trigger.rule", "E9")
    assert isinstance(error, RuleError)
    assert str(error).splitlines()[1:] == ["  E2 | E9", "       ^"]


def test_top_level_must_be_a_table():
    with pytest.raises(ScenarioError) as info:
        parse_scenario([1, 2])  # type: ignore[arg-type]
    assert info.value.field == "scenario"


def test_long_unknown_key_lists_are_shortened():
    from swarmpc.config.load import _TOP_KEYS

    error = fails(edited(_set("colour", "red")), "colour", "a key of the top level")

    assert f"... ({len(_TOP_KEYS) - 10} more)" in str(error)


def test_errors_carry_the_source_as_a_note():
    with pytest.raises(ScenarioError) as info:
        parse_scenario(edited(_set("simulation.dt_s", 0)), source="example.toml")
    assert "in scenario example.toml" in info.value.__notes__


def test_direct_construction_checks_types():
    s = parse_scenario(minimal())
    with pytest.raises(ScenarioError, match="uavs"):
        dataclasses.replace(s, uavs=("uav1",))
    with pytest.raises(ScenarioError, match="a TriggerConfig"):
        dataclasses.replace(s, trigger=None)
    with pytest.raises(ScenarioError, match=r"trigger\.rule"):
        TriggerConfig(enabled=True, rule="", max_interval_steps=3)


# --- overrides ---------------------------------------------------------------------------------


def test_overrides_set_values_of_every_type():
    data = apply_overrides(
        minimal(),
        [
            "solver.algorithm=pso",
            "simulation.seed=3",
            "limits.speed_mps=[80,210]",
            "trigger.enabled=true",
            "trigger.rule=E2 | E7",
            "mpc.horizon=12",
            "uav.uav2.speed_mps=205.5",
            'description="quoted text"',
        ],
    )
    s = parse_scenario(data)
    assert s.solver.algorithm == "pso"
    assert s.solver.params == registry.params_type("pso")()
    assert s.simulation.seed == 3
    assert s.limits.speed_mps == (80.0, 210.0)
    assert s.trigger.enabled is True
    assert s.trigger.rule == "E2 | E7"
    assert s.mpc.horizon == 12
    assert s.trigger.max_interval_steps == 12
    assert s.uavs[1].speed_mps == 205.5
    assert s.description == "quoted text"


def test_overrides_create_tables_and_address_entries():
    data = minimal()
    data["no_fly_zone"] = [{"center_m": [9000, 0], "radius_m": 1000}]
    data["formation"]["offsets_m"] = {"uav 1": [0, 1000], "uav2": [0, 0], "uav3": [0, -1000]}
    data["uav"][0]["name"] = "uav 1"
    data["communication"]["links"][0][0] = "uav 1"
    result = apply_overrides(
        data,
        [
            "solver.pso.inertia=0.5",
            "no_fly_zone.0.radius_m=1200",
            'formation.offsets_m."uav 1"=[0, 900]',
            'uav."uav 1".heading_deg=-2',
        ],
    )
    assert result["solver"] == {"pso": {"inertia": 0.5}}
    assert result["no_fly_zone"][0]["radius_m"] == 1200
    assert result["formation"]["offsets_m"]["uav 1"] == [0, 900]
    assert result["uav"][0]["heading_deg"] == -2
    assert data["no_fly_zone"][0]["radius_m"] == 1000  # the input is not modified


@pytest.mark.parametrize(
    ("override", "fragment"),
    [
        ("simulation.seed", "KEY=VALUE"),
        ("=3", "KEY=VALUE"),
        ("a..b=1", "KEY=VALUE"),
        ("uav.uav9.speed_mps=1", "a name (uav1, uav2, uav3) or an index < 3"),
        ("uav.speed_mps=1", "uav.<entry>"),
        ("simulation.steps.x=1", "simulation.steps is a value"),
    ],
)
def test_bad_overrides(override, fragment):
    with pytest.raises(ScenarioError) as info:
        apply_overrides(minimal(), [override])
    assert info.value.field == "--set"
    assert fragment in str(info.value)
    assert len(str(info.value).splitlines()) <= 3


def test_override_values_are_then_validated():
    fails(apply_overrides(minimal(), ["simulation.steps=many"]), "simulation.steps", "an integer")


# --- files and the round trip ------------------------------------------------------------------


def test_round_trip_minimal_and_rich():
    for data in (minimal(), rich()):
        s = parse_scenario(data)
        text = dump_scenario(s)
        assert parse_scenario(tomllib.loads(text)) == s
        assert dump_scenario(parse_scenario(tomllib.loads(text))) == text


def test_dump_is_fully_resolved():
    data = tomllib.loads(dump_scenario(parse_scenario(minimal())))
    assert data["simulation"] == {"dt_s": 0.5, "steps": 40, "seed": 0}
    assert data["trigger"]["max_interval_steps"] == 40  # = the default mpc.horizon
    # The margin is resolved from the limits: 2 R(2) = 2 dt (dt Δa + v_max dt Δω) = 25 m.
    # sense_range_m: 2 v_max H dt = 2 x 200 x 40 x 0.5 s.
    assert data["safety"] == {"min_separation_m": 100.0, "margin_m": 25.0,
                              "sense_range_m": 8000.0, "collision_m": 30.0,
                              "repair_solves": 2, "descent_iterations": 40}  # fmt: skip
    assert data["mpc"]["block_steps"] == 4
    assert data["solver"]["algorithm"] == "cgwo"
    assert set(data["solver"]["cgwo"]) == {
        f.name for f in dataclasses.fields(registry.params_type("cgwo"))
    }
    assert data["cost"]["terminal"] == 5.0
    assert data["notes"] == []


def test_round_trip_keeps_recentring_note_once():
    data = minimal()
    data["formation"]["offsets_m"]["uav1"] = [100, 1000]
    s = parse_scenario(data)
    again = parse_scenario(tomllib.loads(dump_scenario(s)))
    assert again == s
    assert len(again.notes) == 1


def test_scenario_to_dict_parses_back():
    s = parse_scenario(rich())
    assert parse_scenario(scenario_to_dict(s)) == s


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-1e6, 1e6),
    heading=st.floats(-720, 720),
    speed=st.floats(80, 200),
    seed=st.integers(0, 2**63 - 1),
    along=st.floats(-1e4, 1e4),
)
def test_round_trip_property(x, heading, speed, seed, along):
    data = minimal()
    data["uav"][0].update(position_m=[x, 7300], heading_deg=heading, speed_mps=speed)
    data["simulation"]["seed"] = seed
    data["formation"]["offsets_m"]["uav2"] = [along, 0]
    s = parse_scenario(data)
    assert parse_scenario(tomllib.loads(dump_scenario(s))) == s


def test_load_scenario_with_overrides(tmp_path):
    path = tmp_path / "scenario.toml"
    path.write_text(dump_scenario(parse_scenario(rich())), encoding="utf-8")
    assert load_scenario(path) == parse_scenario(rich())
    s = load_scenario(path, ["simulation.seed=11", "solver.algorithm=cgwo"])
    assert s.simulation.seed == 11
    assert s.solver.algorithm == "cgwo"


def test_load_missing_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "nope.toml")
    assert info.value.field == "scenario"
    assert "nope.toml" in str(info.value)
    assert "an existing TOML file" in str(info.value)


def test_load_directory(tmp_path):
    with pytest.raises(ScenarioError, match="a readable file"):
        load_scenario(tmp_path)


def test_load_not_utf8(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes(b'name = "ok"\ndescription = "caf\xe9"\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == f"{path}:2"
    assert "UTF-8" in str(info.value)


def test_toml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\n[simulation]\nsteps 40\n', encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    error = info.value
    assert error.field == f"{path}:3"
    assert "line 3" in str(error)
    assert "'steps 40'" in str(error)
    assert len(str(error).splitlines()) <= 3


def test_toml_error_at_end_of_document(tmp_path):
    path = tmp_path / "open.toml"
    path.write_text('name = "x"\nlinks = [\n', encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field.startswith(str(path) + ":")


def test_file_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(dump_scenario(parse_scenario(minimal())).replace("dt_s = 0.5", "dt_s = -1"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "simulation.dt_s"
    assert f"in scenario {path}" in info.value.__notes__


# --- [metrics] ---------------------------------------------------------------------------------


def test_metrics_table_defaults_to_the_papers_convergence_tolerance():
    assert parse_scenario(minimal()).metrics.convergence_m == 6.0
    scenario = parse_scenario(edited(_set("metrics.convergence_m", 2.5)))
    assert scenario.metrics.convergence_m == 2.5
    assert parse_scenario(tomllib.loads(dump_scenario(scenario))) == scenario


@pytest.mark.parametrize("value", [0, -1.0, "six", math.inf])
def test_metrics_convergence_must_be_a_positive_number(value):
    fails(edited(_set("metrics.convergence_m", value)), "metrics.convergence_m", "> 0")


def test_metrics_unknown_key_is_an_error():
    fails(edited(_set("metrics.converge_m", 3.0)), "metrics.converge_m", "convergence_m")


def test_convergence_does_not_follow_the_trigger_threshold():
    from swarmpc.io.write import run_summary
    from swarmpc.sim.loop import simulate

    base = edited(_set("simulation.steps", 6))
    moved = copy.deepcopy(base)
    moved["trigger"] = {"tracking_m": 1000.0}
    wide = copy.deepcopy(base)
    wide["metrics"] = {"convergence_m": 1.0e5}
    summaries = [run_summary(simulate(parse_scenario(d))).tracking for d in (base, moved, wide)]
    assert summaries[0].threshold_m == summaries[1].threshold_m == 6.0
    assert summaries[0].convergence_time_s == summaries[1].convergence_time_s
    assert summaries[2].threshold_m == 1.0e5 and summaries[2].convergence_time_s == 0.0
