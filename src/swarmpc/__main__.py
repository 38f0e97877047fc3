"""``python -m swarmpc`` runs the command-line interface."""

from .cli import entry_point

# Guarded: spawn and forkserver workers import the main module under another name, and must
# not run the CLI again.
if __name__ == "__main__":
    entry_point()
