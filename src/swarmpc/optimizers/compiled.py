"""Compiled CGWO steps (numba): the encircling moves and the clip plus chaotic search.

The numpy steps (:func:`~swarmpc.optimizers.gwo.encircle`,
:func:`~swarmpc.optimizers.cgwo_steps.chaotic_candidates` with the guards of
:mod:`~swarmpc.optimizers.chaos_maps` and :func:`~swarmpc.optimizers.chaos.nudge`) are the
reference. These loops perform the same IEEE operations in the same order on each element
(no fused multiply-add: numba does not contract without fast-math), so they give the same bits,
which the tests check on random and adversarial inputs. They exist because a CGWO round is about
a hundred small array operations over (A, P, D) = (3, 30, 20): numpy's per-call cost and the
temporaries dominate, and the two loops replace some forty of them. Only the logistic map (the
default, and the paper's) is compiled; the other maps use numpy.

Used when numba is installed, unless switched off with ``SWARMPC_OPTIMIZER_KERNEL=numpy`` (or by
tests through :func:`use_compiled`). The leader mix (a BLAS product) and all random draws stay
in numpy. The loops themselves are in :mod:`.compiled_loops`; numba compiles them on first use
and caches the machine code next to that module.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from swarmpc.optimizers import compiled_loops

__all__ = [
    "available",
    "enabled",
    "encircle_moves",
    "search_from_mix",
    "tell",
    "use_compiled",
]

_switch: bool | None = None
_environment: bool | None = None


def available() -> bool:
    """Whether numba can be imported."""
    return importlib.util.find_spec("numba") is not None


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
    global _switch  # a switch between two paths that give the same bits
    previous = _switch
    _switch = on and available()
    try:
        yield
    finally:
        _switch = previous


_compiled: dict[str, Callable[..., Any]] = {}


def _kernel(name: str) -> Callable[..., Any]:
    kernel = _compiled.get(name)
    if kernel is None:
        import numba

        source: Callable[..., Any] = getattr(compiled_loops, f"{name}_source")
        kernel = _compiled[name] = numba.njit(cache=True, nogil=True)(source)
    return kernel


def encircle_moves(
    r: np.ndarray,
    leaders: np.ndarray,
    leader_costs: np.ndarray,
    personal_best: np.ndarray,
    positions: np.ndarray,
    theta: np.ndarray,
    decay: float | None,
    fitness: bool,
    personal_best_weight: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step ϑ, weigh the leaders and compute CGWO's four encircling moves of every wolf.

    ϑ (A,) is stepped by the guarded logistic map, giving ``a = 2ϑ`` (times ``decay``,
    (1 - t/t_max), unless ``None``). ``r`` (A, 2, 4, P, D) holds r1, r2; targets are α, β, δ
    (``leaders`` (A, 3, D), costs (A, 3)) and the wolf's ``personal_best`` (A, P, D);
    ``positions`` (A, P, D). Returns the new ϑ (A,), the mixing coefficients (A, 1, 4) of
    :func:`~swarmpc.optimizers.cgwo_steps.mix_coefficients` (``fitness``: inverse-fitness
    weights, else equal) and the moves (A, 4, P·D): the values of the numpy steps.
    """
    A, P, D = positions.shape
    theta_out = np.empty(A)
    coefficients = np.empty((A, 1, 4))
    moves = np.empty((A, 4, P * D))
    _kernel("encircle")(
        r,
        leaders,
        leader_costs,
        personal_best,
        positions,
        theta,
        -1.0 if decay is None else decay,
        fitness,
        personal_best_weight,
        theta_out,
        coefficients,
        moves,
    )
    return theta_out, coefficients, moves


def search_from_mix(
    mixed: np.ndarray,
    box: Any,
    avoid: Any,
    local: bool,
    radius: float,
    batch: np.ndarray,
    steps: int,
) -> None:
    """Clip the mixed moves and run the logistic chaotic search from the clipped wolves.

    ``mixed`` (A, 1, P·D) are the leader mixes; the clipped wolves go to rows 0 .. P-1 of
    ``batch`` (A, P·(1 + C_max), D), C-contiguous, and wolf p's C_max = ``steps`` candidates to
    rows P + p·C_max + k, as :func:`~swarmpc.optimizers.box.clip_into` then
    :func:`~swarmpc.optimizers.cgwo_steps.chaotic_candidates` would give. ``box`` has arrays
    (A, 1, D); ``avoid`` is the nudge table of the logistic map.
    """
    _kernel("search")(
        mixed,
        np.ascontiguousarray(box.lower[:, 0, :]),
        np.ascontiguousarray(box.upper[:, 0, :]),
        np.ascontiguousarray(box.width[:, 0, :]),
        avoid.codes,
        avoid.targets,
        avoid.starts,
        avoid.ends,
        local,
        radius,
        batch,
        steps,
    )


def tell(
    x: np.ndarray,
    costs: np.ndarray,
    draws: np.ndarray,
    threshold: float,
    steps: int,
    personal_best: np.ndarray,
    personal_best_costs: np.ndarray,
    leaders: np.ndarray,
    leader_costs: np.ndarray,
    best_x: np.ndarray,
    best_cost: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """CGWO's tell after an iteration, for problems that have a best point already.

    ``x`` (A, P·(1 + C_max), D) and ``costs`` (A, P·(1 + C_max)) are the batch and its raw costs
    (NaN and ±inf count as +inf), ``draws`` r3 (A, P), C_max = ``steps`` >= 1, ``best_x`` (A, D)
    and ``best_cost`` (A,) the best so far. Returns new arrays: pack (A, P, D) and costs (A, P),
    personal bests (A, P, D) and costs (A, P), leaders (A, 3, D) and costs (A, 3), best points
    (A, D) and costs (A,): the values of the numpy path (``sanitize_batch``,
    ``BatchProgress.record``, ``greedy_pick``, ``personal_bests``, ``select_leaders``).
    """
    result: tuple[np.ndarray, ...] = _kernel("tell")(
        x,
        costs,
        draws,
        threshold,
        steps,
        personal_best,
        personal_best_costs,
        leaders,
        leader_costs,
        best_x,
        best_cost,
    )
    return result
