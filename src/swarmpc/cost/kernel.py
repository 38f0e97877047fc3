"""Compiled cost kernel: the Euler rollout and every term of J_i fused in one loop (numba).

The numpy path (:mod:`swarmpc.cost.terms`, :meth:`swarmpc.core.model.UAVModel.rollout_positions`)
is the
reference; this kernel computes the same cost to 1e-12 (tested) about twice as fast on the
batched problems of a closed-loop step, because it makes no temporary arrays. It is used when
``mpc.kernel`` is ``"numba"``, or ``"auto"`` with numba installed and the Euler integrator.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmpc.core.model import UAVModel
from swarmpc.cost.terms import (
    NO_FLY_INSIDE_PENALTY,
    AngleTerm,
    CostFunction,
    DistanceTerm,
    EffortTerm,
    LocalData,
    NoFlyTerm,
    RateTerm,
    TerminalTerm,
    TrackingTerm,
)

__all__ = [
    "PARALLEL_MIN_ROWS",
    "KernelCost",
    "kernel_threads",
    "numba_available",
    "resolve_kernel",
    "set_kernel_threads",
]

# Indices into the parameter vector of the kernel.
_P = (
    "dt v_min v_max w_distance w_angle w_tracking w_no_fly w_effort w_rate w_terminal "
    "inv_sd2 inv_sb2 inv_sp2 band_d band_b accel_max yaw_max accel_range yaw_range"
).split()


def numba_available() -> bool:
    """Whether numba can be imported."""
    return importlib.util.find_spec("numba") is not None


def resolve_kernel(requested: str, integrator: str) -> str:
    """``"numpy"`` or ``"numba"`` for a scenario's ``mpc.kernel`` and ``mpc.integrator``."""
    if requested == "numpy":
        return "numpy"
    if requested == "numba":
        if not numba_available():
            from swarmpc.errors import ScenarioError

            raise ScenarioError("mpc.kernel", "numba", "numba installed (pip install numba)")
        if integrator != "euler":
            from swarmpc.errors import ScenarioError

            raise ScenarioError(
                "mpc.kernel", "numba", "mpc.integrator = 'euler' (rk4 runs on numpy)"
            )
        return "numba"
    return "numba" if numba_available() and integrator == "euler" else "numpy"


def _row_source(
    a: int, b: int, arrays: tuple[np.ndarray, ...], p: np.ndarray, big: float
) -> float:  # pragma: no cover - compiled by numba; checked against the numpy path in tests
    """J of candidate b of agent a (one row): the Euler rollout and every term, fused.

    ``arrays`` = (z0, x, nbp, mask, dd, phic, phis, target, inv_n, prev, zc, zr, zs), see
    :meth:`KernelCost.objective`; ``p`` the parameter vector (``_P``), ``big`` the penalty M.
    """
    z0, x, nbp, mask, dd, phic, phis, target, inv_n, prev, zc, zr, zs = arrays
    horizon = x.shape[2] // 2
    n_nb = nbp.shape[1]
    n_zones = zr.shape[0]
    dt, v_min, v_max = p[0], p[1], p[2]
    w1, w2, w3, w4, wu, wr, wt = p[3], p[4], p[5], p[6], p[7], p[8], p[9]
    inv_sd2, inv_sb2, inv_sp2 = p[10], p[11], p[12]
    band_d, band_b = p[13], p[14]
    a_max, y_max, a_rng, y_rng = p[15], p[16], p[17], p[18]
    px = z0[a, 0]
    py = z0[a, 1]
    th = z0[a, 2]
    v = z0[a, 3]
    # cos and sin of the heading, carried from step to step: the no-fly term of step k and the
    # position update of step k + 1 use the same heading.
    cth = math.cos(th)
    sth = math.sin(th)
    total = 0.0
    f3 = 0.0
    prev_a = prev[a, 0]
    prev_w = prev[a, 1]
    for k in range(horizon):
        acc = x[a, b, k]
        om = x[a, b, horizon + k]
        step = dt * v
        px += step * cth
        py += step * sth
        th += dt * om
        cth = math.cos(th)
        sth = math.sin(th)
        v = min(max(v + dt * acc, v_min), v_max)
        if w1 != 0.0 or w2 != 0.0:
            f1 = 0.0
            f2 = 0.0
            for j in range(n_nb):
                if mask[a, j] == 0.0:
                    continue
                dx = nbp[a, j, k, 0] - px
                dy = nbp[a, j, k, 1] - py
                e = math.sqrt(dx * dx + dy * dy) - dd[a, j]
                if band_d != 0.0:
                    e = max(abs(e) - band_d, 0.0)
                f1 += mask[a, j] * e * e
                c = phic[a, j, k]
                s = phis[a, j, k]
                g = math.atan2(dy * c - dx * s, dx * c + dy * s)
                if band_b != 0.0:
                    g = max(abs(g) - band_b, 0.0)
                f2 += mask[a, j] * g * g
            total += w1 * f1 * inv_sd2 + w2 * f2 * inv_sb2
        ex = px * inv_n[a] - target[a, k, 0]
        ey = py * inv_n[a] - target[a, k, 1]
        f3 = (ex * ex + ey * ey) * inv_sp2
        total += w3 * f3
        if w4 != 0.0:
            for z in range(n_zones):
                zx = zc[z, 0] - px
                zy = zc[z, 1] - py
                d = math.sqrt(zx * zx + zy * zy)
                if d <= zr[z]:
                    total += w4 * big
                elif d < zs[z]:
                    cos_sigma = (zx * cth + zy * sth) / d
                    if cos_sigma > 0.0:
                        gap = max(d - zr[z], 1e-9 * zr[z])
                        total += w4 * min(cos_sigma * (zs[z] - d) / gap, big)
        if wu != 0.0:
            ua = acc / a_max
            uw = om / y_max
            total += wu * (ua * ua + uw * uw)
        if wr != 0.0:
            da = (acc - prev_a) / a_rng
            dw = (om - prev_w) / y_rng
            total += wr * (da * da + dw * dw)
        prev_a = acc
        prev_w = om
    total += wt * f3
    return total if math.isfinite(total) else math.inf


