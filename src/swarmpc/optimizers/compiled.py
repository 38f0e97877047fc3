"""Compiled CGWO steps (numba): one pass for an ask (moves, clip, chaotic search), one for a tell
(:mod:`~swarmpc.optimizers.fused` runs them with the cost kernel in one call per solve).

The numpy steps (:func:`~swarmpc.optimizers.gwo.encircle`,
:func:`~swarmpc.optimizers.cgwo_steps.leader_mix`,
:func:`~swarmpc.optimizers.cgwo_steps.chaotic_candidates` with the guards of
:mod:`~swarmpc.optimizers.chaos_maps` and :func:`~swarmpc.optimizers.chaos.nudge`,
:func:`~swarmpc.optimizers.cgwo_steps.greedy_pick` and the bookkeeping) are the reference: the
loops compute the same quantities from the same draws, but sums need not be formed in the same
order, so the two paths agree to rounding (the tests bound the difference) and in distribution
over seeds, not bit for bit. Each is deterministic for its seed. They exist because a CGWO
round is about a hundred small array operations over (A, P, D) = (3, 30, 20): numpy's per-call
cost and the temporaries dominate, and the loops replace most of them. Only the logistic map
(the default, and the paper's) is compiled; the other maps use numpy.

The random coefficients are keyed counter-based draws (:mod:`~swarmpc.optimizers.splitmix64`): the
loops form each one where they use it, from the problem's key and the draw's number, so no
array of draws is filled or read.

Used when numba is installed, unless switched off with ``SWARMPC_OPTIMIZER_KERNEL=numpy`` (or by
tests through :func:`use_compiled`). The loop sources (``*_source``) are plain Python (they also
run uncompiled, slowly, which helps when debugging); numba compiles them on first use and caches
the machine code.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from swarmpc.core.jit import njit, numba_available
from swarmpc.optimizers import cgwo_steps, chaos_maps, splitmix64
from swarmpc.optimizers.cgwo_steps import WEIGHT_FLOOR
from swarmpc.optimizers.chaos_maps import LOWER, REINJECT_SHIFT, UPPER
from swarmpc.optimizers.splitmix64 import GAMMA, MIX1, MIX2

__all__ = [
    "ask",
    "ask_source",
    "available",
    "dispatcher",
    "enabled",
    "tell",
    "tell_source",
    "use_compiled",
]

_switch: bool | None = None
_environment: bool | None = None


available = numba_available
"""Whether numba can be imported (:func:`swarmpc.core.jit.numba_available`)."""


def enabled() -> bool:
    """Whether the compiled steps are used (numba installed and not switched off)."""
    global _environment  # read once: the environment of the process
    if _switch is not None:
        return _switch
    if _environment is None:
        wanted = os.environ.get("SWARMPC_OPTIMIZER_KERNEL", "auto") != "numpy"
        _environment = wanted and available()
    return _environment


@contextmanager
def use_compiled(on: bool) -> Iterator[None]:
    """Force the compiled steps on or off inside a ``with`` block (tests compare both)."""
    global _switch  # a switch between two paths of the same algorithm
    previous = _switch
    _switch = on and available()
    try:
        yield
    finally:
        _switch = previous


SOURCES = (cgwo_steps, chaos_maps, splitmix64)
"""The modules whose code or constants the compiled steps freeze: with this file, their sources
key numba's on-disk cache of the steps and of every loop that inlines them (the fused solve)."""

_compiled: dict[str, Callable[..., Any]] = {}


def _kernel(name: str) -> Callable[..., Any]:
    global _uniform, _search, _sanitized  # the helpers the loops call: compiled before them
    kernel = _compiled.get(name)
    if kernel is None:

        def jit(function: Callable[..., Any], **options: Any) -> Any:
            return njit(function, depends_on=SOURCES, **options)

        if "helpers" not in _compiled:
            _uniform = _compiled["helpers"] = jit(_uniform_source, inline="always")
            _search = jit(_search_source, inline="always")
            _sanitized = _compiled["sanitized"] = jit(_sanitized_source, inline="always")
        source: Callable[..., Any] = globals()[f"{name}_source"]
        kernel = _compiled[name] = jit(source)
    return kernel


