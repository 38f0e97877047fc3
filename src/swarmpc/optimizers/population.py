"""Machinery shared by the population optimizers: validation, cost sanitizing, bookkeeping.

:class:`PopulationOptimizer` holds the budget and implements the read-outs (``done``, ``best``,
``evaluations``, ``trace``) of the :class:`~swarmpc.optimizers.base.Optimizer` protocol over a
:class:`Progress` record; an algorithm adds ``init``, ``ask`` and ``tell``. For solving many
problems in lockstep it also implements ``done_many`` and ``results_many`` of
:class:`~swarmpc.optimizers.base.BatchOptimizer` over a
:class:`~swarmpc.optimizers.batch.BatchProgress`; an algorithm adds ``init_many``, ``ask_many``
and ``tell_many``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers.box import Bounds, readonly
from swarmpc.optimizers.result import OptimizeResult

StateT = TypeVar("StateT")
ParamsT = TypeVar("ParamsT")

__all__ = [
    "PopulationOptimizer",
    "Progress",
    "check_choice",
    "check_count",
    "check_real",
    "check_warm_start",
    "evolve",
    "gather",
    "personal_bests",
    "sanitize_batch",
    "sanitize_costs",
    "uniform_population",
]


def evolve(state: StateT, **changes: Any) -> StateT:
    """``dataclasses.replace`` for the optimizers' frozen state records, several times faster.

    The states hold no validation in ``__init__``/``__post_init__``, so copying the fields and
    applying ``changes`` gives the same record; the hot loop replaces a state twice per round.
    """
    new = object.__new__(type(state))
    fields = new.__dict__
    fields.update(state.__dict__)
    fields.update(changes)
    return new


def sanitize_costs(costs: ArrayLike, batch: int) -> np.ndarray:
    """Costs as a new float array of shape (batch,), with NaN and ±inf replaced by +inf.

    ``-inf`` is treated like NaN: a cost of minus infinity is a broken objective, not a
    perfect candidate. The result is a copy, so the caller's array is never kept or changed.
    """
    f = np.array(costs, dtype=float)
    if f.shape != (batch,):
        raise StateError(f"costs must have shape ({batch},), got {f.shape}")
    finite = np.isfinite(f)
    if not finite.all():
        f[~finite] = np.inf
    return f


def sanitize_batch(costs: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    """Costs as a new float array of shape (A, B), NaN and ±inf replaced by +inf.

    The batched :func:`~swarmpc.optimizers.population.sanitize_costs`.
    """
    f = np.array(costs, dtype=float)
    if f.shape != shape:
        raise StateError(f"costs must have shape {shape}, got {f.shape}")
    finite = np.isfinite(f)
    if not finite.all():
        f[~finite] = np.inf
    return f


def gather(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Rows ``index`` of each leading slice: ``values`` (..., N) or (..., N, D), ``index`` (..., K).

    ``np.take_along_axis`` along the row axis (-1 for costs, -2 for points), faster for the one
    or no leading axis that the optimizers use.
    """
    points = values.ndim == index.ndim + 1
    if index.ndim == 1:
        return values[index]
    if index.ndim == 2:
        return values[np.arange(index.shape[0])[:, None], index]
    if points:
        return np.take_along_axis(values, index[..., None], axis=-2)
    return np.take_along_axis(values, index, axis=-1)