def _kernel_source(
    arrays: tuple[np.ndarray, ...], p: np.ndarray, big: float, out: np.ndarray
) -> None:  # pragma: no cover - compiled by numba; checked against the numpy path in tests
    """``out[a, b]`` = J of every row (``arrays[1]`` is X (A, B, 2H)), one after the other."""
    n_cand = arrays[1].shape[1]
    for r in range(out.size):
        out[r // n_cand, r % n_cand] = _row(r // n_cand, r % n_cand, arrays, p, big)


def _parallel_source(
    arrays: tuple[np.ndarray, ...], p: np.ndarray, big: float, out: np.ndarray
) -> None:  # pragma: no cover - compiled by numba; checked against the serial kernel in tests
    """:func:`_kernel_source` with the rows shared among numba's threads (same bits: each row
    is computed by the same code, alone)."""
    n_cand = arrays[1].shape[1]
    for r in _prange(out.size):
        out[r // n_cand, r % n_cand] = _row(r // n_cand, r % n_cand, arrays, p, big)


# Rows per call from which the parallel kernel is used (below it, starting the threads costs
# more than they save).
PARALLEL_MIN_ROWS = 64

_prange: Any = range  # numba.prange once numba is loaded (the parallel kernel's loop)
_row: Any = None  # the compiled _row_source, called by both kernels
_compiled: tuple[Callable[..., None], Callable[..., None]] | None = None
# One parallel kernel at a time: a call that finds the lock taken (another Python thread is in
# the parallel kernel) runs the serial one rather than oversubscribe the cores.
_parallel_lock = threading.Lock()
# The process that started numba's threads. GNU OpenMP (numba's "omp" layer) cannot be used in
# a process forked from one that started it (numba terminates the child), so a forked child (a
# worker of a process pool, say) leaves numba's threads alone and runs the serial kernel.
_threads_pid: int | None = None


def _own_threads() -> bool:
    """Whether this process may use numba's threads (it is not a fork of one that started them)."""
    global _threads_pid  # the pid of the process, not state that changes results
    pid = os.getpid()
    if _threads_pid is None:
        # Threads already started by other code, maybe in a parent before a fork: to be safe,
        # stay serial. (numba's flag is private, hence the getattr.)
        layer = sys.modules.get("numba.np.ufunc.parallel")
        if getattr(layer, "_is_initialized", False):
            return False
        _threads_pid = pid
    return _threads_pid == pid


def _kernels() -> tuple[Callable[..., None], Callable[..., None]]:
    """The serial and the parallel kernel, compiled on first use (and cached on disk)."""
    global _compiled, _row, _prange  # a cache of compiled code, not state that changes results
    if _compiled is None:
        import numba

        _prange = numba.prange
        _row = numba.njit(cache=True, nogil=True)(_row_source)
        _compiled = (
            numba.njit(cache=True, nogil=True)(_kernel_source),
            numba.njit(cache=True, nogil=True, parallel=True)(_parallel_source),
        )
    return _compiled


def kernel_threads() -> int:
    """Threads the parallel kernel uses: numba's current setting, or 1 without numba, on numba's
    ``workqueue`` threading layer, or in a process forked from one that started numba's threads
    (or where other code started them before swarmpc did: that cannot be told from a fork).

    The parallel kernel needs the ``omp`` (GNU OpenMP, ``libgomp``) or ``tbb`` layer: on
    ``workqueue`` starting the threads costs more than they save at these batch sizes (measured
    2-4 times slower than the serial kernel below 1000 rows on the 2-core development machine).
    """
    if not numba_available() or not _own_threads():
        return 1
    try:
        import numba

        threads = int(numba.get_num_threads())
        return 1 if numba.threading_layer() == "workqueue" else threads
    except Exception:  # no threading layer could start (e.g. a bad NUMBA_THREADING_LAYER)
        return 1


def set_kernel_threads(threads: int | None) -> int:
    """Set the threads of the parallel kernel (None: all numba may use); returns the threads
    the kernel will use (:func:`kernel_threads`).

    A process-wide setting of numba (like ``OMP_NUM_THREADS``); it never changes results,
    which are bit-identical for any number of threads. Without numba, or in a process forked
    from one that started numba's threads, it does nothing and returns 1.
    """
    if not numba_available() or not _own_threads():
        return 1
    import numba

    limit = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    n = limit if threads is None else max(1, min(int(threads), limit))
    try:
        numba.set_num_threads(n)
    except Exception:  # no threading layer could start: the serial kernel runs
        return 1
    return kernel_threads()


def _run(args: Sequence[Any], rows: int, threads: int) -> None:
    """Call the parallel kernel if it pays and no other thread is in it, else the serial one."""
    serial, parallel = _kernels()
    if (
        threads > 1
        and rows >= PARALLEL_MIN_ROWS
        and _own_threads()
        and _parallel_lock.acquire(blocking=False)
    ):
        try:
            parallel(*args)
        finally:
            _parallel_lock.release()
    else:
        serial(*args)


@dataclass(frozen=True)
class KernelCost:
    """The parameters of a standard :class:`~swarmpc.cost.terms.CostFunction` for the kernel."""

    params: np.ndarray
    zone_centers: np.ndarray
    zone_radii: np.ndarray
    zone_safe: np.ndarray

    @classmethod
    def from_cost(cls, model: UAVModel, cost: CostFunction) -> KernelCost | None:
        """Extract the parameters, or None if the cost has a term the kernel does not know."""
        values: dict[str, float] = dict.fromkeys(_P, 0.0)
        values.update(dt=model.dt, v_min=model.speed_min, v_max=model.speed_max)
        values.update(inv_sd2=1.0, inv_sb2=1.0, inv_sp2=1.0, accel_max=1.0, yaw_max=1.0)
        values.update(accel_range=1.0, yaw_range=1.0)
        zones = None
        tracking_scale: float | None = None
        for term in cost.terms:
            w = float(cost.weights[term.name])
            if isinstance(term, DistanceTerm):
                values.update(w_distance=w, inv_sd2=1.0 / term.scale**2, band_d=term.band)
            elif isinstance(term, AngleTerm):
                values.update(w_angle=w, inv_sb2=1.0 / term.scale**2, band_b=term.band)
            elif isinstance(term, TrackingTerm | TerminalTerm):
                if tracking_scale is not None and tracking_scale != term.scale:
                    return None  # the kernel shares one scale between the two
                tracking_scale = term.scale
                key = "w_tracking" if isinstance(term, TrackingTerm) else "w_terminal"
                values.update({key: w, "inv_sp2": 1.0 / term.scale**2})
            elif isinstance(term, NoFlyTerm):
                values.update(w_no_fly=w)
                zones = term.zones
            elif isinstance(term, EffortTerm):
                values.update(w_effort=w, accel_max=term.accel_max, yaw_max=term.yaw_rate_max)
            elif isinstance(term, RateTerm):
                values.update(w_rate=w, accel_range=term.accel_range, yaw_range=term.yaw_rate_range)
            else:
                return None
        if zones is None or len(zones) == 0:
            centers, radii, safe = np.zeros((0, 2)), np.zeros(0), np.zeros(0)
            values["w_no_fly"] = 0.0
        else:
            centers, radii, safe = zones.centers, zones.radii, zones.safe_radii
        return cls(
            np.array([values[k] for k in _P], dtype=float),
            np.ascontiguousarray(centers, dtype=float),
            np.ascontiguousarray(radii, dtype=float),
            np.ascontiguousarray(safe, dtype=float),
        )

    def objective(self, states: np.ndarray, data: LocalData) -> Callable[[np.ndarray], np.ndarray]:
        """``f(X (A, B, 2H)) -> (A, B)`` for stacked agents ``states (A, 4)``, ``data`` (A, ...)."""
        threads = kernel_threads()
        n_agents = states.shape[0]
        phi = data.reference_heading[:, None, :] + data.desired_bearing[:, :, None]
        inv_n = np.full(n_agents, 1.0 / data.n_uavs)
        target = data.reference_position - data.others_position_sum * inv_n[:, None, None]
        prepared: Sequence[Any] = (
            np.ascontiguousarray(states, dtype=float),
            np.ascontiguousarray(data.neighbour_positions, dtype=float),
            np.ascontiguousarray(data.neighbour_mask, dtype=float),
            np.ascontiguousarray(data.desired_distance, dtype=float),
            np.cos(phi),
            np.sin(phi),
            np.ascontiguousarray(target),
            inv_n,
            np.ascontiguousarray(data.previous_control, dtype=float),
        )
        z0, nbp, mask, dd, phic, phis, tgt, inv, prev = prepared
        zones = (self.zone_centers, self.zone_radii, self.zone_safe)

        def objective(x: np.ndarray) -> np.ndarray:
            x = np.ascontiguousarray(x, dtype=float)
            out = np.empty(x.shape[:2])
            arrays = (z0, x, nbp, mask, dd, phic, phis, tgt, inv, prev, *zones)
            args = (arrays, self.params, NO_FLY_INSIDE_PENALTY, out)
            _run(args, out.size, threads)
            return out

        return objective
