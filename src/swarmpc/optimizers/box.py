"""Box bounds of a decision vector, and the read-only convention of optimizer state arrays.

:class:`Bounds` is one box; :class:`Boxes` stacks the boxes of A problems solved together so that
their arrays broadcast over batches of shape (A, B, D). Both have ``lower``, ``upper`` and
``width`` arrays that broadcast against points with the box dimension last, which is all the
optimizers' move functions need (:class:`Box`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np

from swarmpc.errors import StateError

__all__ = ["Bounds", "Box", "Boxes", "clip_into", "readonly"]


def readonly(a: np.ndarray) -> np.ndarray:
    """Mark ``a`` read-only and return it: state arrays are shared, never written in place."""
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Bounds:
    """A box ``lower <= x <= upper``.

    Parameters
    ----------
    lower, upper
        Finite bounds, shape (D,), with ``lower < upper`` elementwise. Stored as read-only
        float copies.
    """

    lower: np.ndarray
    upper: np.ndarray
    width: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float)
        upper = np.array(self.upper, dtype=float)
        if lower.ndim != 1 or lower.size == 0 or lower.shape != upper.shape:
            raise StateError(
                f"bounds: lower and upper must have the same shape (D,), D >= 1; "
                f"got {lower.shape} and {upper.shape}"
            )
        if not (np.isfinite(lower).all() and np.isfinite(upper).all()):
            raise StateError("bounds: lower and upper must be finite")
        with np.errstate(over="ignore"):
            width = upper - lower
        if not np.isfinite(width).all():
            raise StateError("bounds: upper - lower must be finite (the box is too wide)")
        if not (lower < upper).all():
            raise StateError("bounds: lower < upper must hold in every dimension")
        object.__setattr__(self, "lower", readonly(lower))
        object.__setattr__(self, "upper", readonly(upper))
        object.__setattr__(self, "width", readonly(upper - lower))

    @property
    def dim(self) -> int:
        """Number of dimensions D."""
        return int(self.lower.shape[0])

    @property
    def center(self) -> np.ndarray:
        """Centre of the box, shape (D,)."""
        return 0.5 * (self.lower + self.upper)

    @cached_property
    def stacked(self) -> Boxes:
        """This box as a stack of one, arrays (1, 1, D)."""
        return Boxes.of([self])

    def clip(self, x: np.ndarray) -> np.ndarray:
        """Project points onto the box; shape (..., D) in, same shape out (a new array)."""
        return np.minimum(np.maximum(x, self.lower), self.upper)

    def contains(self, x: np.ndarray) -> np.ndarray:
        """Whether each point lies in the box; (..., D) in, (...,) bool out."""
        return np.asarray(((x >= self.lower) & (x <= self.upper)).all(axis=-1))

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map points of the unit cube onto the box, ``lower + u * width``; shape (..., D)."""
        return self.lower + u * self.width

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`from_unit`; shape (..., D)."""
        return (x - self.lower) / self.width


class Box(Protocol):
    """What the move functions need of a box: ``lower``, ``upper`` and ``width`` arrays that
    broadcast against the points, e.g. (D,) for (P, D) points or (A, 1, D) for (A, P, D)."""

    @property
    def lower(self) -> np.ndarray: ...

    @property
    def upper(self) -> np.ndarray: ...

    @property
    def width(self) -> np.ndarray: ...


def clip_into(x: np.ndarray, box: Box, out: np.ndarray | None = None) -> np.ndarray:
    """``min(max(x, lower), upper)`` elementwise, written to ``out`` (may be ``x``); same shape."""
    out = np.maximum(x, box.lower, out=out)
    return np.minimum(out, box.upper, out=out)


@dataclass(frozen=True, eq=False)
class Boxes:
    """The boxes of A problems of the same dimension D, stacked for batched moves.

    Build with :meth:`of`. ``lower``, ``upper`` and ``width`` have shape (A, 1, D), so they
    broadcast against batches (A, B, D). :meth:`rows` gives the same boxes with the arrays
    repeated to (A, B, D): numpy is several times slower when it broadcasts along an axis just
    before a short last one (D = 20 here), so the hot loops use those.

    Attributes
    ----------
    bounds
        The A boxes, in order.
    """

    bounds: tuple[Bounds, ...]
    lower: np.ndarray
    upper: np.ndarray
    width: np.ndarray
    _rows: dict[int, Boxes] = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, bounds: Sequence[Bounds]) -> Boxes:
        """Stack ``bounds`` (A >= 1 boxes of one dimension)."""
        boxes = tuple(bounds)
        if not boxes:
            raise StateError("bounds: at least one box is needed")
        if len({b.dim for b in boxes}) != 1:
            raise StateError("bounds: all problems must have the same dimension")

        def stack(name: str) -> np.ndarray:
            return readonly(np.stack([getattr(b, name) for b in boxes])[:, None, :])

        return cls(boxes, stack("lower"), stack("upper"), stack("width"))

    def rows(self, count: int) -> Boxes:
        """The same boxes with ``lower``, ``upper`` and ``width`` of shape (A, count, D)."""
        cached = self._rows.get(count)
        if cached is None:
            shape = (len(self.bounds), count, self.dim)

            def repeat(a: np.ndarray) -> np.ndarray:
                return readonly(np.ascontiguousarray(np.broadcast_to(a[:, :1, :], shape)))

            cached = Boxes(self.bounds, repeat(self.lower), repeat(self.upper), repeat(self.width))
            self._rows[count] = cached
        return cached

    @property
    def count(self) -> int:
        """Number of boxes A."""
        return len(self.bounds)

    @property
    def dim(self) -> int:
        """Dimension D."""
        return self.bounds[0].dim

    def clip(self, x: np.ndarray) -> np.ndarray:
        """Project batches (A, B, D) onto their boxes (a new array)."""
        return clip_into(x, self)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """:meth:`Bounds.from_unit` of each problem; (A, B, D) in and out."""
        return self.lower + u * self.width

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """:meth:`Bounds.to_unit` of each problem; (A, B, D) in and out."""
        return (x - self.lower) / self.width
