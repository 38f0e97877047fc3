"""The compiled cost kernel's loops: the Euler rollout and every term of J_i, candidates inner.

Plain Python over the records of :mod:`swarmpc.cost.kernel` (:class:`KernelData`,
:class:`KernelParams`); :func:`compiled` compiles them with numba on first use. The loops run
over the steps of the horizon outside and over a run of candidates of one agent inside, on
arrays of the candidates' states (structure of arrays): every inner loop does the same
arithmetic for each candidate with no call into the C library (sin, cos and atan2 come from
:mod:`swarmpc.cost.vector_math`), so LLVM turns it into SIMD code. Each candidate's cost is
computed by the same operations in the same order whatever the run it falls in, so the
serial and the parallel kernel give the same bits.

Measured in ``benchmarks/RESULTS.md`` section 10; checked against the numpy terms (the
reference) by ``tests/cost/test_terms_generic.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from swarmpc.core import model
from swarmpc.core.jit import njit
from swarmpc.core.model import euler_advance
from swarmpc.cost import constraints, no_fly, vector_math, zone_shapes

__all__ = ["CHUNK", "KERNEL_SOURCES", "compiled", "compiled_rows", "rows_source"]

KERNEL_SOURCES = (model, vector_math, no_fly, constraints, zone_shapes)
"""The modules whose code the kernel inlines or freezes: their sources key numba's on-disk cache
of the kernel (and of every compiled loop that inlines it)."""

CHUNK = 32
"""Candidates per task of the parallel kernel (a multiple of the SIMD width)."""

FASTMATH = frozenset({"contract"})
"""numba's fastmath flags of the kernel: contraction into fused multiply-adds only (no
reassociation, no assumptions about NaN or infinity)."""


def rows_source(
    a: int, b0: int, b1: int, d: Any, p: Any, out: np.ndarray
) -> None:  # pragma: no cover - compiled by numba; checked against the numpy terms in tests
    """``out[a, b0:b1]`` = J of candidates ``b0 … b1 − 1`` of agent ``a`` (``d.x`` is
    (A, D, B): decisions first, candidates last)."""
    x, nbp, mask, dd, phic, phis = d.x, d.nbp, d.mask, d.dd, d.phic, d.phis
    target, others, others_mask = d.target, d.others, d.others_mask
    horizon = target.shape[1]
    dt, v_min, v_max = p.dt, p.v_min, p.v_max
    w_distance, w_angle, w_tracking = p.w_distance, p.w_angle, p.w_tracking
    w_slot, w_separation, w_no_fly = p.w_slot, p.w_separation, p.w_no_fly
    w_effort, w_rate = p.w_effort, p.w_rate
    # The zone's weight grows with the UAV's links beyond ZONE_LINKS_HELD (cost/no_fly.py).
    links = 0.0
    for j in range(nbp.shape[1]):
        links += mask[a, j]
    w_no_fly = w_no_fly * max(1.0, links / _zone_links_held)
    band_d, band_b = p.band_d, p.band_b
    # The soft separation term acts within min_sep (0: off); the constraint is a half-plane
    # per other UAV and step (cost/constraints.py), [0, 0, 0] where there is none.
    soft_sep = 1.0 / p.inv_min_sep if w_separation != 0.0 else 0.0
    planes = d.planes
    sep_steps = p.separation_steps
    zone_margin = p.zone_margin
    lo_x = hi_x = lo_y = hi_y = 0.0
    n_blocks = x.shape[1] // 2
    n_nb = nbp.shape[1]
    n_other = others.shape[1]
    zones = d  # its zone arrays (cost/zone_shapes.py's ZoneArrays)
    n_zones = zones.zr.shape[0]
    n = b1 - b0
    # The candidates' states and running sums, one array each (structure of arrays).
    px = np.full(n, d.z0[a, 0])
    py = np.full(n, d.z0[a, 1])
    th = np.full(n, d.z0[a, 2])
    v = np.full(n, d.z0[a, 3])
    s0, c0 = _sincos(d.z0[a, 2])
    cth = np.full(n, c0)
    sth = np.full(n, s0)
    total = np.zeros(n)
    f1 = np.empty(n)
    f2 = np.empty(n)
    f3 = np.zeros(n)
    sep = np.empty(n)
    viol = np.zeros(n)  # the constraints' violation (cost/constraints.py)
    d2 = np.empty(n)
    prev_a = np.full(n, d.prev[a, 0])
    prev_w = np.full(n, d.prev[a, 1])
    g3 = p.inv_sp2 * d.size[a]
    inv_n = d.inv_n[a]
    slot_gain = d.slot_gain[a]
    block = d.block
    turn_c = np.empty(n)
    turn_s = np.empty(n)
    # The others that can add anything, in their order (the sums keep their bits): with a
    # half-plane within the look-ahead (a row [0, 0, 0] adds nothing), and with a separation
    # term's weight. Padding rows and the others' rows of neither kind are never visited.
    with_plane = np.empty(n_other, dtype=np.int64)
    with_soft = np.empty(n_other, dtype=np.int64)
    n_plane = n_soft = 0
    for o in range(n_other):
        if soft_sep != 0.0 and others_mask[a, o] != 0.0:
            with_soft[n_soft] = o
            n_soft += 1
        for k in range(min(sep_steps, horizon)):
            if planes[a, o, k, 0] != 0.0 or planes[a, o, k, 1] != 0.0 or planes[a, o, k, 2] != 0.0:
                with_plane[n_plane] = o
                n_plane += 1
                break
    for blk in range(n_blocks):
        # This block's inputs of the candidates, as 1-d views (the inner loops index only i).
        accs = x[a, blk, b0:b1]
        oms = x[a, n_blocks + blk, b0:b1]
        k0 = blk * block
        if block > 1:
            # The yaw rate is held over the block, so each step turns the heading by the
            # same angle dt·ω: cos and sin of the new heading follow by that rotation, one
            # sincos per block instead of one per step.
            for i in range(n):
                s, c = _sincos(dt * oms[i])
                turn_c[i] = c
                turn_s[i] = s
        for k in range(k0, min(k0 + block, horizon)):
            for i in range(n):  # one Euler step; cos, sin of the new heading for the next
                px[i], py[i], th[i], v[i] = _advance(
                    px[i], py[i], th[i], v[i], cth[i], sth[i], accs[i], oms[i], dt, v_min, v_max
                )
            if block > 1 and k > k0:
                # Within the block: rotate by dt·ω. Its first step starts from the exact
                # sincos of the heading, so rounding does not build up beyond one block.
                for i in range(n):
                    c = cth[i] * turn_c[i] - sth[i] * turn_s[i]
                    sth[i] = sth[i] * turn_c[i] + cth[i] * turn_s[i]
                    cth[i] = c
            else:
                for i in range(n):
                    s, c = _sincos(th[i])
                    cth[i] = c
                    sth[i] = s
            if w_distance != 0.0 or w_angle != 0.0:
                f1[:] = 0.0
                f2[:] = 0.0
                for j in range(n_nb):
                    m = mask[a, j]
                    if m == 0.0:
                        continue
                    nx = nbp[a, j, k, 0]
                    ny = nbp[a, j, k, 1]
                    want = dd[a, j]
                    c = phic[a, j, k]
                    s = phis[a, j, k]
                    for i in range(n):
                        dx = nx - px[i]
                        dy = ny - py[i]
                        r = math.sqrt(dx * dx + dy * dy)
                        e = r - want
                        e = max(abs(e) - band_d, 0.0) if band_d != 0.0 else e
                        f1[i] += m * e * e
                        # |bearing error| (only its square and |g| enter): the angle of the
                        # rotated offset, from its length r (vector_math.bearing_gap)
                        g = _bearing_gap(dy * c - dx * s, dx * c + dy * s, r)
                        g = max(g - band_b, 0.0) if band_b != 0.0 else g
                        f2[i] += m * g * g
                for i in range(n):
                    total[i] += w_distance * f1[i] * p.inv_sd2 + w_angle * f2[i] * p.inv_sb2
            tx = target[a, k, 0]
            ty = target[a, k, 1]
            for i in range(n):
                ex = px[i] * inv_n - tx
                ey = py[i] * inv_n - ty
                f3[i] = ex * ex + ey * ey
                total[i] += w_tracking * (f3[i] * g3)
            if w_slot != 0.0:
                qx = d.slot_target[a, k, 0]
                qy = d.slot_target[a, k, 1]
                for i in range(n):
                    sx = px[i] * slot_gain - qx
                    sy = py[i] * slot_gain - qy
                    total[i] += w_slot * ((sx * sx + sy * sy) * p.inv_so2)
            if n_plane + n_soft != 0 or n_zones != 0:
                # The candidates' bounding box at this step: an other UAV or a zone farther
                # from it than its reach adds exactly 0 to every candidate, so it is skipped.
                lo_x, hi_x, lo_y, hi_y = _box(px, py)
            if k < sep_steps:
                for q in range(n_plane):
                    o = with_plane[q]
                    # n · p ≤ b; the box's largest n · p within b: no candidate breaks it.
                    nx = planes[a, o, k, 0]
                    ny = planes[a, o, k, 1]
                    b = planes[a, o, k, 2]
                    top = nx * (hi_x if nx > 0.0 else lo_x) + ny * (hi_y if ny > 0.0 else lo_y)
                    if top > b:
                        urgency = float(sep_steps - k)  # nearer steps weigh more
                        for i in range(n):
                            over = nx * px[i] + ny * py[i] - b
                            viol[i] += over * urgency if over > 0.0 else 0.0
            if n_soft != 0:
                sep[:] = 0.0
                for q in range(n_soft):
                    o = with_soft[q]
                    m = others_mask[a, o]  # the separation term's weight of this UAV
                    qx = others[a, o, k, 0]
                    qy = others[a, o, k, 1]
                    if _beyond(qx, qy, lo_x, hi_x, lo_y, hi_y, soft_sep):
                        continue
                    # The squared distances, and whether any candidate is within d_min (one
                    # vectorised pass): most other UAVs are farther than that from every
                    # candidate, and add exactly 0.
                    near = False
                    reach2 = (soft_sep * (1.0 + 1e-9)) ** 2
                    for i in range(n):
                        ox = qx - px[i]
                        oy = qy - py[i]
                        q2 = ox * ox + oy * oy
                        d2[i] = q2
                        near |= q2 <= reach2
                    if not near:
                        continue
                    for i in range(n):  # a candidate beyond d_min adds exactly 0 here
                        gap = 1.0 - math.sqrt(d2[i]) * p.inv_min_sep
                        sep[i] += gap * gap * m if gap > 0.0 else 0.0
                if w_separation != 0.0:
                    for i in range(n):
                        total[i] += w_separation * sep[i]
            if n_zones != 0:
                for z in range(n_zones):
                    # Where the zone is at this step: moved by v t (exactly 0 when static).
                    zcx = zones.zc[z, 0] + zones.zv[z, 0] * zones.zt[a, k]
                    zcy = zones.zc[z, 1] + zones.zv[z, 1] * zones.zt[a, k]
                    radius = zones.zr[z]
                    safe = zones.zs[z]
                    if zones.pn[z] != 0:
                        _polygon_zone(a, k, z, n, px, py, cth, sth, zones, zcx, zcy, lo_x,
                                      hi_x, lo_y, hi_y, zone_margin, w_no_fly, p.big,
                                      p.depth_gain, total, viol)  # fmt: skip
                        continue
                    if _beyond(zcx, zcy, lo_x, hi_x, lo_y, hi_y, max(safe, radius + zone_margin)):
                        continue
                    for i in range(n):
                        zx = zcx - px[i]
                        zy = zcy - py[i]
                        dz = math.sqrt(zx * zx + zy * zy)
                        out_to = radius + zone_margin  # the constraint's radius
                        # nearer steps weigh more, as for separation (cost/constraints.py)
                        viol[i] += (out_to - dz) * float(horizon - k) if dz < out_to else 0.0
                    if w_no_fly == 0.0:
                        continue
                    for i in range(n):
                        zx = zcx - px[i]
                        zy = zcy - py[i]
                        dz = math.sqrt(zx * zx + zy * zy)
                        # a step of g at the edge, then growing with the depth
                        depth = p.depth_gain * (2.0 - dz / radius)
                        inside = w_no_fly * (p.big * (1.0 + depth))
                        cos_sigma = (zx * cth[i] + zy * sth[i]) / dz
                        gap = max(dz - radius, 1e-9 * radius)
                        near = w_no_fly * min(cos_sigma * (safe - dz) / gap, p.big)
                        add = near if (dz < safe and cos_sigma > 0.0) else 0.0
                        total[i] += inside if dz <= radius else add
            if w_effort != 0.0:
                for i in range(n):
                    ua = accs[i] / p.accel_max
                    uw = oms[i] / p.yaw_max
                    total[i] += w_effort * (ua * ua + uw * uw)
            if w_rate != 0.0 and k == blk * block:
                # Δu is zero after a block's first step (the input is held): those steps add
                # exactly nothing, so the term is added once per block.
                for i in range(n):
                    da = (accs[i] - prev_a[i]) / p.accel_range
                    dw = (oms[i] - prev_w[i]) / p.yaw_range
                    total[i] += w_rate * (da * da + dw * dw)
                    prev_a[i] = accs[i]
                    prev_w[i] = oms[i]
    g_end = p.inv_st2 * d.size[a]
    for i in range(n):
        out[a, b0 + i] = _ranked(total[i] + p.w_terminal * (f3[i] * g_end), viol[i])


def _polygon_zone_source(
    a: int, k: int, z: int, n: int, px: np.ndarray, py: np.ndarray, cth: np.ndarray,
    sth: np.ndarray, zones: Any, zcx: float, zcy: float, lo_x: float, hi_x: float, lo_y: float,
    hi_y: float, zone_margin: float, w_no_fly: float, big: float, depth_gain: float,
    total: np.ndarray, viol: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled by numba; checked against numpy in tests
    """Add polygonal zone ``z`` at step ``k`` (its bounding-box centre at ``(zcx, zcy)``) to
    the cost and the violation of the candidates: as the circle's, with the signed distance s
    to the edge (cost/no_fly.py's _polygon_penalty)."""
    radius = zones.zr[z]
    width = zones.zs[z] - radius
    if _beyond(zcx, zcy, lo_x, hi_x, lo_y, hi_y, zones.zb[z] + max(width, zone_margin)):
        return
    # The candidates measured in the zone's frame at t = 0 (the zone moved by v t).
    sx = zones.zv[z, 0] * zones.zt[a, k]
    sy = zones.zv[z, 1] * zones.zt[a, k]
    count = zones.pn[z]
    for i in range(n):
        qx = px[i] - sx
        qy = py[i] - sy
        signed, nx, ny = _polygon_distance(qx, qy, zones.pv, z, count)
        depth = signed + zone_margin
        viol[i] += depth * float(zones.zt.shape[1] - k) if depth > 0.0 else 0.0
        if w_no_fly == 0.0:
            continue
        if signed >= 0.0:
            total[i] += w_no_fly * (big * (1.0 + depth_gain * (1.0 + signed / radius)))
        elif -signed < width:
            cos_sigma = ((nx - qx) * cth[i] + (ny - qy) * sth[i]) / -signed
            if cos_sigma > 0.0:
                ratio = cos_sigma * (width + signed) / max(-signed, 1e-9 * radius)
                total[i] += w_no_fly * min(ratio, big)


def _box_source(px: np.ndarray, py: np.ndarray) -> tuple[float, float, float, float]:
    """``(min x, max x, min y, max y)`` of the candidates' positions."""
    lo_x = hi_x = px[0]
    lo_y = hi_y = py[0]
    for i in range(1, px.shape[0]):
        lo_x = min(lo_x, px[i])
        hi_x = max(hi_x, px[i])
        lo_y = min(lo_y, py[i])
        hi_y = max(hi_y, py[i])
    return lo_x, hi_x, lo_y, hi_y


def _beyond_source(
    qx: float, qy: float, lo_x: float, hi_x: float, lo_y: float, hi_y: float, reach: float
) -> bool:
    """Whether ``(qx, qy)`` is farther than ``reach`` from every point of the box (with a
    relative margin of 1e-9, far above rounding: a term skipped here is 0 for every candidate,
    so skipping it changes no bit)."""
    gx = max(lo_x - qx, 0.0, qx - hi_x)
    gy = max(lo_y - qy, 0.0, qy - hi_y)
    limit = reach * (1.0 + 1e-9)
    return gx * gx + gy * gy > limit * limit


def _serial_source(
    d: Any, p: Any, out: np.ndarray
) -> None:  # pragma: no cover - compiled by numba; checked against the numpy terms in tests
    """``out[a, b]`` = J of every candidate (``d.x`` is (A, D, B)), agent after agent."""
    n_cand = d.x.shape[2]
    for a in range(out.shape[0]):
        _rows(a, 0, n_cand, d, p, out)


def _parallel_source(
    d: Any, p: Any, out: np.ndarray
) -> None:  # pragma: no cover - compiled by numba; checked against the serial kernel in tests
    """:func:`_serial_source` with runs of :data:`CHUNK` candidates shared among numba's
    threads (same bits: a candidate's cost does not depend on the run it is in)."""
    n_cand = d.x.shape[2]
    per_agent = (n_cand + CHUNK - 1) // CHUNK
    for task in _prange(out.shape[0] * per_agent):
        a = task // per_agent
        b0 = (task % per_agent) * CHUNK
        _rows(a, b0, min(b0 + CHUNK, n_cand), d, p, out)


_prange: Any = range  # numba.prange once compiled
_rows: Any = rows_source
_advance: Any = euler_advance
_box: Any = _box_source
_beyond: Any = _beyond_source
_polygon_zone: Any = _polygon_zone_source
_polygon_distance: Any = zone_shapes.polygon_distance_scalar
_sincos: Any = vector_math.sincos
_bearing_gap: Any = vector_math.bearing_gap
_ranked: Any = constraints.ranked_scalar
_zone_links_held = no_fly.ZONE_LINKS_HELD  # frozen into the compiled kernel (cached on no_fly)
_compiled: tuple[Callable[..., None], Callable[..., None]] | None = None


def compiled() -> tuple[Callable[..., None], Callable[..., None]]:
    """The serial and the parallel kernel (numba dispatchers), compiled on first use and
    cached on disk."""
    # A cache of compiled code, set once.
    global _compiled, _rows, _prange, _advance, _sincos, _bearing_gap, _box, _beyond, _ranked
    global _polygon_zone, _polygon_distance
    if _compiled is None:
        import numba

        def jit(function: Callable[..., Any], **options: Any) -> Any:
            # The kernel inlines euler_advance, vector_math and the constraints' rank and
            # freezes no_fly's constant: their sources key its cache. Fused multiply-adds
            # (one rounding instead of two): about 10 % of the link terms' time, results
            # equal to rounding (RESULTS.md section 10f).
            return njit(function, depends_on=KERNEL_SOURCES, fastmath=set(FASTMATH), **options)

        _prange = numba.prange
        _advance = jit(euler_advance, inline="always")
        _sincos = jit(vector_math.sincos, inline="always")
        _bearing_gap = jit(vector_math.bearing_gap, inline="always")
        _box = jit(_box_source, inline="always")
        _beyond = jit(_beyond_source, inline="always")
        _ranked = jit(constraints.ranked_scalar, inline="always")
        _polygon_distance = jit(zone_shapes.polygon_distance_scalar, inline="always")
        _polygon_zone = jit(_polygon_zone_source)
        _rows = jit(rows_source)
        _compiled = (jit(_serial_source), jit(_parallel_source, parallel=True))
    return _compiled


def compiled_rows() -> Callable[..., None]:
    """:func:`rows_source` compiled (one agent's run of candidates), for compiled callers."""
    compiled()
    rows: Callable[..., None] = _rows
    return rows
