"""Shared helpers of the benchmarks: statistics, the machine record, scenario builders."""

from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.agent import Agent
from swarmpc.control.mpc import LocalProblem
from swarmpc.core.formation import rotate
from swarmpc.sim.build import Setup, build_setup
from swarmpc.sim.loop import exchange

__all__ = [
    "Spread",
    "agents_at_start",
    "line_scenario",
    "machine_info",
    "spread",
]

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Spread:
    """Median and range of repeated measurements."""

    median: float
    low: float
    high: float
    count: int

    def fmt(self, digits: int = 3, scale: float = 1.0) -> str:
        """``median [min–max]`` with ``digits`` significant digits, values times ``scale``."""
        m, lo, hi = (v * scale for v in (self.median, self.low, self.high))
        if self.count == 1 or lo == hi:
            return _sig(m, digits)
        return f"{_sig(m, digits)} [{_sig(lo, digits)}–{_sig(hi, digits)}]"


def _sig(value: float, digits: int) -> str:
    if not math.isfinite(value):
        return str(value)
    if value == 0.0:
        return "0"
    magnitude = math.floor(math.log10(abs(value)))
    decimals = max(digits - 1 - magnitude, 0)
    return f"{value:.{decimals}f}"


def spread(values: Sequence[float] | np.ndarray) -> Spread:
    """Median, min and max of ``values`` (at least one)."""
    a = np.asarray(values, dtype=float)
    return Spread(float(np.median(a)), float(a.min()), float(a.max()), int(a.size))


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def _git(*args: str) -> str:
    try:
        out = subprocess.run(
            ["git", *args], cwd=REPO, capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip()


def machine_info() -> dict[str, str]:
    """CPU model, cores, versions, date, commit and load at the time of the call."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 0
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    dirty = _git("status", "--porcelain")
    return {
        "cpu": _cpu_model(),
        "cores": f"{os.cpu_count()} logical ({usable} usable by this process)",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "casadi": _version("casadi"),
        "swarmpc": _version("swarmpc"),
        "platform": platform.platform(),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": _git("rev-parse", "--short", "HEAD")
        + (" (working tree has uncommitted changes)" if dirty not in ("", "unknown") else ""),
        "load": "{:.2f} {:.2f} {:.2f}".format(*load),
    }


def agents_at_start(setup: Setup) -> list[Agent]:
    """Agents as :func:`swarmpc.sim.loop.simulate` builds them (sorted by name), at the start."""
    names = setup.names
    order = sorted(range(len(names)), key=lambda k: names[k])
    return [Agent(setup.specs[names[k]], setup.initial_states[k]) for k in order]


def step_zero_problems(scenario: Scenario) -> tuple[Setup, list[LocalProblem]]:
    """Setup and every UAV's FHOCP at step 0: measure and exchange as the simulator does."""
    setup = build_setup(scenario)
    agents = agents_at_start(setup)
    col = {n: k for k, n in enumerate(setup.names)}
    for a in agents:
        a.measure(setup.initial_states[col[a.name]])
    exchange(agents, {n: setup.specs[n].neighbours for n in setup.names}, 0)
    return setup, [a.problem(0) for a in agents]


def line_scenario(
    n_uavs: int,
    *,
    name: str,
    steps: int,
    spacing_m: float = 1000.0,
    heading_deg: float = 0.0,
    zones: Sequence[dict[str, Any]] = (),
    solver: dict[str, Any] | None = None,
    perturb: bool = True,
) -> dict[str, Any]:
    """A scenario dict: N UAVs line abreast, chain topology, straight line reference.

    UAV k has slot ``left = (N−1)/2·spacing − k·spacing``; with ``perturb`` its initial state is
    moved off the slot by a deterministic few tens of metres, degrees and m/s, so that the
    controllers have work to do.
    """
    names = [f"uav{k + 1}" for k in range(n_uavs)]
    h = math.radians(heading_deg)
    uavs, offsets = [], {}
    for k, nm in enumerate(names):
        lat = (n_uavs - 1) / 2.0 * spacing_m - k * spacing_m
        offsets[nm] = [0.0, lat]
        dx, dh, dv = (30.0 * math.sin(1.7 * k + 0.3), 2.0 * math.sin(2.3 * k), 5.0 * math.cos(k))
        if not perturb:
            dx = dh = dv = 0.0
        pos = rotate(np.array([dx, lat]), h)  # the slot's frame: along the heading, left of it
        uavs.append(
            {
                "name": nm,
                "position_m": [float(pos[0]), float(pos[1])],
                "heading_deg": heading_deg + dh,
                "speed_mps": 135.0 + dv,
            }
        )
    data: dict[str, Any] = {
        "name": name,
        "simulation": {"dt_s": 0.5, "steps": steps, "seed": 0},
        "uav": uavs,
        "communication": {"links": [[names[k], names[k + 1]] for k in range(n_uavs - 1)]},
        "reference": {
            "kind": "line",
            "start_m": [0.0, 0.0],
            "heading_deg": heading_deg,
            "speed_mps": 135.0,
        },
        "formation": {"offsets_m": offsets},
        "mpc": {"horizon": 10, "block_steps": 1},  # the paper's 20 decisions, as measured before
        "solver": solver or {"algorithm": "cgwo"},
    }
    if zones:
        data["no_fly_zone"] = list(zones)
    return data
