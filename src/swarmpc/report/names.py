"""Names the sweep's backends share, in a module light enough for the CLI's parser.

``BACKENDS`` are the choices of ``swarmpc sweep --backend`` (the first is the default):
:func:`swarmpc.report.sweep_backends.make_backend` builds each. The parser imports this, not the
backends, whose imports (the scenario schema, the worker pool) no other command needs.
"""

from __future__ import annotations

__all__ = ["BACKENDS"]

BACKENDS: tuple[str, ...] = ("process", "ray")
