"""docs/scenario.md documents every scenario field with its default, and nothing else.

The expected fields come from the schema itself (the config dataclasses, the loader's generated
keys and every registered algorithm's Params), so a field added, removed or given a new default
without its line in the docs fails here.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from swarmpc.config import schema
from swarmpc.config.expand import GENERATOR_KEYS
from swarmpc.config.load import _SOLVER_KEYS
from swarmpc.config.plant_tables import JSBSimConfig
from swarmpc.config.swarm import SWARM_KEYS
from swarmpc.optimizers import registry

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"

TABLES: dict[str, Any] = {
    "simulation": schema.SimulationConfig,
    "limits": schema.LimitsConfig,
    "uav": schema.UAVConfig,
    "communication": schema.CommunicationConfig,
    "reference.circle": schema.CircleReferenceConfig,
    "reference.line": schema.LineReferenceConfig,
    "reference.waypoints": schema.WaypointsReferenceConfig,
    "formation": schema.FormationConfig,
    "safety": schema.SafetyConfig,
    "cost": schema.CostConfig,
    "no_fly_zone": schema.NoFlyZoneConfig,
    "mpc": schema.MPCConfig,
    "trigger": schema.TriggerConfig,
    "phase": schema.PhaseConfig,
    "metrics": schema.MetricsConfig,
    "network": schema.NetworkConfig,
    "network.crash": schema.CrashConfig,
    "plant": schema.PlantConfig,
    "plant.jsbsim": JSBSimConfig,
    "disturbance": schema.DisturbanceConfig,
    "sensing": schema.SensingConfig,
}
# Fields whose default the schema states as None: the text the docs give instead.
NONE_DEFAULTS = {
    ("network", "stale_steps"): "`mpc.horizon`",
    ("network.crash", "restart_s"): "none (no restart)",
    ("safety", "margin_m"): "2 R(2) of the limits",
    ("safety", "sense_range_m"): "2 × top speed × `mpc.horizon` × `dt_s`",
    ("reference.waypoints", "turn_radius_m"): "v / (k·ω_max) with k = 0.5",
    ("uav", "limits"): "none (the scenario's `[limits]`)",
    ("phase", "formation"): "none (the formation goes on)",
    ("no_fly_zone", "center_m"): "required for a circle",
    ("no_fly_zone", "radius_m"): "required for a circle",
    ("no_fly_zone", "polygon_m"): "none (a circle)",
}
# Fields documented as a table of their own (``[[network.crash]]``), not as a row.
SUBTABLES = {("network", "crash"), ("plant", "jsbsim")}
# Defaults the loader fills in from another field, not the dataclass.
LOADER_DEFAULTS = {("trigger", "max_interval_steps"): "= mpc.horizon"}


def _toml(value: Any) -> str:
    """``value`` as TOML on one line (tomli_w puts arrays on several)."""
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return tomli_w.dumps({"v": value}).strip().removeprefix("v = ")


def expected_fields() -> dict[tuple[str, str], str]:
    """(table, field) -> the text its default cell must contain."""
    out: dict[tuple[str, str], str] = {}

    def add(table: str, cls: Any, only: tuple[str, ...] | None = None) -> None:
        for f in dataclasses.fields(cls):
            if not f.init or (only is not None and f.name not in only):
                continue
            if (table, f.name) in SUBTABLES:
                continue
            if f.default is None:
                out[table, f.name] = NONE_DEFAULTS[table, f.name]
            elif f.default is not dataclasses.MISSING:
                out[table, f.name] = f"`{_toml(f.default)}`"
            elif f.default_factory is not dataclasses.MISSING:
                out[table, f.name] = f"`{_toml(f.default_factory())}`"
            else:
                out[table, f.name] = LOADER_DEFAULTS.get((table, f.name), "required")

    add("", schema.Scenario, ("name", "description", "notes"))
    for table, cls in TABLES.items():
        add(table, cls)
    for table, keys in GENERATOR_KEYS.items():
        for key, (_, default, _) in keys.items():
            out[table, key] = "`" + default + "`" if default[0].isdigit() else default.split()[0]
    for key, (_, default, _) in SWARM_KEYS.items():
        out["swarm", key] = default
    out["reference", "kind"] = "required"
    add("solver", schema.SolverConfig, _SOLVER_KEYS)
    for name in registry.available():
        add(f"solver.{name}", registry.params_type(name))
    return out


def _section(heading: str, current: str) -> str:
    text = heading.lstrip("#").strip()
    if text == "Top level":
        return ""
    kind = re.fullmatch(r'`kind = "(\w+)"`', text)
    if kind:
        return f"reference.{kind.group(1)}"
    table = re.match(r"`\[\[?([\w.]+)\]\]?`", text)
    return table.group(1) if table else current


def documented_fields() -> dict[tuple[str, str], str]:
    """(table, field) -> its default cell, from every field table of the doc."""
    out: dict[tuple[str, str], str] = {}
    table = "(none)"
    for line in DOC.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            table = _section(line, "(outside a table section)")
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) == 4 and re.fullmatch(r"`\w+`", cells[0]):
            key = (table, cells[0].strip("`"))
            assert key not in out, f"{key} documented twice"
            out[key] = cells[2]
    return out


def test_every_schema_field_is_documented_and_nothing_else():
    expected, documented = expected_fields(), documented_fields()
    missing = sorted(set(expected) - set(documented))
    unknown = sorted(set(documented) - set(expected))
    assert not missing, f"fields missing from docs/scenario.md: {missing}"
    assert not unknown, f"docs/scenario.md documents unknown fields: {unknown}"


@pytest.mark.parametrize(("key", "default"), sorted(expected_fields().items()))
def test_each_documented_default_is_the_schema_default(key, default):
    cell = documented_fields()[key]
    assert default in cell, f"{key}: docs say {cell!r}, the schema's default is {default!r}"


def test_the_algorithm_row_names_every_registered_optimizer():
    text = DOC.read_text(encoding="utf-8")
    line = next(x for x in text.splitlines() if x.startswith("| `algorithm` |"))
    named = set(re.findall(r'`"([a-z0-9_-]+)"`', line.split("|")[4]))  # the meaning cell
    assert named == set(registry.available()), line


def test_the_doc_covers_frames_conditions_and_overrides_without_pointing_to_the_spec():
    text = DOC.read_text(encoding="utf-8")
    assert "SPEC" not in text
    assert "[along-track, left]" in text and "counter-clockwise" in text
    for label in ("E1", "E2", "E3", "E4", "E5", "E6", "E7"):
        assert f"| {label} |" in text
    assert "--set" in text
