"""What one UAV's controller needs of a formation: its desired link distances and bearings and
every UAV's slot. A formation that changes in flight is a schedule of these
(:attr:`swarmpc.control.agent.AgentSpec.formation_changes`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.core.formation import Formation, rotate
from swarmpc.core.reference import Reference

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
            slot_offsets=formation.slot_items,
        )

    def stale_slots(
        self,
        names: Sequence[str],
        estimates: dict[str, np.ndarray],
        reference: Reference,
        times: np.ndarray,
    ) -> np.ndarray:
        """Summed slot positions ``(H, 2)`` at ``times (H,)`` of the UAVs ``names`` whose messages
        went stale (docs/networking.md), given the fresh ``estimates`` (name → ``(H+1, 4)``).

        Each is placed at its formation slot around the centre that the fresh estimates imply
        (each known UAV's position minus its rotated offset, averaged; the reference when none
        is known), so the centre stays the mean over all N UAVs instead of jumping to the mean
        over the ones still heard.
        """
        offsets = dict(self.slot_offsets)
        heading = reference.heading(times)

        def rotated(name: str) -> np.ndarray:  # (H, 2): [along, left] in the world frame
            return rotate(np.asarray(offsets[name]), heading)

        if estimates:
            centre = np.mean([e[1:, :2] - rotated(n) for n, e in estimates.items()], axis=0)
        else:
            centre = reference.position(times)
        return np.sum([centre + rotated(n) for n in names], axis=0)
