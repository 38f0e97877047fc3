"""Scenario files: read, override, validate and write TOML scenarios (SPEC section 7).

A :class:`Scenario` describes one whole run. :func:`load_scenario` reads a TOML file (with
optional ``--set KEY=VALUE`` overrides), :func:`parse_scenario` validates already-read data,
and :func:`dump_scenario` writes the fully resolved scenario (every default filled in) so that
``parse_scenario(tomllib.loads(dump_scenario(s))) == s``. The config classes live in
:mod:`swarmpc.config.schema` and are re-exported here.

Units are in the field names: metres, seconds, m/s, and degrees where a name ends in ``_deg``.
Errors are :class:`~swarmpc.errors.ScenarioError` naming the dotted field (``uav[1].speed_mps``;
array indices are 0-based), the value and what was expected.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import re
import stat
import tomllib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from enum import Enum
from os import PathLike
from pathlib import Path
from typing import Any

import tomli_w

from swarmpc.config.expand import expand_communication, expand_formation
from swarmpc.config.schema import (
    INTEGRATORS,
    MISSING,
    REFERENCE_KINDS,
    CircleReferenceConfig,
    CommunicationConfig,
    CostConfig,
    CrashConfig,
    FormationConfig,
    LimitsConfig,
    LineReferenceConfig,
    MetricsConfig,
    MPCConfig,
    NetworkConfig,
    NoFlyZoneConfig,
    PhaseConfig,
    ReferenceConfig,
    SafetyConfig,
    Scenario,
    SimulationConfig,
    SolverConfig,
    TriggerConfig,
    UAVConfig,
    check_choice,
    check_keys,
    check_table,
    check_table_list,
    listing,
    registry,
    to_tuples,
)
from swarmpc.errors import ScenarioError, SwarmpcError

__all__ = [
    "INTEGRATORS",
    "REFERENCE_KINDS",
    "CircleReferenceConfig",
    "CommunicationConfig",
    "CostConfig",
    "FormationConfig",
    "LimitsConfig",
    "LineReferenceConfig",
    "MPCConfig",
    "MetricsConfig",
    "NetworkConfig",
    "NoFlyZoneConfig",
    "PhaseConfig",
    "ReferenceConfig",
    "SafetyConfig",
    "Scenario",
    "SimulationConfig",
    "SolverConfig",
    "TriggerConfig",
    "UAVConfig",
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
    "metrics", "network",
)  # fmt: skip
_SOLVER_KEYS = ("algorithm", "population", "iterations", "warm_start")


@contextmanager
def _located(generic: str, specific: str) -> Iterator[None]:
    """Re-label errors raised as ``generic.<field>`` (e.g. ``uav.name``) as ``specific.<field>``."""
    try:
        yield
    except ScenarioError as error:
        if error.field == generic or error.field.startswith(generic + "."):
            field_name = specific + error.field[len(generic) :]
            raise ScenarioError(field_name, error.value, error.expected) from None
        raise


def _build(cls: Any, raw: Any, where: str, defaults: Mapping[str, Any] | None = None) -> Any:
    """Check the keys of table ``raw`` against the fields of ``cls`` and construct it."""
    table = check_table(raw, where)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    check_keys(table, where, names)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name in table:
            kwargs[f.name] = table[f.name]
        elif defaults is not None and f.name in defaults:
            kwargs[f.name] = defaults[f.name]
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            kwargs[f.name] = MISSING
    return cls(**kwargs)


def _build_list(cls: Any, raw: Any, where: str) -> tuple[Any, ...]:
    items = []
    for k, entry in enumerate(check_table_list(raw, where)):
        with _located(where, f"{where}[{k}]"):
            items.append(_build(cls, entry, f"{where}[{k}]"))
    return tuple(items)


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


def _parse(data: Any) -> Scenario:
    top = check_table(data, "")
    check_keys(top, "", _TOP_KEYS)
    simulation = _build(SimulationConfig, top.get("simulation", MISSING), "simulation")
    uavs = _build_list(UAVConfig, top.get("uav", MISSING), "uav")
    if not uavs:
        raise ScenarioError("uav", [], "at least one [[uav]] entry")
    names = [u.name for u in uavs]
    formation_table, formation_note = expand_formation(top.get("formation", MISSING), names)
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
    notes = [*notes, *(n for n in (formation_note, links_note) if n and n not in notes)]
    return Scenario(
        name=top.get("name", MISSING),
        description=top.get("description", ""),
        simulation=simulation,
        limits=_build(LimitsConfig, top.get("limits", {}), "limits"),
        uavs=uavs,
        communication=_build(CommunicationConfig, communication, "communication"),
        reference=_build_reference(top.get("reference", MISSING)),
        formation=_build(FormationConfig, formation_table, "formation"),
        cost=_build(CostConfig, top.get("cost", {}), "cost"),
        safety=_build(SafetyConfig, top.get("safety", {}), "safety"),
        no_fly_zones=_build_list(NoFlyZoneConfig, top.get("no_fly_zone", []), "no_fly_zone"),
        mpc=mpc,
        solver=_build_solver(top.get("solver", {})),
        trigger=_build(
            TriggerConfig, top.get("trigger", {}), "trigger", {"max_interval_steps": mpc.horizon}
        ),
        phases=_build_list(PhaseConfig, top.get("phase", []), "phase"),
        network=_build_network(top.get("network", {})),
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


def load_scenario(path: str | PathLike[str], overrides: Sequence[str] = ()) -> Scenario:
    """Read, override and validate a scenario TOML file.

    Parameters
    ----------
    path
        The ``.toml`` file, or the name of a shipped scenario (``"example1-circle-cgwo-v1"``,
        see ``swarmpc scenarios``), as the CLI accepts. An existing file wins over a name.
    overrides
        ``KEY=VALUE`` strings applied before validation, see :func:`apply_overrides`.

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
    """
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
    except tomllib.TOMLDecodeError as error:
        match = re.search(r"at line (\d+)", str(error))
        lines = text.splitlines() or [""]
        line = int(match.group(1)) if match else len(lines)
        shown = lines[min(line, len(lines)) - 1].strip()
        raise ScenarioError(f"{path}:{line}", shown, f"valid TOML ({error})") from None
    return parse_scenario(apply_overrides(data, overrides), source=str(path))


# --- writing -----------------------------------------------------------------------------------


def _plain(value: Any) -> Any:
    """A TOML-ready copy of ``value``: dataclasses to tables, tuples to arrays."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, Enum):
        return _plain(value.value)
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) to TOML")


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The fully resolved scenario as TOML-ready data that :func:`parse_scenario` reads back."""
    s = scenario
    data: dict[str, Any] = {"name": s.name, "description": s.description, "notes": list(s.notes)}
    data["simulation"] = _plain(s.simulation)
    data["limits"] = _plain(s.limits)
    data["uav"] = _plain(s.uavs)
    data["communication"] = _plain(s.communication)
    data["reference"] = {"kind": s.reference.kind, **_plain(s.reference)}
    data["formation"] = _plain(s.formation)
    data["formation"]["offsets_m"] = {name: list(o) for name, o in s.formation.offsets_m}
    data["cost"] = _plain(s.cost)
    data["safety"] = _plain(s.safety)
    if s.no_fly_zones:
        data["no_fly_zone"] = _plain(s.no_fly_zones)
    data["mpc"] = _plain(s.mpc)
    solver = {key: getattr(s.solver, key) for key in _SOLVER_KEYS}
    data["solver"] = solver | {name: _plain(params) for name, params in s.solver.tables}
    data["trigger"] = _plain(s.trigger)
    if s.phases:
        data["phase"] = _plain(s.phases)
    if s.network != NetworkConfig():  # written only when set: older run folders stay the same
        network = _plain(s.network)
        network["crash"] = [{k: v for k, v in c.items() if v is not None} for c in network["crash"]]
        data["network"] = {k: v for k, v in network.items() if v is not None and v != []}
    data["metrics"] = _plain(s.metrics)
    return data


_ARRAYS_OF_TABLES = ("uav", "no_fly_zone", "phase")


def _inline_arrays(text: str, width: int = 100) -> str:
    """Put the arrays tomli_w writes one item per line on one line when they fit ``width``."""
    out: list[str] = []
    block: list[str] | None = None
    for line in text.splitlines():
        if block is None:
            if line.endswith(" = [") and not line.startswith((" ", "#")):
                block = [line]
            else:
                out.append(line)
            continue
        block.append(line)
        if line == "]":  # tomli_w closes a top-level array with an unindented bracket
            joined = ""
            for token in (part.strip() for part in block):
                if token.startswith("]"):
                    joined = joined.removesuffix(",") + token
                elif joined.endswith("[") or not joined:
                    joined += token
                else:
                    joined += " " + token
            out.extend([joined] if len(joined) <= width else block)
            block = None
    return "\n".join(out) + "\n"


def dump_scenario(scenario: Scenario) -> str:
    """The fully resolved scenario as TOML text (every default and the seed written out)."""
    header = f"# Resolved swarmpc scenario {scenario.name!r}: every default is written out.\n"
    data = scenario_to_dict(scenario)
    top = {key: value for key, value in data.items() if not isinstance(value, dict | list)}
    top["notes"] = data["notes"]
    chunks = [tomli_w.dumps(top)]
    for key, value in data.items():
        if isinstance(value, dict):
            chunks.append(tomli_w.dumps({key: value}))
        elif key in _ARRAYS_OF_TABLES:
            # Written by hand: tomli_w would put small entries inline, unlike the other tables.
            chunks.extend(f"[[{key}]]\n" + tomli_w.dumps(entry) for entry in value)
    return header + _inline_arrays("\n".join(chunks))


# --- command-line overrides --------------------------------------------------------------------

_SET_HELP = "KEY=VALUE with a dotted KEY, e.g. simulation.seed=3 or uav.uav1.speed_mps=130"


def _parse_key(key: str, text: str) -> list[str]:
    """Split a dotted TOML key (quoted parts allowed) into its parts."""
    try:
        parsed = tomllib.loads(f"{key} = 0")
    except tomllib.TOMLDecodeError:
        raise ScenarioError("--set", text, _SET_HELP) from None
    parts: list[str] = []
    node: Any = parsed
    while isinstance(node, dict):
        (part, node), *_ = node.items()
        parts.append(part)
    return parts


def _parse_value(text: str) -> Any:
    """A TOML value if ``text`` is one (``3``, ``[80, 210]``, ``true``), else the plain string."""
    try:
        parsed = tomllib.loads(f"v = {text}")
    except (tomllib.TOMLDecodeError, RecursionError):
        return text.strip()
    if set(parsed) != {"v"}:
        return text.strip()
    return parsed["v"]


def _select(entries: list[Any], part: str, path: str, text: str) -> int:
    """Index of the entry of an array of tables named ``part`` (or at index ``part``)."""
    for index, entry in enumerate(entries):
        if isinstance(entry, Mapping) and entry.get("name") == part:
            return index
    if part.isdigit() and int(part) < len(entries):
        return int(part)
    names = [str(e.get("name")) for e in entries if isinstance(e, Mapping) and "name" in e]
    which = f"a name ({listing(names)}) or an index" if names else "an index"
    raise ScenarioError("--set", text, f"{path}.<entry> with <entry> {which} < {len(entries)}")


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply ``--set KEY=VALUE`` overrides to raw scenario data.

    Parameters
    ----------
    data
        Scenario data as read from TOML; it is not modified.
    overrides
        Strings ``KEY=VALUE``. ``KEY`` is a dotted path; missing tables are created; in an
        array of tables the next part picks an entry by its ``name`` (or its 0-based index),
        e.g. ``uav.uav2.speed_mps=130`` or ``no_fly_zone.0.radius_m=1200``. ``VALUE`` is read
        as a TOML value (``3``, ``0.5``, ``true``, ``[80, 210]``, ``"text"``) and otherwise
        taken as a plain string (``solver.algorithm=pso``).

    Returns
    -------
    dict
        A new, updated copy of ``data``.

    Raises
    ------
    ScenarioError
        On field ``"--set"`` when an override is malformed or addresses inside a value.
    """
    result: dict[str, Any] = copy.deepcopy(dict(data))
    for text in overrides:
        if not isinstance(text, str) or "=" not in text:
            raise ScenarioError("--set", text, _SET_HELP)
        key, _, value_text = text.partition("=")
        parts = _parse_key(key.strip(), text)
        value = _parse_value(value_text)
        node: Any = result
        path = ""
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                index = _select(node, part, path, text)
                if last:
                    node[index] = value
                else:
                    node = node[index]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, {})
            else:
                raise ScenarioError("--set", text, f"a KEY inside a table, but {path} is a value")
            path = f"{path}.{part}" if path else part
    return result
