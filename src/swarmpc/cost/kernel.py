"""Compiled cost kernel: the Euler rollout and every registered term of J_i fused in one pass.

The numpy terms (:mod:`swarmpc.cost.terms`) are the reference; this kernel computes the same
cost to 1e-12 (``tests/cost/test_terms_generic.py`` checks every registered term) several
times as fast on the batched problems of a closed-loop step: it makes no temporary arrays and
its loops over the candidates are SIMD code (:mod:`swarmpc.cost.kernel_loops`). This module
sets the kernel up (its named records, from a :class:`CostFunction`) and runs it (serial, or
on numba's threads when that pays).
It is used when ``mpc.kernel`` is ``"numba"``, or ``"auto"`` with numba installed and the
Euler integrator. A cost holding a term kind the kernel does not implement is refused at
set-up (:class:`KernelUnsupported`), never run on numpy behind the user's back.

Parameters reach the compiled code as two named tuples: :class:`KernelParams` (weights and
scales, fixed for a run) and :class:`KernelData` (the stacked problems of one call).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from swarmpc.core.jit import numba_available
from swarmpc.core.model import UAVModel
from swarmpc.cost import kernel_loops
from swarmpc.cost.base import CostFunction, LocalData
from swarmpc.cost.formation_terms import slot_targets
from swarmpc.cost.no_fly import NO_FLY_INSIDE_PENALTY, NoFlyTerm
from swarmpc.cost.serial_or_parallel import Pace
from swarmpc.cost.terms import TERMS  # every registered kind
from swarmpc.cost.tracking import size_factor
from swarmpc.cost.zone_shapes import ZoneArrays, zone_arrays
from swarmpc.errors import SwarmpcError

__all__ = [
    "KERNEL_TERMS",
    "PARALLEL_MIN_WORK",
    "FusedKernel",
    "KernelCost",
    "KernelData",
    "KernelObjective",
    "KernelParams",
    "KernelUnsupported",
    "kernel_threads",
    "numba_available",
    "resolve_kernel",
    "set_kernel_threads",
]


class KernelUnsupported(SwarmpcError, ValueError):
    """The cost holds a term kind the compiled kernel does not implement."""


class KernelParams(NamedTuple):
    """Weights, scales and model constants of one cost, by name (floats; one int)."""

    dt: float
    v_min: float
    v_max: float
    w_distance: float
    w_angle: float
    w_tracking: float
    w_terminal: float
    w_no_fly: float
    w_effort: float
    w_rate: float
    w_slot: float
    w_separation: float
    inv_sd2: float  # 1/s_d²
    inv_sb2: float  # 1/s_β²
    inv_sp2: float  # 1/s_p² of the tracking term
    inv_st2: float  # 1/s_p² of the terminal term
    inv_so2: float  # 1/s_o² of the slot term
    band_d: float
    band_b: float
    accel_max: float
    yaw_max: float
    accel_range: float
    yaw_range: float
    inv_min_sep: float  # 1/d_min of the separation term
    big: float  # the inside penalty M
    depth_gain: float  # growth of the inside penalty with depth
    separation_steps: int  # the separation constraint's look-ahead L (cost/constraints.py)
    zone_margin: float  # the zone constraint keeps this much beyond each zone's radius (m)


class KernelData(NamedTuple):
    """The stacked problems of one call (A agents, B candidates, J neighbours, M others)."""

    z0: np.ndarray  # (A, 4) measured states
    x: np.ndarray  # (A, D, B) decision vectors, D = 2 ceil(H/block), candidates last
    block: int  # move blocking: decision k // block drives step k
    nbp: np.ndarray  # (A, J, H, 2) estimated neighbour positions
    mask: np.ndarray  # (A, J) neighbour mask
    dd: np.ndarray  # (A, J) desired distances
    phic: np.ndarray  # (A, J, H) cos(θ_ref + β_des)
    phis: np.ndarray  # (A, J, H) sin(θ_ref + β_des)
    target: np.ndarray  # (A, H, 2) r_p − Σ others / N
    inv_n: np.ndarray  # (A,) 1/N
    size: np.ndarray  # (A,) N/3, the tracking pull's size factor
    slot_target: np.ndarray  # (A, H, 2) Σ others / N + R(θ_ref) o_i
    slot_gain: np.ndarray  # (A,) 1 − 1/N
    others: np.ndarray  # (A, M, H, 2) other UAVs within reach
    others_mask: np.ndarray  # (A, M)
    planes: np.ndarray  # (A, M, H, 3) the separation constraint's half-planes [n_x, n_y, b]
    prev: np.ndarray  # (A, 2) previous control
    # The zones (cost/zone_shapes.py's ZoneArrays, flat: numba's parallel loops take no
    # nested records).
    zc: np.ndarray  # (Z, 2) zone centres (a polygon's bounding-box centre)
    zr: np.ndarray  # (Z,) zone radii (a polygon's equivalent radius)
    zs: np.ndarray  # (Z,) safe radii
    zv: np.ndarray  # (Z, 2) velocities
    pv: np.ndarray  # (Z, V, 2) polygon vertices, padded
    pn: np.ndarray  # (Z,) int64 vertex counts (0: a circle)
    zb: np.ndarray  # (Z,) radius around zc holding the zone
    zt: np.ndarray  # (A, H) time of each predicted step (moving zones)


_KERNEL_PARAMS: dict[str, Callable[[Any, float], dict[str, float]]] = {
    "distance": lambda t, w: dict(w_distance=w, inv_sd2=1.0 / t.scale**2, band_d=t.band),
    "angle": lambda t, w: dict(w_angle=w, inv_sb2=1.0 / t.scale**2, band_b=t.band),
    "tracking": lambda t, w: dict(w_tracking=w, inv_sp2=1.0 / (t.scale * t.scale)),
    "terminal": lambda t, w: dict(w_terminal=w, inv_st2=1.0 / (t.scale * t.scale)),
    "no_fly": lambda t, w: dict(w_no_fly=w, depth_gain=t.zones.depth_gain),
    "effort": lambda t, w: dict(w_effort=w, accel_max=t.accel_max, yaw_max=t.yaw_rate_max),
    "rate": lambda t, w: dict(w_rate=w, accel_range=t.accel_range, yaw_range=t.yaw_rate_range),
    "slot": lambda t, w: dict(w_slot=w, inv_so2=1.0 / (t.scale * t.scale)),
    "separation": lambda t, w: (
        dict(w_separation=w, inv_min_sep=1.0 / t.min_distance) if t.min_distance > 0.0 else {}
    ),
}
"""The kernel's parameters of each term kind, by its registered name (:data:`TERMS`)."""

