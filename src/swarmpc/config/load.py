"""Scenario files: read, override, validate and write TOML scenarios (docs/scenario.md).

A :class:`Scenario` describes one whole run. :func:`load_scenario` reads a TOML file (with
optional ``--set KEY=VALUE`` overrides), :func:`parse_scenario` validates already-read data,
and :func:`dump_scenario` writes the fully resolved scenario (every default filled in) so that
``parse_scenario(tomllib.loads(dump_scenario(s))) == s``. The config classes live in
:mod:`swarmpc.config.schema` (import them from there), writing in :mod:`swarmpc.config.dump`
and the overrides in :mod:`swarmpc.config.overrides` (both re-exported here).

Units are in the field names: metres, seconds, m/s, and degrees where a name ends in ``_deg``.
Errors are :class:`~swarmpc.errors.ScenarioError` naming the dotted field (``uav[1].speed_mps``;
array indices are 0-based), the value and what was expected.
"""

from __future__ import annotations

import dataclasses
import os
import re
import stat
import tomllib
from collections.abc import Mapping, Sequence
from os import PathLike
from pathlib import Path
from typing import Any

from swarmpc.config.build_table import build as _build
from swarmpc.config.build_table import build_list as _build_list
from swarmpc.config.dump import _SOLVER_KEYS, dump_scenario, scenario_to_dict
from swarmpc.config.expand import GENERATOR_KEYS, expand_communication, expand_formation
from swarmpc.config.mission_read import read_phases, read_swarm, read_uav_limits
from swarmpc.config.overrides import apply_overrides
from swarmpc.config.plant_tables import JSBSimConfig
from swarmpc.config.schema import (
    MISSING,
    REFERENCE_KINDS,
    CommunicationConfig,
    CostConfig,
    CrashConfig,
    DisturbanceConfig,
    FormationConfig,
    LimitsConfig,
    MetricsConfig,
    MPCConfig,
    NetworkConfig,
    NoFlyZoneConfig,
    PlantConfig,
    ReferenceConfig,
    SafetyConfig,
    Scenario,
    SensingConfig,
    SimulationConfig,
    SolverConfig,
    TriggerConfig,
    UAVConfig,
    check_choice,
    check_keys,
    check_table,
    listing,
    registry,
    to_tuples,
)
from swarmpc.errors import ArgumentTypeError, ScenarioError, SwarmpcError

__all__ = [
    "Scenario",
    "apply_overrides",
    "dump_scenario",
    "load_scenario",
    "parse_scenario",
    "scenario_to_dict",
    "with_seed",
]


def with_seed(scenario: Scenario, seed: int) -> Scenario:
    """The same scenario with master seed ``seed``."""
    return dataclasses.replace(
        scenario, simulation=dataclasses.replace(scenario.simulation, seed=seed)
    )


# --- reading -----------------------------------------------------------------------------------

_TOP_KEYS = (
    "name", "description", "notes", "simulation", "limits", "uav", "communication", "reference",
    "formation", "cost", "no_fly_zone", "mpc", "solver", "trigger", "phase", "safety",
    "metrics", "network", "plant", "disturbance", "sensing", "swarm",
)  # fmt: skip


def _build_params(algorithm: str, raw: Any) -> object:
    """Validate ``[solver.<algorithm>]`` with that algorithm's Params dataclass."""
    where = f"solver.{algorithm}"
    table = check_table(raw, where)
    cls: Any = registry().params_type(algorithm)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    if names:
        check_keys(table, where, names)
    elif table:
        key = next(iter(table))
        raise ScenarioError(f"{where}.{key}", table[key], f"no keys: {algorithm} has no parameters")
    try:
        return cls(**{key: to_tuples(value) for key, value in table.items()})
    except ScenarioError as error:
        if error.field.startswith("solver."):
            raise
        name = error.field.removeprefix(algorithm + ".")
        raise ScenarioError(f"{where}.{name}", error.value, error.expected) from None
    except (TypeError, ValueError) as error:
        raise ScenarioError(where, dict(table), f"valid {algorithm} parameters ({error})") from None


def _build_solver(raw: Any) -> SolverConfig:
    table = check_table(raw, "solver")
    names = tuple(registry().available())
    tables: list[tuple[str, object]] = []
    for key, value in table.items():
        if key in _SOLVER_KEYS:
            continue
        if key in names:
            tables.append((key, _build_params(key, value)))
        elif isinstance(value, Mapping):
            expected = f"a sub-table of a registered algorithm ({listing(names)})"
            raise ScenarioError(f"solver.{key}", dict(value), expected)
        else:
            check_keys({key: value}, "solver", [*_SOLVER_KEYS, *names])
    return SolverConfig(**{k: table[k] for k in _SOLVER_KEYS if k in table}, tables=tuple(tables))


