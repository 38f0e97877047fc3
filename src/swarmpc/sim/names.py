"""Names and codes every transport shares, in a module light enough for the CLI's parser.

``TRANSPORTS`` are the names of the transports (``Transport.name``: the in-process one and
the Zenoh one), the choices of ``swarmpc run --transport``. ``ON_TIME``, ``LATE`` and ``DOWN``
are the codes of ``SimulationLog.late`` (T, A): the control of a step came from that step's
solve, the agent missed the deadline, the agent was not running; ``LATE_LABELS[code]`` is
what ``trajectory.csv``'s ``triggers`` cell says instead of the fired conditions.
"""

from __future__ import annotations

__all__ = ["DOWN", "INPROCESS", "LATE", "LATE_LABELS", "ON_TIME", "TRANSPORTS", "ZENOH"]

INPROCESS, ZENOH = "inprocess", "zenoh"
TRANSPORTS: tuple[str, ...] = (INPROCESS, ZENOH)

ON_TIME, LATE, DOWN = 0, 1, 2
LATE_LABELS: tuple[str, ...] = ("", "late", "down")
"""Indexed by the code: no label on time."""
