"""Which other UAVs enter a local problem's separation, and their half-planes, in one pass.

:meth:`Agent._remember <swarmpc.control.agent.Agent>` asks, for every UAV at every step, which
of the others held can come within reach (:meth:`swarmpc.cost.separation.SeparationReach.near`)
and then the separating half-planes against those
(:func:`swarmpc.control.safety.separating_planes`). Both are a few array operations on
``(M, H)`` arrays, and at N = 100 they were a third of the Python of a step. :func:`near_planes`
does the same arithmetic, in the same order, in one compiled loop (numba, when installed and the
problem is large enough to pay for the call): a row stops at its first step within reach, and
the distances are computed once for both. The results are the same bits as the array form
(``tests/test_near_planes.py``); :func:`near_planes_numpy` is that form.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from swarmpc.control import safety
from swarmpc.core.jit import njit, numba_available

__all__ = ["COMPILED_MIN_ROWS", "near_planes", "near_planes_numpy"]

COMPILED_MIN_ROWS = 4
"""Fewest others for which the compiled loop runs (below it the array form is as fast, and a
run with few UAVs need not load the compiled code)."""


def near_planes_numpy(
    own: np.ndarray,
    tracks: np.ndarray,
    now_gap: np.ndarray,
    limit: np.ndarray,
    keepout: np.ndarray,
    share: np.ndarray,
    right_hand: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The array form of :func:`near_planes` (the definition)."""
    gap = tracks - own
    dist = np.hypot(gap[..., 0], gap[..., 1])
    chosen = np.any(dist < limit, axis=-1)
    near = np.ascontiguousarray(tracks[chosen])
    planes = safety.separating_planes(own, near, keepout[chosen], share[chosen], now_gap[chosen],
                                      right_hand)  # fmt: skip
    return chosen, planes


def _loop_source(
    own: np.ndarray,
    tracks: np.ndarray,
    now_gap: np.ndarray,
    limit: np.ndarray,
    keepout: np.ndarray,
    share: np.ndarray,
    right_hand: float,
    blend_speed: float,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled by numba; checked in tests
    """:func:`near_planes_numpy`, one row after the other (the same operations per element)."""
    m_all, h = tracks.shape[0], tracks.shape[1]
    chosen = np.zeros(m_all, dtype=np.bool_)
    count = 0
    for m in range(m_all):
        for k in range(h):
            dist = math.hypot(tracks[m, k, 0] - own[k, 0], tracks[m, k, 1] - own[k, 1])
            if dist < limit[m, k]:
                chosen[m] = True
                count += 1
                break
    planes = np.zeros((count, h, 3))
    row = 0
    for m in range(m_all):
        if not chosen[m]:
            continue
        keep = keepout[m]
        if keep > 0.0:  # else no constraint: the row stays [0, 0, 0]
            tx, ty = now_gap[m, 0], now_gap[m, 1]
            tie_len = math.hypot(tx, ty)
            if tie_len > 0.0:
                tx, ty = tx / tie_len, ty / tie_len
            else:
                tx, ty = 1.0, 0.0
            w = share[m]
            for k in range(h):
                gx = tracks[m, k, 0] - own[k, 0]
                gy = tracks[m, k, 1] - own[k, 1]
                dist = math.hypot(gx, gy)
                if dist > 1e-9:
                    nx, ny = gx / dist, gy / dist
                else:
                    nx, ny = tx, ty
                along = dist
                if dist < keep and right_hand > 0.0 and h > 1:
                    # A conflict: the normal along the miss vector, biased to the right.
                    j = k if k < h - 1 else k - 1
                    vx = (tracks[m, j + 1, 0] - own[j + 1, 0]) - (tracks[m, j, 0] - own[j, 0])
                    vy = (tracks[m, j + 1, 1] - own[j + 1, 1]) - (tracks[m, j, 1] - own[j, 1])
                    speed = math.hypot(vx, vy)
                    if speed > 1e-9:
                        ux, uy = vx / speed, vy / speed
                        ahead = gx * ux + gy * uy
                        bias = right_hand * keep
                        mx = (gx - ahead * ux) + bias * uy
                        my = (gy - ahead * uy) - bias * ux
                        miss = math.hypot(mx, my)
                        if miss > 1e-9:
                            lam = min(speed / (blend_speed * keep), 1.0)
                            bx = (1.0 - lam) * nx + lam * (mx / miss)
                            by = (1.0 - lam) * ny + lam * (my / miss)
                            blend = math.hypot(bx, by)
                            if blend > 1e-9:
                                nx, ny = bx / blend, by / blend
                                along = nx * gx + ny * gy
                planes[row, k, 0] = nx
                planes[row, k, 1] = ny
                planes[row, k, 2] = (nx * own[k, 0] + ny * own[k, 1]) + w * (along - keep)
        row += 1
    return chosen, planes


_compiled: Callable[..., Any] | None = None


def _loop() -> Callable[..., Any]:
    global _compiled
    if _compiled is None:
        _compiled = njit(_loop_source)
    return _compiled


def near_planes(
    own: np.ndarray,
    tracks: np.ndarray,
    now_gap: np.ndarray,
    limit: np.ndarray,
    keepout: np.ndarray,
    share: np.ndarray,
    compiled: bool | None = None,
    right_hand: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The others within reach and the separation constraint against each.

    Parameters
    ----------
    own
        p̂_i(1..H), this UAV's estimated path, ``(H, 2)`` m.
    tracks
        p̂_m(1..H), the estimated paths of the M others held, ``(M, H, 2)`` m.
    now_gap
        The others' positions now minus this UAV's, ``(M, 2)`` m.
    limit
        The reach of each other at each step, ``(M, H)`` m: other m enters when its path
        comes closer than ``limit[m, k]`` at some step k (``SeparationReach.near``).
    keepout, share
        Keep-out distance d_m (m; 0: no constraint) and this UAV's share of the slack, ``(M,)``.
    compiled
        Run the compiled loop (None: when numba is installed and M ≥ :data:`COMPILED_MIN_ROWS`).
    right_hand
        The right-hand rule's bias of a conflict's miss vector, a fraction of the keep-out
        (:func:`~swarmpc.control.safety.separating_planes`; 0: plain normals).

    Returns
    -------
    chosen
        ``(M,)`` bool, the others that enter.
    planes
        ``(C, H, 3)`` [n_x, n_y, b] of the C chosen, as
        :func:`swarmpc.control.safety.separating_planes`.
    """
    if compiled is None:
        compiled = tracks.shape[0] >= COMPILED_MIN_ROWS and numba_available()
    if not compiled:
        return near_planes_numpy(own, tracks, now_gap, limit, keepout, share, right_hand)
    f = np.float64
    chosen, planes = _loop()(
        np.ascontiguousarray(own, f), np.ascontiguousarray(tracks, f),
        np.ascontiguousarray(now_gap, f), np.ascontiguousarray(limit, f),
        np.ascontiguousarray(keepout, f), np.ascontiguousarray(share, f),
        float(right_hand), safety.RIGHT_HAND_SPEED,
    )  # fmt: skip
    return chosen, planes
