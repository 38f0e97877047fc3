"""CGWO's fused solve: a whole solve, from its initial batch, in one compiled call.

Per problem: the cost kernel's rows on the initial batch and its tell, then per iteration the
compiled ask (:mod:`~swarmpc.optimizers.compiled`), the cost
kernel's rows of that problem (:mod:`swarmpc.cost.kernel_loops`) on its batch, the compiled
tell; the same steps on the same values as the ask/tell loop of
:func:`swarmpc.optimizers.base.run`, so the same bits, without a return to Python between
iterations (``tests/cost/test_fused_solve.py``). Each problem's solve is independent of the
others', so the parallel form shares the problems among numba's threads (again the same bits).
:meth:`swarmpc.optimizers.cgwo.CGWO.finish` uses it when the objective is the compiled kernel.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from swarmpc.core.jit import njit
from swarmpc.cost import kernel_loops
from swarmpc.optimizers import compiled

__all__ = ["Settings", "solve", "solve_parallel_source", "solve_source"]


class Settings(NamedTuple):
    """What a fused solve reads and never changes (numba takes a named tuple as it is).

    Attributes
    ----------
    keys
        Key of each problem's coefficient draws, (A,) uint64.
    firsts
        The first draw of each iteration's moves, (T,) int64.
    tell_offset
        The greedy draws' offset from it.
    decays, radii
        ``1 - t/t_max`` (or -1.0: no decay) and the local search's ρ of each iteration, (T,).
    fitness
        Whether the leaders are weighted by fitness.
    personal_best_weight
        λ_p.
    lower, upper, width
        The boxes, (A, 1, D).
    starts, ends
        The nudge table of the chaotic map.
    local
        Whether the chaotic search is local.
    threshold
        ξ_G of the greedy selection.
    steps
        C_max >= 1.
    initial
        The initial batch, (A, 2P, D), asked for and not told.
    found
        Whether each problem's best point before the initial tell is one (a warm start), (A,).
    """

    keys: np.ndarray
    firsts: np.ndarray
    tell_offset: int
    decays: np.ndarray
    radii: np.ndarray
    fitness: bool
    personal_best_weight: float
    lower: np.ndarray
    upper: np.ndarray
    width: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    local: bool
    threshold: float
    steps: int
    initial: np.ndarray
    found: np.ndarray


_compiled: dict[str, Callable[..., Any]] = {}


def _solver(parallel: bool) -> Callable[..., Any]:
    # The steps and helpers the loops call, compiled before them.
    global _ask, _tell, _sanitized, _rows, _begin, _first, _one, _one_inline, _prange
    name = "parallel" if parallel else "serial"
    kernel = _compiled.get(name)
    if kernel is None:
        import numba

        # Every module whose code or constants the compiled solve holds keys its cache.
        depends = (compiled, *compiled.SOURCES, kernel_loops, *kernel_loops.KERNEL_SOURCES)

        def jit(function: Callable[..., Any], **options: Any) -> Any:
            return njit(function, depends_on=depends, **options)

        if "one" not in _compiled:
            _ask, _tell = compiled.dispatcher("ask"), compiled.dispatcher("tell")
            _sanitized = compiled.dispatcher("sanitized")
            _rows = kernel_loops.compiled_rows()
            _begin = jit(_begin_source, inline="always")
            _first = jit(_first_source, inline="always")
            # Inlined into the serial solve (one function to compile, not two); a function of
            # its own in the parallel one, whose loop body must not be inlined: numba would
            # hoist its scratch allocations out of the loop and share them among threads.
            _one_inline = jit(_one_source, inline="always")
            _one = _compiled["one"] = jit(_one_source)
        if parallel:
            _prange = numba.prange
            kernel = _compiled[name] = jit(solve_parallel_source, parallel=True)
        else:
            kernel = _compiled[name] = jit(solve_source)
    return kernel


def solve(
    settings: Settings,
    state: tuple[np.ndarray, ...],
    data: Any,
    params: Any,
    trace: np.ndarray,
    parallel: bool = False,
) -> tuple[np.ndarray, ...]:
    """A CGWO solves with the cost kernel in one compiled call, from the initial batch (asked,
    not told): per problem the initial batch's costs and tell, then per iteration :func:`ask`,
    the kernel's rows of the problem (:mod:`swarmpc.cost.kernel_loops`) on its batch,
    :func:`tell`. The same steps on the same values as the ask/tell loop, so the same bits,
    without a return to Python in between. Each problem's solve is independent of the
    others', so with ``parallel`` they are shared among numba's threads (again the same bits).

    ``settings``: :class:`Settings`, as for :func:`ask` and :func:`tell`.
    ``state``: ϑ (A,), scratch arrays for the pack (A, P, D) and its costs (A, P), personal
    bests and costs, leaders (A, 3, D) and costs (A, 3) (the initial tell fills them), best
    points (A, D) and costs (A,) before the initial tell (Progress's start). ``data`` and
    ``params``: the kernel's records, ``data.x`` a scratch array (A, D, P·(1 + C_max)).
    ``trace`` (T + 1, A) is filled with the best costs after each round. Returns the nine
    arrays of ``state`` at the end (new arrays).
    """
    kernel = _solver(parallel)
    result: tuple[np.ndarray, ...] = kernel(settings, state, data, params, trace)
    return result


_ask: Any = compiled.ask_source  # _solver puts the compiled steps and the cost kernel's rows here
_tell: Any = compiled.tell_source
_sanitized: Any = compiled._sanitized_source
_rows: Any = kernel_loops.rows_source
_prange: Any = range  # numba.prange in the parallel solve


def solve_source(
    settings: Any, state: Any, data: Any, params: Any, trace: np.ndarray
) -> tuple[np.ndarray, ...]:  # pragma: no cover - compiled by numba
    # Each problem's solve is independent of the others': one after the other here, shared
    # among numba's threads in solve_parallel_source (the same bits).
    result, out = _begin(state, settings.steps)
    for i in range(result[0].shape[0]):
        _one_inline(i, settings, data, params, out, trace, result)
    return result


def solve_parallel_source(
    settings: Any, state: Any, data: Any, params: Any, trace: np.ndarray
) -> tuple[np.ndarray, ...]:  # pragma: no cover - compiled by numba
    result, out = _begin(state, settings.steps)
    for i in _prange(result[0].shape[0]):
        _one(i, settings, data, params, out, trace, result)
    return result


def _begin_source(state: Any, steps: int) -> tuple[Any, np.ndarray]:  # pragma: no cover
    """Copies of the state's arrays (each problem's rows are updated in place) and the
    costs' scratch (A, P·(1 + C_max))."""
    theta, positions, costs, best, best_costs, leaders, leader_costs, best_x, best_cost = state
    result = (theta.copy(), positions.copy(), costs.copy(), best.copy(), best_costs.copy(),
              leaders.copy(), leader_costs.copy(), best_x.copy(), best_cost.copy())  # fmt: skip
    A, P = costs.shape
    return result, np.empty((A, P * (1 + steps)))