def personal_bests(
    best: np.ndarray | None, best_f: np.ndarray | None, x: np.ndarray, f: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Personal bests (..., P, D) and their costs (..., P) after telling ``x`` with costs ``f``.

    A member's best moves only on a strict improvement; ``None`` (nothing told yet) takes
    ``x`` and ``f`` as they are. Results are read-only.
    """
    if best is None or best_f is None:
        return x, readonly(f)
    better = f < best_f
    return (
        readonly(np.where(better[..., None], x, best)),
        readonly(np.where(better, f, best_f)),
    )


def check_warm_start(warm_start: ArrayLike | None, bounds: Bounds) -> np.ndarray | None:
    """Validate a warm start, shape (D,); finite, clipped into the box, read-only copy."""
    if warm_start is None:
        return None
    w = np.asarray(warm_start, dtype=float)
    if w.shape != (bounds.dim,):
        raise StateError(f"warm start must have shape ({bounds.dim},), got {w.shape}")
    if not np.isfinite(w).all():
        raise StateError("warm start must be finite")
    return readonly(bounds.clip(w))


def uniform_population(rng: np.random.Generator, bounds: Bounds, size: int) -> np.ndarray:
    """``size`` points drawn uniformly in the box, shape (size, D)."""
    return bounds.from_unit(rng.random((size, bounds.dim)))


@dataclass(frozen=True, eq=False)
class Progress:
    """Bookkeeping shared by all population optimizers.

    Attributes
    ----------
    iteration
        Iterations told so far; -1 until the initial batch has been told.
    evaluations
        Rows told so far.
    best_x
        Best point so far, shape (D,) (the warm start before anything was told, or ``None``).
    best_cost
        Its cost (``inf`` while nothing finite was seen).
    trace
        Best cost after the initial batch and after each iteration.
    """

    iteration: int = -1
    evaluations: int = 0
    best_x: np.ndarray | None = None
    best_cost: float = np.inf
    trace: tuple[float, ...] = ()

    def record(self, candidates: np.ndarray, costs: np.ndarray) -> Progress:
        """Progress after telling sanitized ``costs`` (B,) of ``candidates`` (B, D)."""
        best_x, best_cost = self.best_x, self.best_cost
        i = int(np.argmin(costs))
        if costs[i] < best_cost or best_x is None:
            best_x, best_cost = readonly(np.array(candidates[i])), float(costs[i])
        return Progress(
            iteration=self.iteration + 1,
            evaluations=self.evaluations + int(costs.shape[0]),
            best_x=best_x,
            best_cost=best_cost,
            trace=(*self.trace, best_cost),
        )


def check_count(value: Any, field_name: str, minimum: int, maximum: int | None = None) -> int:
    """An integer ``>= minimum`` (and ``<= maximum`` if given; bools refused), else
    :class:`ScenarioError` naming the field."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or value < minimum
        or (maximum is not None and value > maximum)
    ):
        upper = "" if maximum is None else f" and <= {maximum:,}"
        raise ScenarioError(field_name, value, f"an integer >= {minimum}{upper}")
    return int(value)


def check_real(
    value: Any, field_name: str, low: float, high: float = math.inf, *, open_low: bool = False
) -> float:
    """A finite real in ``[low, high]`` (``(low, high]`` with ``open_low``), as a float."""
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    if ok:
        try:
            number = float(value)
        except OverflowError:  # an int beyond float range
            number = math.nan
        ok = math.isfinite(number) and (number > low if open_low else number >= low)
        ok = ok and number <= high
    if not ok:
        left = "(" if open_low else "["
        expected = (
            f"a finite float {'>' if open_low else '>='} {low:g}"
            if math.isinf(high)
            else f"a float in {left}{low:g}, {high:g}]"
        )
        raise ScenarioError(field_name, value, expected)
    return float(value)


