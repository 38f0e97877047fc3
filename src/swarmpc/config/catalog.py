"""The scenario files shipped with the package (paper examples, versioned names)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from swarmpc.errors import SwarmpcError

__all__ = ["resolve_scenario_path", "shipped_scenarios"]


def _folder() -> Path:
    return Path(str(resources.files("swarmpc.config") / "scenarios"))


def shipped_scenarios() -> dict[str, Path]:
    """Shipped scenario name (file stem) → path, sorted by name."""
    return {p.stem: p for p in sorted(_folder().glob("*.toml"))}


def resolve_scenario_path(text: str) -> Path:
    """A path to a scenario file, or the name of a shipped scenario."""
    path = Path(text)
    if path.exists():
        return path
    shipped = shipped_scenarios()
    stem = path.name.removesuffix(".toml")
    if stem in shipped and len(path.parts) == 1:
        return shipped[stem]
    raise SwarmpcError(
        f"scenario {text!r}: no such file, and not a shipped scenario "
        f"(see `swarmpc scenarios`; shipped: {', '.join(shipped) or 'none'})"
    )