def _one_source(
    i: int,
    settings: Any,
    data: Any,
    params: Any,
    out: np.ndarray,
    trace: np.ndarray,
    result: Any,
) -> None:  # pragma: no cover - compiled by numba
    """Problem i's iterations, on its rows of ``result``, ``data.x``, ``out`` and ``trace``;
    the steps see it as a batch of one."""
    keys, firsts = settings.keys, settings.firsts
    tell_offset, steps = settings.tell_offset, settings.steps
    decays, radii, fitness = settings.decays, settings.radii, settings.fitness
    personal_best_weight, threshold = settings.personal_best_weight, settings.threshold
    lower, upper, width = settings.lower, settings.upper, settings.width
    starts, ends, local = settings.starts, settings.ends, settings.local
    j = i + 1
    theta_all, positions_all, costs_all, best_all, best_costs_all = result[:5]
    leaders_all, leader_costs_all, best_x_all, best_cost_all = result[5:]
    key, low, high, span = keys[i:j], lower[i:j], upper[i:j], width[i:j]
    theta, positions, costs, personal_best = (theta_all[i:j], positions_all[i:j],
                                              costs_all[i:j], best_all[i:j])  # fmt: skip
    personal_best_costs, leaders = best_costs_all[i:j], leaders_all[i:j]
    leader_costs, best_x, best_cost = leader_costs_all[i:j], best_x_all[i:j], best_cost_all[i:j]
    P, D = positions.shape[1], positions.shape[2]
    B = P * (1 + steps)
    batch = np.empty((1, B, D))
    xt = data.x  # (A, D, B): the kernel's layout, candidates last
    initial, found = settings.initial, settings.found
    for b in range(initial.shape[1]):  # the 2P rows of the initial batch
        for d in range(D):
            xt[i, d, b] = initial[i, b, d]
    _rows(i, 0, initial.shape[1], data, params, out)
    _first(i, initial, found[i], out, result)
    trace[0, i] = best_cost_all[i]
    for t in range(firsts.shape[0]):
        theta = _ask(key, firsts[t], leaders, leader_costs, personal_best, positions, theta,
                     decays[t], fitness, personal_best_weight, low, high, span, starts, ends,
                     local, radii[t], batch, steps)  # fmt: skip
        for b in range(B):
            for d in range(D):
                xt[i, d, b] = batch[0, b, d]
        _rows(i, 0, B, data, params, out)
        positions, costs, personal_best, personal_best_costs, leaders, leader_costs, best_x, \
            best_cost = _tell(batch, out[i:j], key, firsts[t] + tell_offset, threshold, steps,
                              personal_best, personal_best_costs, leaders, leader_costs,
                              best_x, best_cost)  # fmt: skip
        trace[1 + t, i] = best_cost[0]
    theta_all[i] = theta[0]
    positions_all[i], costs_all[i], best_all[i] = positions[0], costs[0], personal_best[0]
    best_costs_all[i], leaders_all[i] = personal_best_costs[0], leaders[0]
    leader_costs_all[i], best_x_all[i], best_cost_all[i] = leader_costs[0], best_x[0], best_cost[0]


