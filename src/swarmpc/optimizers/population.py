"""Machinery shared by the population optimizers: validation, draws, the base class.

:class:`PopulationOptimizer` holds the budget, starts a solve (:meth:`~PopulationOptimizer.
init_many`), owns the public ``ask_many`` and ``tell_many`` (the checks of every ask and tell
against the state, the pending batch, the best-so-far) and gives the results from a
:class:`~swarmpc.optimizers.progress.Progress` record (the bookkeeping, in its own module);
an algorithm writes only ``_ask`` and ``_tell`` over arrays with a leading problem axis A (as
evosax's ``ask``/``tell`` call a strategy's own). Every problem keeps its own random generator
and draws, in the same order, what it would draw alone (:func:`draw`).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers.base import Optimizer, OptimizeResult, Rngs, WarmRows
from swarmpc.optimizers.box import Boxes, readonly
from swarmpc.optimizers.progress import Progress, WarmStarts

StateT = TypeVar("StateT")
ParamsT = TypeVar("ParamsT")

__all__ = [
    "PopulationOptimizer",
    "PopulationState",
    "Workspace",
    "begin_ask",
    "begin_tell",
    "check_choice",
    "check_count",
    "check_real",
    "draw",
    "evolve",
    "gather",
    "personal_bests",
    "sanitize",
    "scratch",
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


def sanitize(costs: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """Costs as a new float array of ``shape``, with NaN and ±inf replaced by +inf.

    ``-inf`` is treated like NaN: a cost of minus infinity is a broken objective, not a
    perfect candidate. The result is a copy, so the caller's array is never kept or changed.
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


class Workspace:
    """Scratch arrays reused from round to round of one solve.

    They hold temporaries only (draws, intermediate moves, chaotic iterates), never anything a
    state or a result keeps, so reusing them changes no value. Fresh arrays of hundreds of
    kilobytes (A = 30 and up) cost page faults on every round; reused ones stay in the cache.
    A state and the states derived from it share one workspace, so they must not be asked from
    several threads at once.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def array(self, name: str, shape: tuple[int, ...], dtype: type = float) -> np.ndarray:
        """The scratch array ``name`` with this shape and dtype (contents undefined)."""
        a = self._arrays.get(name)
        if a is None or a.shape != shape or a.dtype != dtype:
            a = self._arrays[name] = np.empty(shape, dtype)
        return a


def scratch(
    work: Workspace | None, name: str, shape: tuple[int, ...], dtype: type = float
) -> np.ndarray:
    """``work.array(name, shape, dtype)``, or a new array without a workspace."""
    return np.empty(shape, dtype) if work is None else work.array(name, shape, dtype)


def draw(
    rngs: Sequence[np.random.Generator], shape: tuple[int, ...], out: np.ndarray | None = None
) -> np.ndarray:
    """U(0, 1) draws, shape (A, *shape): row a is ``rngs[a].random(shape)``, the same numbers.

    Written to ``out`` (C-contiguous, that shape) if given.
    """
    if out is None:
        out = np.empty((len(rngs), *shape))
    for rng, row in zip(rngs, out, strict=True):
        rng.random(out=row)
    return out


def begin_tell(
    state: Any, candidates: np.ndarray, costs: ArrayLike, clean: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Check a tell against the state's pending batch: (A, B, D) candidates (clipped into the
    boxes unless they are the batch asked for) and (A, B) costs, sanitized into a new array.

    With ``clean=False`` the costs are only checked for their shape, as a float array that may
    be the caller's own (for a consumer that treats NaN and ±inf itself).
    """
    pending = state.pending
    if pending is None:
        raise RuntimeError("tell: nothing was asked for")
    if candidates is not pending:
        candidates = np.asarray(candidates, dtype=float)
        if candidates.shape != pending.shape:
            raise StateError(f"candidates must have shape {pending.shape}, got {candidates.shape}")
        candidates = readonly(state.boxes.clip(candidates))
    if clean:
        return candidates, sanitize(costs, pending.shape[:2])
    f = np.asarray(costs, dtype=float)
    if f.shape != pending.shape[:2]:
        raise StateError(f"costs must have shape {pending.shape[:2]}, got {f.shape}")
    return candidates, f


def begin_ask(state: Any, iterations: int) -> None:
    """Refuse an ask while a batch is pending or after the last iteration."""
    if state.pending is not None:
        raise RuntimeError("ask: the previous batch has not been told yet")
    if state.progress.iteration >= iterations:
        raise RuntimeError("ask: the solve is done")


