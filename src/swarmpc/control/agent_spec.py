"""What is fixed about one UAV's controller: :class:`AgentSpec`, and the key of its streams."""

from __future__ import annotations

import functools
import zlib
from dataclasses import dataclass

import numpy as np

from swarmpc.control.formation_targets import FormationTargets
from swarmpc.control.safety import SafetyPolicy
from swarmpc.control.triggers import TriggerPolicy
from swarmpc.core.model import UAVModel
from swarmpc.core.reference import Reference
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.kernel import KernelCost
from swarmpc.cost.separation import SeparationReach
from swarmpc.cost.terms import CostFunction, NoFlyZones

__all__ = ["AgentSpec", "agent_key"]


def agent_key(name: str) -> int:
    """Stable integer key of a UAV name, used to key its random streams (order independent)."""
    return zlib.crc32(name.encode("utf-8"))


@dataclass(frozen=True)
class AgentSpec:
    """Everything fixed about UAV i's controller.

    ``neighbours`` are the names of N_i (sorted); ``desired_distance`` and ``desired_bearing``
    ``(J,)`` are d_ij^des (m) and β_ij^des (rad) for them in the same order. ``slot_offsets``
    holds every UAV's slot o (m, [along, left], re-centred), empty when not given;
    ``separation`` picks the other UAVs that enter the separation term and constraint (None:
    none); ``safety`` the keep-outs and backups (:mod:`swarmpc.control.safety`; None: no
    separation constraint); ``constraints`` the zones as constraints (numpy path);
    ``block_steps`` is the move blocking of the decisions. ``formation_changes`` lists
    ``(first step, FormationTargets)`` of the formations flown after the first (empty: the
    fields above hold for the whole run).
    """

    name: str
    n_uavs: int
    neighbours: tuple[str, ...]
    desired_distance: np.ndarray
    desired_bearing: np.ndarray
    model: UAVModel
    reference: Reference
    cost: CostFunction
    zones: NoFlyZones
    horizon: int
    policy: TriggerPolicy
    relay_delay_steps: int = 0
    warm_start: bool = True
    kernel: KernelCost | None = None
    stale_steps: int | None = None  # messages older than this leave the estimates (None: keep)
    slot_offsets: tuple[tuple[str, tuple[float, float]], ...] = ()  # every UAV's [along, left]
    separation: SeparationReach | None = None
    block_steps: int = 1
    safety: SafetyPolicy | None = None
    constraints: Constraints | None = None
    formation_changes: tuple[tuple[int, FormationTargets], ...] = ()

    @property
    def slot_offset(self) -> np.ndarray | None:
        """This UAV's o_i ``(2,)`` from :attr:`slot_offsets` (None when it is not there)."""
        own = dict(self.slot_offsets).get(self.name)
        return None if own is None else np.asarray(own, dtype=float)

    @functools.cached_property
    def _first_targets(self) -> FormationTargets:
        return FormationTargets(self.desired_distance, self.desired_bearing, self.slot_offsets)

    def targets(self, step: int) -> FormationTargets:
        """The formation targets in force at ``step``."""
        current = self._first_targets
        for start, targets in self.formation_changes:
            if start > step:
                break
            current = targets
        return current

    @functools.cached_property
    def _own_offsets(self) -> tuple[tuple[float, float] | None, ...]:
        """o_i in the first formation and in each change, in order (each looked up once: a
        formation holds every UAV's slot, so a lookup per step would cost O(N))."""
        targets = (self._first_targets, *(t for _, t in self.formation_changes))
        return tuple(dict(t.slot_offsets).get(self.name) for t in targets)

    def slot_offset_at(self, step: int) -> np.ndarray | None:
        """This UAV's o_i ``(2,)`` in the formation of ``step`` (None when it has none)."""
        k = 0
        for j, (start, _) in enumerate(self.formation_changes):  # as targets(step)
            if start > step:
                break
            k = j + 1
        own = self._own_offsets[k]
        return None if own is None else np.asarray(own, dtype=float)