def logistic_fill_source(x0: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - numba
    """``out[k, i]``: the (k+1)-th iterate of the raw logistic map from ``x0[i]`` ((n,) and
    (steps, n)), by the operations of ``chaos_maps._logistic_into`` (4x, then times 1 - x)."""
    steps, n = out.shape
    for i in range(n):
        x = x0[i]
        for k in range(steps):
            x = (x * 4.0) * (1.0 - x)
            out[k, i] = x


def logistic_fill(start: np.ndarray, out: np.ndarray) -> None:
    """The raw logistic iterates of ``start`` (...,) written into ``out`` (steps, ...)
    (C-contiguous), in one compiled pass: for
    :func:`~swarmpc.optimizers.chaos_maps.chaotic_iterates` (``fill``), the same bits as its
    numpy loop (one numpy call per step and operation: 0.8 ms of each Example 1 step)."""
    if not out.flags.c_contiguous:  # a reshaped copy would be filled instead of ``out``
        raise ValueError("logistic_fill: out must be C-contiguous")
    x0 = np.ascontiguousarray(start, dtype=float).reshape(-1)
    _kernel("logistic_fill")(x0, out.reshape(out.shape[0], -1))


def dispatcher(name: str) -> Callable[..., Any]:
    """The compiled ``"ask"`` or ``"tell"``, or the ``"sanitized"`` helper (numba dispatchers),
    for compiled callers (:mod:`~swarmpc.optimizers.fused`)."""
    if name == "sanitized":
        _kernel("tell")
        return _compiled["sanitized"]
    return _kernel(name)


def ask(*arrays: Any) -> np.ndarray:
    """One CGWO ask after the initial batch, in one compiled pass; returns the new ϑ (A,).

    Arguments, in the order of :func:`ask_source`'s parameters: ``keys`` (A,), ``first`` the
    number of the first draw, ``leaders`` (A, 3, D) and ``leader_costs`` (A, 3),
    ``personal_best`` and ``positions`` (A, P, D), ``theta`` (A,), ``decay``, ``fitness``,
    ``personal_best_weight``, the boxes' ``lower``, ``upper`` and ``width`` (A, 1, D), the
    nudge table's ``starts`` and ``ends`` (of the logistic map), ``local``, ``radius``,
    ``batch`` and ``steps``.

    Steps ϑ by the guarded logistic map (``a = 2ϑ``, times ``decay`` = 1 - t/t_max unless it
    is -1.0), weighs the leaders (inverse fitness if ``fitness``, else equal), moves every
    wolf towards α, β, δ and its personal best with ``r1, r2`` = draws ``first …`` of each
    problem's key (:func:`~swarmpc.optimizers.splitmix64.uniforms` of shape (2, 4, P, D)), mixes
    the four moves with λ_p = ``personal_best_weight``, clips the mix into the box and writes
    it to rows 0 … P-1 of ``batch`` (A, P + P·C_max, D), C-contiguous; with ``steps`` =
    C_max > 0, wolf p's chaotic candidates (logistic map, ``"carrier"`` or ``local``) go to
    rows P + p·C_max + k. This is what :func:`~swarmpc.optimizers.cgwo_steps.cgwo_move` then
    :func:`~swarmpc.optimizers.cgwo_steps.chaotic_candidates` give.
    """
    theta_out: np.ndarray = _kernel("ask")(*arrays)
    return theta_out


def tell(*arrays: Any) -> tuple[np.ndarray, ...]:
    """CGWO's tell after an iteration, for problems that have a best point already.

    Arguments, in order: ``x`` (A, P·(1 + C_max), D) and ``costs`` (A, P·(1 + C_max)), the
    batch and its raw costs (NaN and ±inf count as +inf, the caller's array is left alone),
    ``keys`` (A,) and ``first_draw``: r3 of wolf p is draw ``first_draw + p`` of the problem's key
    (:func:`~swarmpc.optimizers.splitmix64.uniforms` of shape (P,)), ``threshold`` ξ_G, ``steps``
    C_max >= 1, ``personal_best`` (A, P, D) and costs (A, P), ``leaders`` (A, 3, D) and costs
    (A, 3), ``best_x`` (A, D) and ``best_cost`` (A,) the best so far. Returns new arrays:
    pack (A, P, D) and costs (A, P), personal bests (A, P, D) and costs (A, P), leaders
    (A, 3, D) and costs (A, 3), best points (A, D) and costs (A,), as the numpy path gives
    them (``sanitize``, ``Progress.record``, ``greedy_pick``, ``personal_bests``,
    ``select_leaders``).
    """
    result: tuple[np.ndarray, ...] = _kernel("tell")(*arrays)
    return result


# -- loop sources, compiled by _kernel -------------------------------------------------------
_FLOAT_MIN = sys.float_info.min
# Shifts of splitmix64.uniforms (module globals: numba freezes them into the code as uint64).
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_ONE = np.uint64(1)
_UNIT = 2.0**-53


def _uniform_source(key: Any, n: int) -> float:  # pragma: no cover - compiled by numba
    # splitmix64.uniforms for one draw, SplitMix64's output n from seed key (uint64 throughout:
    # numba would turn a mix of uint64 and int64 into float64).
    z = key + (np.uint64(n) + _ONE) * GAMMA
    z = (z ^ (z >> _S30)) * MIX1
    z = (z ^ (z >> _S27)) * MIX2
    z = z ^ (z >> _S31)
    return float(z >> _S11) * _UNIT


_uniform: Any = _uniform_source  # _kernel puts the compiled helpers here


def ask_source(
    keys: np.ndarray,
    first: int,
    leaders: np.ndarray,
    leader_costs: np.ndarray,
    personal_best: np.ndarray,
    positions: np.ndarray,
    theta: np.ndarray,
    decay: float,
    fitness: bool,
    personal_best_weight: float,
    lower: np.ndarray,
    upper: np.ndarray,
    width: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    local: bool,
    radius: float,
    batch: np.ndarray,
    steps: int,
) -> np.ndarray:  # pragma: no cover - compiled by numba
    A, P, D = positions.shape
    theta_out = np.empty(A)
    coefficients = np.empty(4)
    ratio = np.empty(3)
    mixed = np.empty(D)
    start = np.empty(D)
    chain = np.empty(D)
    second = 4 * P * D  # r2 follows all of r1: draws (2, 4, P, D) in C order
    for i in range(A):
        key = keys[i]
        # The chaotic parameter: ϑ stepped by the guarded logistic map, a = 2ϑ(·decay).
        x = theta[i]
        y = 4.0 * x * (1.0 - x)
        if not (y > LOWER and y < UPPER and y != x):
            y = min(max(np.mod(x + REINJECT_SHIFT, 1.0), LOWER), UPPER)
        theta_out[i] = y
        a = 2.0 * y
        if decay >= 0.0:
            a *= decay
        # cgwo_steps.leader_weights, then the coefficients of leader_mix.
        finite, f_min, largest = 0, math.inf, 0.0
        for j in range(3):
            c = leader_costs[i, j]
            if math.isfinite(c):
                finite += 1
                f_min = c if c < f_min else f_min
                largest = max(largest, abs(c))
        if not fitness or finite == 0:
            for j in range(3):
                coefficients[j] = (1.0 - personal_best_weight) * (1.0 / 3.0)
        else:
            shift = max(max(f_min, largest * WEIGHT_FLOOR), _FLOAT_MIN)
            for j in range(3):
                c = leader_costs[i, j]
                ratio[j] = shift / (c if f_min >= shift else c - f_min + shift)
            total = ratio[0] + ratio[1] + ratio[2]
            for j in range(3):
                coefficients[j] = (1.0 - personal_best_weight) * (ratio[j] / total)
        coefficients[3] = personal_best_weight
        for p in range(P):
            # The four encircling moves (gwo.encircle), mixed in the order of leader_mix.
            for d in range(D):
                mixed[d] = 0.0
            for target in range(4):
                weight = coefficients[target]
                n = first + (target * P + p) * D
                for d in range(D):
                    t = leaders[i, target, d] if target < 3 else personal_best[i, p, d]
                    step = (_uniform(key, n + d) * 2.0 - 1.0) * a
                    distance = abs(_uniform(key, second + n + d) * 2.0 * t - positions[i, p, d])
                    mixed[d] += weight * (t - step * distance)
            for d in range(D):
                lo, hi = lower[i, 0, d], upper[i, 0, d]
                x = mixed[d]
                x = x if x >= lo else lo  # np.maximum, then np.minimum
                batch[i, p, d] = x if x <= hi else hi
            if steps > 0:
                _search(i, p, P, lower, upper, width, starts, ends, local, radius, batch, steps,
                        start, chain)  # fmt: skip
    return theta_out


def _search_source(
    i: int,
    p: int,
    P: int,
    lower: np.ndarray,
    upper: np.ndarray,
    width: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    local: bool,
    radius: float,
    batch: np.ndarray,
    steps: int,
    start: np.ndarray,
    chain: np.ndarray,
) -> None:  # pragma: no cover - compiled by numba
    # Wolf p's chaotic candidates, rows P + p·steps + k of batch, from the clipped wolf in row p
    # (chaotic_candidates; start and chain are scratch of length D).
    D = batch.shape[2]
    # nudge: values inside a window (p - 1e-3, p + 1e-3) around a special point move to its
    # nearer end (chaos._out_of_windows; the windows are few, sorted and disjoint, so testing
    # each is cheaper than the lookup table of the numpy path, and vectorises).
    inside = False
    for d in range(D):
        c = (batch[i, p, d] - lower[i, 0, d]) / width[i, 0, d]
        start[d] = c
        for w in range(starts.shape[0]):
            inside |= (c > starts[w]) & (c < ends[w])
    if inside:
        for d in range(D):
            c = start[d]
            for w in range(starts.shape[0]):
                first, last = starts[w], ends[w]
                if c > first and c < last:
                    to_first = ((c - first < last - c) and first >= 0.0) or last > 1.0
                    start[d] = first if to_first else last
    for d in range(D):
        chain[d] = start[d]
    # As chaotic_iterates: the raw map over the wolf's D values (a loop the compiler
    # vectorises), the guard checked afterwards; where it would have fired, the wolf's
    # sequences are stepped again with it (the same values where it does not fire).
    row = P + p * steps
    clean = True
    for k in range(steps):
        for d in range(D):
            x = chain[d]
            y = 4.0 * x * (1.0 - x)
            clean &= (y > LOWER) & (y < UPPER) & (y != x)
            chain[d] = y
            batch[i, row + k, d] = y
    if not clean:
        for d in range(D):
            x = start[d]
            for k in range(steps):
                y = 4.0 * x * (1.0 - x)
                if not (y > LOWER and y < UPPER and y != x):
                    y = min(max(np.mod(x + REINJECT_SHIFT, 1.0), LOWER), UPPER)
                batch[i, row + k, d] = y
                x = y
    for k in range(steps):
        for d in range(D):
            y = batch[i, row + k, d]
            if local:
                lo, hi = lower[i, 0, d], upper[i, 0, d]
                v = (y * 2.0 - 1.0) * (radius * width[i, 0, d]) + batch[i, p, d]
                v = v if v >= lo else lo
                batch[i, row + k, d] = v if v <= hi else hi
            else:
                batch[i, row + k, d] = y * width[i, 0, d] + lower[i, 0, d]


_search: Any = _search_source


def _sanitized_source(costs: np.ndarray, f: np.ndarray) -> int:  # pragma: no cover - numba
    """``f`` = ``costs`` (B,) with NaN and ±inf as +inf (``sanitize``); returns the index of
    its first least value (``np.argmin``)."""
    first = 0
    for j in range(costs.shape[0]):
        c = costs[j]
        f[j] = c if math.isfinite(c) else math.inf
        if f[j] < f[first]:
            first = j
    return first


_sanitized: Any = _sanitized_source


def tell_source(
    x: np.ndarray,
    costs: np.ndarray,
    keys: np.ndarray,
    first_draw: int,
    threshold: float,
    steps: int,
    personal_best: np.ndarray,
    personal_best_costs: np.ndarray,
    leaders: np.ndarray,
    leader_costs: np.ndarray,
    best_x: np.ndarray,
    best_cost: np.ndarray,
) -> tuple[np.ndarray, ...]:  # pragma: no cover - compiled by numba
    A, P, D = personal_best.shape
    B = costs.shape[1]
    pack = np.empty((A, P, D))
    pack_f = np.empty((A, P))
    best = np.empty((A, P, D))
    best_f = np.empty((A, P))
    new_leaders = np.empty((A, 3, D))
    new_costs = np.empty((A, 3))
    new_x = np.empty((A, D))
    new_cost = np.empty(A)
    f = np.empty(B)
    top = np.empty(3, dtype=np.int64)
    top_f = np.empty(3)
    for i in range(A):
        # sanitize, then Progress.record: the first least cost, if better.
        first = _sanitized(costs[i], f)
        if f[first] < best_cost[i]:
            new_x[i] = x[i, first]
            new_cost[i] = f[first]
        else:
            new_x[i] = best_x[i]
            new_cost[i] = best_cost[i]
        for p in range(P):
            # greedy_pick: the first best chaotic candidate, taken if better and r3 < ξ_G.
            row = P + p * steps
            pick, pick_f = row, f[row]
            for k in range(1, steps):
                if f[row + k] < pick_f:
                    pick, pick_f = row + k, f[row + k]
            source, cost = p, f[p]
            if _uniform(keys[i], first_draw + p) < threshold and pick_f < cost:
                source, cost = pick, pick_f
            pack[i, p] = x[i, source]
            pack_f[i, p] = cost
            # personal_bests: only a strict improvement moves it.
            if cost < personal_best_costs[i, p]:
                best[i, p] = x[i, source]
                best_f[i, p] = cost
            else:
                best[i, p] = personal_best[i, p]
                best_f[i, p] = personal_best_costs[i, p]
        # select_leaders: the first three of a stable sort of (leaders, pack) by cost; a later
        # entry displaces an earlier one only if strictly better.
        count = 0
        for j in range(3 + P):
            cost = leader_costs[i, j] if j < 3 else pack_f[i, j - 3]
            slot = count
            while slot > 0 and cost < top_f[slot - 1]:
                slot -= 1
            if slot < 3:
                for s in range(min(count, 2), slot, -1):
                    top[s], top_f[s] = top[s - 1], top_f[s - 1]
                top[slot], top_f[slot] = j, cost
                count = min(count + 1, 3)
        for s in range(3):
            j = top[s]
            new_leaders[i, s] = leaders[i, j] if j < 3 else pack[i, j - 3]
            new_costs[i, s] = top_f[s]
    return pack, pack_f, best, best_f, new_leaders, new_costs, new_x, new_cost