@dataclass(frozen=True, eq=False)
class PopulationState:
    """The fields every optimizer state starts with; an algorithm's state adds its own.

    Attributes
    ----------
    boxes, rngs
        The A boxes and random sources.
    progress
        Iteration, evaluations, best-so-far and traces of all problems.
    warm
        Warm starts.
    pending
        Batches asked for and not yet told, (A, B, D), or ``None``.
    """

    boxes: Boxes
    rngs: tuple[np.random.Generator, ...]
    progress: Progress
    warm: WarmStarts
    pending: np.ndarray | None = None


class PopulationOptimizer(Optimizer[StateT], Generic[StateT, ParamsT]):
    """Shared parts of the population optimizers: budget and params validation, the start of a
    solve, the checks of ask and tell, and the results.

    Subclasses hold their state in a frozen dataclass (``state_type``) derived from
    :class:`PopulationState` and write only :meth:`_ask` and :meth:`_tell`; the public
    :meth:`ask_many` and :meth:`tell_many` check the call (:func:`begin_ask`,
    :func:`begin_tell`), keep the pending batch and record the best-so-far.

    Parameters
    ----------
    population_size
        P >= 4 (field ``solver.population``).
    iterations
        Iterations >= 1 after the initial batch (field ``solver.iterations``).
    params
        An instance of the class's ``params_type`` (its defaults if None).
    """

    params_type: ClassVar[type[Any]]  # the algorithm's Params dataclass, set by each subclass
    state_type: ClassVar[type[Any]]  # the algorithm's State dataclass, set by each subclass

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
        return (
            f"{type(self).__name__}(population_size={self.population_size}, "
            f"iterations={self.iterations}, params={self.params!r})"
        )

    def init_many(self, boxes: Boxes, rngs: Rngs, warm_starts: WarmRows = None) -> StateT:
        """A new state of ``state_type``: nothing told, the warm starts validated."""
        if len(rngs) != boxes.count:
            raise StateError(f"expected {boxes.count} generators, got {len(rngs)}")
        warm = WarmStarts.of(warm_starts, boxes)
        state: StateT = self.state_type(boxes, tuple(rngs), Progress.start(warm), warm)
        return state

    def ask_many(self, state: StateT) -> tuple[StateT, np.ndarray]:
        """The next batches (A, B, D) of :meth:`_ask`, read-only and pending until told."""
        begin_ask(state, self.iterations)
        state, batch = self._ask(state)
        batch = readonly(batch)
        return evolve(state, pending=batch), batch

    def tell_many(self, state: StateT, candidates: np.ndarray, costs: ArrayLike) -> StateT:
        """Costs (A, B) of the batches (A, B, D) asked for: checked, to :meth:`_tell`, recorded."""
        x, f = begin_tell(state, candidates, costs, clean=not self._raw_costs(state))
        told, before = self._tell(state, x, f), state.progress  # type: ignore[attr-defined]
        progress = told.progress  # type: ignore[attr-defined]
        progress = progress.record(x, f) if progress is before else progress
        return evolve(told, progress=progress, pending=None)

    @abstractmethod
    def _ask(self, state: StateT) -> tuple[StateT, np.ndarray]:
        """The next batches (A, B, D), inside the boxes, and the state with what made them."""

    @abstractmethod
    def _tell(self, state: StateT, candidates: np.ndarray, costs: np.ndarray) -> StateT:
        """The state after the checked ``candidates`` (A, B, D) with sanitized ``costs``
        (A, B). The base then records the best-so-far, unless the state has a new ``progress``
        (a compiled tell that finds the bests itself)."""

    def _raw_costs(self, state: StateT) -> bool:
        """Whether :meth:`_tell` takes the costs unsanitized (only their shape checked)."""
        return False

    def _uniform(self, state: Any) -> np.ndarray:
        """P uniform points per problem, the warm start (if any) in the last row; (A, P, D)."""
        batch = state.boxes.from_unit(draw(state.rngs, (self.population_size, state.boxes.dim)))
        state.warm.insert(batch)
        return batch

    def done(self, state: Any) -> bool:
        """Whether the initial batch and all iterations have been told."""
        return bool(state.progress.iteration >= self.iterations)

    def results(self, state: Any) -> list[OptimizeResult]:
        """One :class:`~swarmpc.optimizers.base.OptimizeResult` per problem, in order."""
        results: list[OptimizeResult] = state.progress.results(state.boxes)
        return results