def _build_reference(raw: Any) -> ReferenceConfig:
    table = check_table(raw, "reference")
    kind = check_choice("reference.kind", table.get("kind", MISSING), tuple(REFERENCE_KINDS))
    cls = REFERENCE_KINDS[kind]
    rest = {key: value for key, value in table.items() if key != "kind"}
    result: ReferenceConfig = _build(cls, rest, "reference")
    return result


def _build_network(raw: Any) -> NetworkConfig:
    table = dict(check_table(raw, "network"))
    table["crash"] = _build_list(CrashConfig, table.get("crash", []), "network.crash")
    return _build(NetworkConfig, table, "network")


def _build_plant(raw: Any) -> PlantConfig:
    table = dict(check_table(raw, "plant"))
    table["jsbsim"] = _build(JSBSimConfig, table.get("jsbsim", {}), "plant.jsbsim")
    return _build(PlantConfig, table, "plant")


def _parse(data: Any) -> Scenario:
    top = check_table(data, "")
    check_keys(top, "", _TOP_KEYS)
    simulation = _build(SimulationConfig, top.get("simulation", MISSING), "simulation")
    limits = _build(LimitsConfig, top.get("limits", {}), "limits")
    reference = _build_reference(top.get("reference", MISSING))
    tables = (("formation", FormationConfig), ("communication", CommunicationConfig))
    for table_name, config in tables:
        raw = top.get(table_name)
        if isinstance(raw, Mapping):  # an unknown key (a typo) is named before a missing one
            fields = [f.name for f in dataclasses.fields(config) if f.init]
            check_keys(raw, table_name, [*fields, *GENERATOR_KEYS[table_name]])
    # [swarm] generates the [[uav]] entries (after the formation, for starts on the slots).
    swarm = read_swarm(top)
    swarm_note = None
    if swarm is None:
        uavs = _build_list(UAVConfig, read_uav_limits(top.get("uav", MISSING), top), "uav")
        if not uavs:
            raise ScenarioError("uav", [], "at least one [[uav]] entry")
        names = [u.name for u in uavs]
        formation_table, formation_note = expand_formation(top.get("formation", MISSING), names)
    else:
        names, make_uavs = swarm
        formation_table, formation_note = expand_formation(top.get("formation", MISSING), names)
        uav_raw, swarm_note = make_uavs(formation_table, reference, limits, top, simulation.seed)
        uavs = _build_list(UAVConfig, uav_raw, "uav")
    offsets = check_table(formation_table.get("offsets_m", MISSING), "formation.offsets_m")
    formation_table["offsets_m"] = tuple(offsets.items())
    communication, links_note = expand_communication(
        top.get("communication", MISSING), names, offsets
    )
    mpc = _build(MPCConfig, top.get("mpc", {}), "mpc")
    notes = top.get("notes", [])
    if not isinstance(notes, list | tuple):
        raise ScenarioError("notes", notes, "a list of strings")
    # A re-read resolved file already carries these notes; add each once.
    phases, phase_notes = read_phases(top.get("phase", []), names, formation_table)
    generated = (swarm_note, formation_note, links_note, *phase_notes)
    notes = [*notes, *(n for n in generated if n and n not in notes)]
    return Scenario(
        name=top.get("name", MISSING),
        description=top.get("description", ""),
        simulation=simulation,
        limits=limits,
        uavs=uavs,
        communication=_build(CommunicationConfig, communication, "communication"),
        reference=reference,
        formation=_build(FormationConfig, formation_table, "formation"),
        cost=_build(CostConfig, top.get("cost", {}), "cost"),
        safety=_build(SafetyConfig, top.get("safety", {}), "safety"),
        no_fly_zones=_build_list(NoFlyZoneConfig, top.get("no_fly_zone", []), "no_fly_zone"),
        mpc=mpc,
        solver=_build_solver(top.get("solver", {})),
        trigger=_build(
            TriggerConfig, top.get("trigger", {}), "trigger", {"max_interval_steps": mpc.horizon}
        ),
        phases=phases,
        network=_build_network(top.get("network", {})),
        plant=_build_plant(top.get("plant", {})),
        disturbance=_build(DisturbanceConfig, top.get("disturbance", {}), "disturbance"),
        sensing=_build(SensingConfig, top.get("sensing", {}), "sensing"),
        notes=tuple(notes),
        metrics=_build(MetricsConfig, top.get("metrics", {}), "metrics"),
    )


