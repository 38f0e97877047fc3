"""``python -m swarmpc`` runs the command-line interface."""

from .cli import entry_point

entry_point()
