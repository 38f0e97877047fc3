"""Communication graph of the formation (SPEC section 2).

Undirected, connected, no self-links. Neighbours N_i talk directly; the others Ñ_i are reached
through relays, and :meth:`Topology.hops` gives how many.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

__all__ = ["Topology"]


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
        components = self.components()
        if len(components) > 1:
            shown = " | ".join(", ".join(c) for c in components)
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
        seen: set[str] = set()
        out: list[tuple[str, ...]] = []
        for start in sorted(self.names):
            if start in seen:
                continue
            comp = set(self._bfs(start))
            seen |= comp
            out.append(tuple(sorted(comp)))
        return out

    def hops(self, source: str) -> dict[str, int]:
        """Hop count from ``source`` to every UAV (0 for itself)."""
        return self._bfs(source)

    def _bfs(self, source: str) -> dict[str, int]:
        dist = {source: 0}
        queue = deque([source])
        while queue:
            node = queue.popleft()
            for nxt in self._adjacency[node]:
                if nxt not in dist:
                    dist[nxt] = dist[node] + 1
                    queue.append(nxt)
        return dist
