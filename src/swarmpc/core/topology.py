"""Communication graph of the formation (docs/method.md).

Undirected, connected, no self-links. Neighbours N_i talk directly; the others Ñ_i are reached
through relays. :func:`components` is the one connectivity check (the scenario checks use it too).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

__all__ = ["Topology", "components"]

N = TypeVar("N", bound=Hashable)


def components(names: Sequence[N], links: Iterable[tuple[N, N]]) -> list[list[N]]:
    """Connected components of the undirected graph on ``names``.

    Each group lists its members in ``names`` order; the groups come in the order of their first
    member. Every end of a link must be in ``names``.
    """
    neighbours: dict[N, set[N]] = {name: set() for name in names}
    for a, b in links:
        neighbours[a].add(b)
        neighbours[b].add(a)
    seen: set[N] = set()
    groups: list[list[N]] = []
    for start in names:
        if start in seen:
            continue
        group, stack = {start}, [start]
        while stack:
            for nxt in neighbours[stack.pop()] - group:
                group.add(nxt)
                stack.append(nxt)
        seen |= group
        groups.append([name for name in names if name in group])
    return groups


@dataclass(frozen=True)
class Topology:
    """Undirected communication graph.

    Parameters
    ----------
    names
        UAV names.
    links
        Undirected links as name pairs.
    """

    names: tuple[str, ...]
    links: tuple[tuple[str, str], ...]
    _adjacency: dict[str, tuple[str, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = tuple(self.names)
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate UAV names in {names}")
        known = set(names)
        adjacency: dict[str, set[str]] = {n: set() for n in names}
        canonical: list[tuple[str, str]] = []
        for a, b in self.links:
            for end in (a, b):
                if end not in known:
                    raise ValueError(f"link ({a}, {b}) names unknown UAV {end!r}")
            if a == b:
                raise ValueError(f"self-link ({a}, {b})")
            adjacency[a].add(b)
            adjacency[b].add(a)
            canonical.append((a, b))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "links", tuple(canonical))
        object.__setattr__(self, "_adjacency", {n: tuple(sorted(adjacency[n])) for n in names})
        groups = self.components()
        if len(groups) > 1:
            shown = " | ".join(", ".join(c) for c in groups)
            raise ValueError(f"communication graph is not connected: components {shown}")

    @classmethod
    def from_links(cls, names: Sequence[str], links: Iterable[Sequence[str]]) -> Topology:
        """Build from any iterable of 2-sequences."""
        return cls(tuple(names), tuple((str(a), str(b)) for a, b in links))

    def neighbours(self, name: str) -> tuple[str, ...]:
        """Direct neighbours N_i of ``name``, sorted by name."""
        return self._adjacency[name]

    def components(self) -> list[tuple[str, ...]]:
        """Connected components, each sorted, in order of their first member's name."""
        return [tuple(group) for group in components(sorted(self.names), self.links)]