def _first_source(
    i: int, x: np.ndarray, found: bool, out: np.ndarray, result: Any
) -> None:  # pragma: no cover - compiled by numba
    """Problem i's tell of the initial batch ``x[i]`` (2P, D) with costs ``out[i, :2P]``, into
    its rows of ``result`` (whose best point and cost are those before it, :class:`Progress`'s
    start): as ``sanitize``, ``Progress.record``, then the pack of the odd-ranked points
    (a stable sort), its own personal bests, and the leaders, its first three."""
    _, positions, costs, best, best_costs, leaders, leader_costs, best_x, best_cost = result
    n = x.shape[1]
    f = np.empty(n)
    first = _sanitized(out[i, :n], f)
    if f[first] < best_cost[i] or not found:
        best_x[i] = x[i, first]
        best_cost[i] = f[first]
    order = np.argsort(f, kind="mergesort")  # stable, as odd_ranks
    for p in range(positions.shape[1]):
        r = order[2 * p]
        positions[i, p] = x[i, r]
        costs[i, p] = f[r]
        best[i, p] = x[i, r]
        best_costs[i, p] = f[r]
    for s in range(3):  # select_leaders: the pack is sorted, so its first three
        leaders[i, s] = positions[i, s]
        leader_costs[i, s] = costs[i, s]


_begin: Any = _begin_source
_first: Any = _first_source
_one: Any = _one_source
_one_inline: Any = _one_source