KERNEL_TERMS = tuple(TERMS[name] for name in _KERNEL_PARAMS)
"""Term kinds the kernel implements (the generic test checks it covers every registered one)."""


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


# Work per call (candidates × horizon steps) from which the parallel kernel is used. Below it
# the threads save too little to pay for their risk: on the 2-core machines of the benchmarks,
# Example 1 (540 candidates × 10 steps a call, about 0.3 ms) ran as fast on one thread as on two
# when idle, and 10-25 % slower on two with another run or a busy process alongside
# (CHANGELOG), while a 100-UAV grid (18 000 × 40) ran 24 % faster on two. The fused
# solve (one call for a whole solve, 31 rounds) counts the work of all its rounds: Example 1's
# three problems, 167 000 candidate-steps and about 4 ms a step, run 1.5 times as fast on two
# threads (two problems on one, one on the other).
PARALLEL_MIN_WORK = 50_000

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
        # GNU OpenMP's threads spin at a barrier by default (about 0.3 ms) before sleeping:
        # between two solves of a closed-loop step that burnt a second core for nothing
        # (Example 1: 5.1 s of CPU for 3.2 s of wall time, 3.9 s with the passive policy and
        # the same wall time). A policy set by the user is kept; it is read once, when numba
        # starts its threads, which comes after this.
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
        _threads_pid = pid
    return _threads_pid == pid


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


def _layout(value: Any) -> Any:
    """What numba's type of ``value`` depends on: an array's dtype, dimensions and layout, a
    record's class and its fields' layouts, else the value's class."""
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.ndim, value.flags.c_contiguous, value.flags.writeable)
    if isinstance(value, tuple):
        return (type(value), tuple(_layout(v) for v in value))
    return type(value)


_signatures: dict[Any, tuple[Any, ...]] = {}


def _signature(args: Sequence[Any]) -> tuple[Any, ...]:
    """numba's types of ``args``, computed once per layout: ``numba.typeof`` of the records
    costs milliseconds in Python, paid at every step otherwise."""
    key = _layout(tuple(args))
    sig = _signatures.get(key)
    if sig is None:
        import numba

        sig = _signatures[key] = tuple(numba.typeof(a) for a in args)
    return sig


def _entry(dispatcher: Any, sig: tuple[Any, ...]) -> Callable[..., None]:
    """The compiled entry point of ``dispatcher`` for the argument types ``sig``.

    numba types a named tuple argument in Python on every call (about 0.2 ms for these two
    records, as much as a whole small batch costs); the objective of one step always passes
    the same types, so they are resolved once here and each call goes straight to the code.
    """
    result = dispatcher.overloads.get(sig)
    if result is None:
        dispatcher.compile(sig)
        result = dispatcher.overloads[sig]
    entry: Callable[..., None] = result.entry_point
    return entry


