"""The formation flown at each step: ``[formation]``, changed by phases that give one.

A ``[[phase]]`` with a ``formation`` switches every UAV's slots (and so the desired link
distances and bearings) at the step its ``start_s`` rounds to, ``round(start_s / dt_s)`` (the
step the phase's span in ``summary.json`` starts at). The controllers and the metrics take the
formation of a step from here, so both judge the same targets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.formation_targets import FormationTargets
from swarmpc.core.formation import Formation

__all__ = ["formation_schedule", "formation_steps", "targets_schedule"]


def formation_schedule(scenario: Scenario) -> tuple[tuple[int, Formation], ...]:
    """``(first step, Formation)`` of every formation flown, in time order, the first at 0."""
    f = scenario.formation
    bands = (f.distance_band_m, math.radians(f.angle_band_deg))
    out = [(0, Formation(dict(f.offsets_m), *bands))]
    dt = scenario.simulation.dt_s
    for phase in scenario.phases:
        if phase.formation is None:
            continue
        step = round(phase.start_s / dt)
        if step == out[-1][0]:  # the phase starts with the run (or two in one step): it wins
            out.pop()
        out.append((step, Formation(dict(phase.formation.offsets_m), *bands)))
    return tuple(out)


def formation_steps(schedule: Sequence[tuple[int, Formation]], steps: int) -> np.ndarray:
    """Index into ``schedule`` of the formation flown at each step, ``(steps,)`` int."""
    starts = np.array([s for s, _ in schedule])
    return np.searchsorted(starts, np.arange(steps), side="right") - 1


def targets_schedule(
    scenario: Scenario,
    name: str,
    neighbours: Sequence[str],
    schedule: Sequence[tuple[int, Formation]] | None = None,
) -> tuple[tuple[int, FormationTargets], ...]:
    """UAV ``name``'s :class:`FormationTargets` from each formation's first step on
    (``schedule``: the scenario's :func:`formation_schedule`, if already built: a swarm's
    set-up builds it once, not once per UAV)."""
    schedule = formation_schedule(scenario) if schedule is None else schedule
    return tuple(
        (step, FormationTargets.of(formation, name, neighbours)) for step, formation in schedule
    )
