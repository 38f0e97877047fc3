"""What one UAV's controller needs of a formation: its desired link distances and bearings and
every UAV's slot. A formation that changes in flight is a schedule of these
(:attr:`swarmpc.control.agent.AgentSpec.formation_changes`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.core.formation import Formation

__all__ = ["FormationTargets"]


@dataclass(frozen=True)
class FormationTargets:
    """UAV i's formation targets.

    ``desired_distance`` and ``desired_bearing`` ``(J,)``: d_ij^des (m) and β_ij^des (rad) for
    its neighbours in order; ``slot_offsets``: every UAV's slot o (m, [along, left], centred).
    """

    desired_distance: np.ndarray
    desired_bearing: np.ndarray
    slot_offsets: tuple[tuple[str, tuple[float, float]], ...]

    @classmethod
    def of(cls, formation: Formation, name: str, neighbours: Sequence[str]) -> FormationTargets:
        """The targets of UAV ``name`` with ``neighbours`` in ``formation``."""
        return cls(
            desired_distance=np.array([formation.desired_distance(name, j) for j in neighbours]),
            desired_bearing=np.array([formation.desired_bearing(name, j) for j in neighbours]),
            slot_offsets=tuple(formation.offsets.items()),
        )