_pace = Pace()  # one per process: the load it measures is the machine's
_fused_pace = Pace()  # the same for compiled loops that call the kernel (FusedKernel)


def _runner(args: Sequence[Any], threads: int) -> Callable[[Sequence[Any], int], None]:
    """``run(args, rows)`` for arguments typed like ``args``: the kernel measured faster now
    (:class:`Pace`), serial when the batch is small or another thread is
    in the parallel one."""
    serial, parallel = kernel_loops.compiled()
    sig = _signature(args)
    serial_entry = _entry(serial, sig)
    parallel_entry: Callable[..., None] | None = None  # loaded on first use
    steps = int(args[0].target.shape[1])  # the horizon: the work of a row

    def run(call_args: Sequence[Any], rows: int) -> None:
        nonlocal parallel_entry
        if threads <= 1 or rows * steps < PARALLEL_MIN_WORK or not _own_threads():
            serial_entry(*call_args)
            return
        use_parallel, trying = _pace.choose()
        entry = serial_entry
        if use_parallel:
            if parallel_entry is None:  # loaded before its first run (untimed)
                parallel_entry = _entry(parallel, sig)
            entry = parallel_entry
        if use_parallel and not _parallel_lock.acquire(blocking=False):
            serial_entry(*call_args)  # another Python thread is in it: do not oversubscribe
            return
        start = time.perf_counter()
        try:
            entry(*call_args)
        finally:
            if use_parallel:
                _parallel_lock.release()
        _pace.record(use_parallel, trying, time.perf_counter() - start, rows)

    return run


@dataclass(frozen=True)
class KernelCost:
    """A :class:`~swarmpc.cost.base.CostFunction` in the kernel's form: named parameters and
    the zone arrays (their ``zt`` set per call)."""

    params: KernelParams
    zones: ZoneArrays

    @classmethod
    def from_cost(
        cls,
        model: UAVModel,
        cost: CostFunction,
        separation_steps: int = 1_000_000,
        zone_margin: float = 0.0,
    ) -> KernelCost:
        """The kernel form of ``cost`` (and of the constraints: the separation look-ahead in
        steps, the zones' margin in m).

        Raises
        ------
        KernelUnsupported
            If ``cost`` holds a term kind the kernel does not implement (or two of one kind).
        """
        values: dict[str, Any] = dict.fromkeys(KernelParams._fields, 0.0)
        values.update(dt=model.dt, v_min=model.speed_min, v_max=model.speed_max)
        values.update(inv_sd2=1.0, inv_sb2=1.0, inv_sp2=1.0, inv_st2=1.0, inv_so2=1.0)
        values.update(accel_max=1.0, yaw_max=1.0, accel_range=1.0, yaw_range=1.0)
        values.update(inv_min_sep=1.0, big=NO_FLY_INSIDE_PENALTY)
        zones = None
        seen: set[type] = set()
        for term in cost.terms:
            kind = type(term)
            if kind not in KERNEL_TERMS:
                known = ", ".join(t.__name__ for t in KERNEL_TERMS)
                raise KernelUnsupported(
                    f"the compiled kernel has no form of cost term {term.name!r} "
                    f"({kind.__name__}); it implements {known}. Add the term to "
                    "swarmpc/cost/kernel.py, or set mpc.kernel = 'numpy'"
                )
            if kind in seen:
                raise KernelUnsupported(f"the compiled kernel takes one {kind.__name__}, got two")
            seen.add(kind)
            registered = next(name for name, cls in TERMS.items() if cls is kind)
            values.update(_KERNEL_PARAMS[registered](term, float(cost.weights[term.name])))
            if isinstance(term, NoFlyTerm):
                zones = term.zones
        if zones is None or len(zones) == 0:
            values["w_no_fly"] = 0.0
        values["separation_steps"] = int(separation_steps)
        values["zone_margin"] = float(zone_margin)
        return cls(KernelParams(**values), zone_arrays(zones))

    def objective(self, states: np.ndarray, data: LocalData) -> KernelObjective:
        """``f(X (A, B, D)) -> (A, B)`` for stacked agents ``states (A, 4)``, ``data`` (A, ...)."""
        threads = kernel_threads()
        n_agents = states.shape[0]
        phi = data.reference_heading[:, None, :] + data.desired_bearing[:, :, None]
        inv_n = np.full(n_agents, 1.0 / data.n_uavs)
        target = data.reference_position - data.others_position_sum * inv_n[:, None, None]
        slot_target, slot_gain = slot_targets(data)
        others, others_mask = data.others()
        base = KernelData(
            z0=np.ascontiguousarray(states, dtype=float),
            x=np.zeros((n_agents, 0, 0)),
            block=int(data.block_steps),
            nbp=np.ascontiguousarray(data.neighbour_positions, dtype=float),
            mask=np.ascontiguousarray(data.neighbour_mask, dtype=float),
            dd=np.ascontiguousarray(data.desired_distance, dtype=float),
            phic=np.cos(phi),
            phis=np.sin(phi),
            target=np.ascontiguousarray(target),
            inv_n=inv_n,
            size=np.full(n_agents, float(size_factor(data.n_uavs))),
            slot_target=np.ascontiguousarray(slot_target, dtype=float),
            slot_gain=np.full(n_agents, slot_gain),
            others=np.ascontiguousarray(others, dtype=float),
            others_mask=np.ascontiguousarray(others_mask, dtype=float),
            planes=np.ascontiguousarray(data.planes(), dtype=float),
            prev=np.ascontiguousarray(data.previous_control, dtype=float),
            **self.zones._replace(zt=np.ascontiguousarray(data.step_times(), float))._asdict(),
        )
        return KernelObjective(base, self.params, threads)