def parse_scenario(data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate scenario data (as read from TOML) and resolve it into a :class:`Scenario`.

    Parameters
    ----------
    data
        The scenario's tables and values, e.g. from :func:`tomllib.load`.
    source
        Where the data came from; attached to errors as an exception note.

    Returns
    -------
    Scenario
        The validated scenario, every default filled in.

    Raises
    ------
    ScenarioError
        For the first invalid field, named by its dotted path.
    """
    try:
        return _parse(data)
    except SwarmpcError as error:
        error.add_note(f"in scenario {source}")
        raise


MAX_SCENARIO_BYTES = 1_000_000
"""A scenario file larger than this is refused (a real one is a few kB)."""


def _read_bounded(path: Path) -> bytes:
    """The bytes of the regular file ``path``, at most :data:`MAX_SCENARIO_BYTES`.

    Opened without blocking, so a FIFO does not hang; ``/dev/zero`` and other non-regular
    files are refused before anything is read.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            kind = "a folder" if stat.S_ISDIR(os.fstat(fd).st_mode) else "not a regular file"
            raise ScenarioError("scenario", str(path), f"a readable file (it is {kind})")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as handle:
            raw = handle.read(MAX_SCENARIO_BYTES + 1)
    finally:
        os.close(fd)
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            "scenario", str(path), f"a TOML file of at most {MAX_SCENARIO_BYTES:,} bytes"
        )
    return raw


def _check_overrides(overrides: Any) -> tuple[str, ...]:
    if isinstance(overrides, str | bytes) or not isinstance(overrides, Sequence):
        raise ArgumentTypeError(
            "load_scenario", "overrides", overrides,
            'a sequence of "KEY=VALUE" strings (a list or tuple; a single override is '
            '["KEY=VALUE"], not a bare string)',
        )  # fmt: skip
    for k, item in enumerate(overrides):
        if not isinstance(item, str):
            raise ArgumentTypeError(
                "load_scenario", f"overrides[{k}]", item, 'a "KEY=VALUE" string'
            )
    return tuple(overrides)


def _from_mapping(data: Mapping[str, Any], overrides: Sequence[str]) -> Scenario:
    """A scenario built in code, validated exactly like a file: written as TOML and read back."""
    import tomli_w

    try:
        text = tomli_w.dumps(data)
    except RecursionError:
        raise ScenarioError("scenario", "(a mapping)", "tables nested less deeply") from None
    except (TypeError, ValueError) as error:
        raise ScenarioError(
            "scenario", "(a mapping)", f"tables and values TOML can hold ({error})"
        ) from None
    return parse_scenario(apply_overrides(tomllib.loads(text), overrides), source="<mapping>")


def load_scenario(
    path: str | PathLike[str] | Mapping[str, Any], overrides: Sequence[str] = ()
) -> Scenario:
    """Read, override and validate a scenario TOML file (or a scenario built in code).

    Parameters
    ----------
    path
        The ``.toml`` file, or the name of a shipped scenario (``"example1-circle-cgwo-v1"``,
        see ``swarmpc scenarios``), as the CLI accepts. An existing file wins over a name.
        A mapping (the tables of a scenario built in code) is validated exactly as a file
        with that content would be.
    overrides
        A sequence of ``KEY=VALUE`` strings applied before validation, see
        :func:`apply_overrides`.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        If the file is missing, not a regular file (a folder, a FIFO, a device), larger than
        :data:`MAX_SCENARIO_BYTES`, not UTF-8 or not TOML (naming the file and line), or
        invalid.
    ArgumentTypeError
        If ``path`` is not a path or a mapping, or ``overrides`` not a sequence of strings.
    """
    overrides = _check_overrides(overrides)
    if isinstance(path, Mapping):
        return _from_mapping(path, overrides)
    if not isinstance(path, str | PathLike):
        raise ArgumentTypeError(
            "load_scenario", "path", path,
            "a path (str or os.PathLike), a shipped scenario name or a mapping",
        )  # fmt: skip
    path = Path(path)
    if not path.exists() and len(path.parts) == 1:
        from swarmpc.config.catalog import shipped_scenarios

        path = shipped_scenarios().get(path.name.removesuffix(".toml"), path)
    try:
        raw = _read_bounded(path)
    except FileNotFoundError:
        raise ScenarioError("scenario", str(path), "an existing TOML file") from None
    except OSError as error:
        raise ScenarioError("scenario", str(path), f"a readable file ({error.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = raw[: error.start].count(b"\n") + 1
        snippet = raw.splitlines()[line - 1][:60]
        raise ScenarioError(f"{path}:{line}", snippet, "UTF-8 encoded text") from None
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(
            str(path), "(arrays or tables nested too deeply)", "TOML nested less deeply"
        ) from None
    except ValueError as error:  # TOMLDecodeError, or an integer of thousands of digits
        match = re.search(r"at line (\d+)", str(error))
        lines = text.splitlines() or [""]
        line = int(match.group(1)) if match else len(lines)
        shown = lines[min(line, len(lines)) - 1].strip()
        raise ScenarioError(f"{path}:{line}", shown, f"valid TOML ({error})") from None
    return parse_scenario(apply_overrides(data, overrides), source=str(path))