def check_choice(value: Any, field_name: str, choices: Sequence[str]) -> str:
    """One of ``choices``, else :class:`ScenarioError` listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ScenarioError(field_name, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


class PopulationOptimizer(Generic[ParamsT]):
    """Shared parts of the population optimizers: budget and params validation, the read-outs.

    Subclasses hold their state in a frozen dataclass with fields ``bounds``, ``rng``,
    ``progress`` (:class:`Progress`) and ``pending`` (the batch asked for and not yet told).

    Parameters
    ----------
    population_size
        P >= 4 (field ``solver.population``).
    iterations
        Iterations >= 1 after the initial batch (field ``solver.iterations``).
    params
        An instance of the class's ``params_type`` (its defaults if None).
    """

    name: str = ""
    params_type: ClassVar[type[Any]]  # the algorithm's Params dataclass, set by each subclass

    def __init__(
        self, population_size: int = 30, iterations: int = 30, params: ParamsT | None = None
    ) -> None:
        self.population_size = check_count(population_size, "solver.population", 4)
        self.iterations = check_count(iterations, "solver.iterations", 1)
        cls = type(self).params_type
        if params is not None and not isinstance(params, cls):
            raise TypeError(f"params must be {cls.__name__}, got {type(params).__name__}")
        self.params: ParamsT = params if params is not None else cls()

    def __repr__(self) -> str:
        params = getattr(self, "params", None)
        extra = "" if params is None else f", params={params!r}"
        return (
            f"{type(self).__name__}(population_size={self.population_size}, "
            f"iterations={self.iterations}{extra})"
        )

    def _begin_ask(self, state: Any) -> None:
        if state.pending is not None:
            raise RuntimeError("ask: the previous batch has not been told yet")
        if state.progress.iteration >= self.iterations:
            raise RuntimeError("ask: the solve is done")

    @staticmethod
    def _begin_tell(
        state: Any, candidates: np.ndarray, costs: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """Check a tell against the pending batch; (B, D) candidates and (B,) sanitized costs."""
        pending = state.pending
        if pending is None:
            raise RuntimeError("tell: nothing was asked for")
        if candidates is not pending:
            candidates = np.asarray(candidates, dtype=float)
            if candidates.shape != pending.shape:
                raise StateError(
                    f"candidates must have shape {pending.shape}, got {candidates.shape}"
                )
            candidates = readonly(state.bounds.clip(candidates))
        return candidates, sanitize_costs(costs, pending.shape[0])

    def _begin_tell_many(
        self, state: Any, candidates: np.ndarray, costs: ArrayLike, sanitize: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """The batched :meth:`_begin_tell`: (A, B, D) candidates and (A, B) sanitized costs.

        With ``sanitize=False`` the costs are only checked for their shape, as a float array
        that may be the caller's own (for a consumer that treats NaN and ±inf itself).
        """
        pending = state.pending
        if pending is None:
            raise RuntimeError("tell: nothing was asked for")
        if candidates is not pending:
            candidates = np.asarray(candidates, dtype=float)
            if candidates.shape != pending.shape:
                raise StateError(
                    f"candidates must have shape {pending.shape}, got {candidates.shape}"
                )
            candidates = readonly(state.boxes.clip(candidates))
        if sanitize:
            return candidates, sanitize_batch(costs, pending.shape[:2])
        f = np.asarray(costs, dtype=float)
        if f.shape != pending.shape[:2]:
            raise StateError(f"costs must have shape {pending.shape[:2]}, got {f.shape}")
        return candidates, f

    def done_many(self, state: Any) -> bool:
        """Whether the problems solved together are finished (they finish together)."""
        return bool(state.progress.iteration >= self.iterations)

    def results_many(self, state: Any) -> list[OptimizeResult]:
        """One :class:`~swarmpc.optimizers.result.OptimizeResult` per problem, in order."""
        results: list[OptimizeResult] = state.progress.results(state.boxes)
        return results

    def done(self, state: Any) -> bool:
        """Whether the initial batch and all iterations have been told."""
        return bool(state.progress.iteration >= self.iterations)

    def best(self, state: Any) -> tuple[np.ndarray, float]:
        """Best point so far, shape (D,), and its cost."""
        progress: Progress = state.progress
        x = progress.best_x if progress.best_x is not None else state.bounds.center
        return x, progress.best_cost

    def evaluations(self, state: Any) -> int:
        """Objective evaluations told so far."""
        return int(state.progress.evaluations)

    def trace(self, state: Any) -> np.ndarray:
        """Best cost after the initial batch and after each iteration so far, shape (k + 1,)."""
        return np.array(state.progress.trace, dtype=float)
