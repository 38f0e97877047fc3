"""Box bounds of a decision vector, and the read-only convention of optimizer state arrays."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarmpc.errors import StateError

__all__ = ["Bounds", "readonly"]


def readonly(a: np.ndarray) -> np.ndarray:
    """Mark ``a`` read-only and return it: state arrays are shared, never written in place."""
    a.flags.writeable = False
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
