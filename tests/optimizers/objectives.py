"""Test objectives and boxes shared by the optimizer tests."""

from __future__ import annotations

import types

import numpy as np

from swarmpc.optimizers import Bounds


def sphere(x: np.ndarray) -> np.ndarray:
    """Sum of squares over the last axis; (..., D) -> (...,)."""
    return (x * x).sum(axis=-1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    """Rastrigin function over the last axis; (..., D) -> (...,)."""
    return 10.0 * x.shape[-1] + (x * x - 10.0 * np.cos(2.0 * np.pi * x)).sum(axis=-1)


def box(dim: int, low: float = -5.12, high: float = 5.12) -> Bounds:
    return Bounds(np.full(dim, low), np.full(dim, high))


def small_box() -> Bounds:
    """An asymmetric box, so that symmetric mistakes do not cancel out; D = 5."""
    return Bounds(np.array([-1.0, 0.0, 2.0, -3.0, 10.0]), np.array([1.0, 0.5, 4.0, 3.0, 11.0]))


def symbolic_problem(optimizer, kind: str, shift: np.ndarray):
    """A :class:`~swarmpc.optimizers.ipopt.SymbolicProblem` of ``sphere`` or ``rastrigin`` of
    ``x - shift`` (D,), for optimizers that need the problem in symbolic form (IPOPT)."""
    import casadi as ca

    from swarmpc.optimizers.ipopt import SymbolicProblem

    dim = int(shift.shape[0])

    def build():
        x, p = ca.SX.sym("x", dim), ca.SX.sym("p", dim)
        z = x - p
        if kind == "sphere":
            f = ca.sumsqr(z)
        else:
            f = 10.0 * dim + ca.sum1(z * z - 10.0 * ca.cos(2.0 * np.pi * z))
        function = ca.Function("J", [x, p], [f])
        return types.SimpleNamespace(x=x, p=p, expression=f, function=function, constraints=None)

    nlp = optimizer.nlp_for(("test", kind, dim), build)
    return SymbolicProblem(nlp, np.array(shift, dtype=float))