@dataclass(eq=False)
class KernelObjective:
    """``f(X (A, B, D)) -> (A, B)`` on the compiled kernel, for the stacked problems in
    ``base`` (its ``x`` unused) with the cost's ``params``, on up to ``threads`` threads.

    Besides being called, it hands its records to a compiled optimizer loop that calls the
    serial kernel itself (:meth:`fused`), when the serial kernel is what a call would run.
    """

    base: KernelData
    params: KernelParams
    threads: int
    _run: Callable[[Sequence[Any], int], None] | None = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(x.shape[:2])
        # Candidates last: the kernel's inner loops run over them (kernel_loops).
        xt = np.ascontiguousarray(np.asarray(x, dtype=float).transpose(0, 2, 1))
        args = (self.base._replace(x=xt), self.params, out)
        if self._run is None:  # typed on the first call: every later call has the same types
            self._run = _runner(args, self.threads)
        self._run(args, out.size)
        return out

    def fused(self, candidates: int, dim: int, rounds: int) -> FusedKernel:
        """The records for a compiled loop that evaluates ``rounds`` batches (A,
        ``candidates``, ``dim``) itself with the kernel's rows (``data.x`` a scratch array
        (A, dim, candidates)). The loop may share the problems among threads when there is
        more than one and the whole loop's work (rows × horizon × ``rounds``) reaches
        :data:`PARALLEL_MIN_WORK`: it synchronises its threads once, not once per round."""
        n_agents = self.base.z0.shape[0]
        rows = n_agents * candidates
        steps = int(self.base.target.shape[1])
        parallel = (
            self.threads > 1
            and n_agents > 1
            and rows * steps * rounds >= PARALLEL_MIN_WORK
            and _own_threads()
        )
        x = np.empty((n_agents, dim, candidates))
        return FusedKernel(self.base._replace(x=x), self.params, rows, parallel)


@dataclass(frozen=True, eq=False)
class FusedKernel:
    """The kernel's records for a compiled loop that calls the kernel itself
    (:meth:`KernelObjective.fused`): ``rows`` candidates per round (A × B), and whether the
    loop may run on numba's threads (more than one problem, a loop of at least
    :data:`PARALLEL_MIN_WORK` candidate-steps, more than one thread, threads of this
    process's own)."""

    data: KernelData
    params: KernelParams
    rows: int
    parallel: bool

    def run(self, loop: Callable[[bool], Any]) -> Any:
        """``loop(parallel)``: the serial or the parallel form, the one measured faster now
        (its own :class:`Pace`, the loops' times per row); serial unless
        :attr:`parallel` or while another Python thread runs a parallel one. The result must
        not depend on the choice."""
        if not self.parallel:
            return loop(False)
        global _fused_parallel_ran  # whether the parallel loop was loaded, not a result
        use_parallel, trying = _fused_pace.choose()
        if use_parallel and not _parallel_lock.acquire(blocking=False):
            return loop(False)
        start = time.perf_counter()
        try:
            result = loop(use_parallel)
        finally:
            if use_parallel:
                _parallel_lock.release()
        if use_parallel and not _fused_parallel_ran:
            # Its first run loads its compiled code (tens of ms): not a time to go by.
            _fused_parallel_ran = True
            return result
        _fused_pace.record(use_parallel, trying, time.perf_counter() - start, self.rows)
        return result


_fused_parallel_ran = False
