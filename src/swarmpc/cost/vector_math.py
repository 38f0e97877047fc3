"""sin, cos and atan2 in plain arithmetic, for the compiled cost kernel's vectorised loops.

numba compiles ``math.sin``, ``math.cos`` and ``math.atan2`` to calls of the C library, one
value at a time, and a loop holding such a call is not vectorised (numba's vector library,
SVML, needs a patched LLVM that the PyPI builds do not have). These functions use only
``+ − × ÷``, ``floor``, ``abs``, ``min``/``max`` and selects, all on floats, so a loop over
candidates that calls them compiles to SIMD code (measured in ``benchmarks/RESULTS.md``
section 10).

Accuracy: within a few units in the last place of the C library's results, for every finite
argument the kernel meets (headings below 1e5 rad in magnitude; any finite ``y``, ``x``).
``tests/cost/test_vector_math.py`` checks them against :mod:`math` on random and edge-case
inputs. The polynomials are Cephes' (S. L. Moshier, ``sin.c`` and ``atan.c``), minimax on the
reduced ranges; the range reduction of sin and cos is Cody and Waite's with π/2 in three parts
(as fdlibm), exact for |x| < 2^20·π/2.

Plain Python on floats: the kernel compiles them with numba (``inline="always"``); the tests
run them in Python too.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["atan2", "bearing_gap", "sincos"]

# π/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_3): n·PIO2_1 and n·PIO2_2 are exact for
# |n| < 2^20, so x − n·π/2 loses nothing to cancellation.
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_INV_PIO2 = 6.36619772367581382433e-01  # 2/π

# Cephes sin.c: sin r = r + r³ S(r²), cos r = 1 − r²/2 + r⁴ C(r²) on |r| ≤ π/4.
_S0 = 1.58962301576546568060e-10
_S1 = -2.50507477628578072866e-8
_S2 = 2.75573136213857245213e-6
_S3 = -1.98412698295895385996e-4
_S4 = 8.33333333332211858878e-3
_S5 = -1.66666666666666307295e-1
_C0 = -1.13585365213876817300e-11
_C1 = 2.08757008419747316778e-9
_C2 = -2.75573141792967388112e-7
_C3 = 2.48015872888517045348e-5
_C4 = -1.38888888888730564116e-3
_C5 = 4.16666666666665929218e-2

# Cephes atan.c: atan t = t + t³ P(t²)/Q(t²) on |t| ≤ 0.66 (Q monic).
_P0 = -8.750608600031904122785e-1
_P1 = -1.615753718733365076637e1
_P2 = -7.500855792314704667340e1
_P3 = -1.228866684490136173410e2
_P4 = -6.485021904942025371773e1
_Q0 = 2.485846490142306297962e1
_Q1 = 1.650270098316988542046e2
_Q2 = 4.328810604912902668951e2
_Q3 = 4.853903996359136964868e2
_Q4 = 1.945506571482613964425e2
_MOREBITS = 6.123233995736765886130e-17  # π/4 − fl(π/4)
_PIO4 = 7.85398163397448309616e-1
_PIO2 = 1.57079632679489661923e00
_PI = 3.14159265358979323846e00


def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)``, branch-free (the quadrant is chosen by selects).

    The quadrant number stays a float (``np.floor``; numba's ``math.floor`` gives an integer):
    AVX2 has no packed conversion between doubles and 64-bit integers, so one conversion made
    the whole loop scalar (14 ns against 7 per value on the AMD 2-core machine, same bits)."""
    n = np.floor(x * _INV_PIO2 + 0.5)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3  # |r| ≤ π/4
    z = r * r
    s = r + r * z * (((((_S0 * z + _S1) * z + _S2) * z + _S3) * z + _S4) * z + _S5)
    c = 1.0 - 0.5 * z + z * z * (((((_C0 * z + _C1) * z + _C2) * z + _C3) * z + _C4) * z + _C5)
    q = n - 4.0 * np.floor(n * 0.25)  # n mod 4 (0, 1, 2 or 3), also for negative n
    odd = (q == 1.0) | (q == 3.0)
    sin_x = c if odd else s
    cos_x = s if odd else c
    if (q == 1.0) | (q == 2.0):
        cos_x = -cos_x
    if q >= 2.0:
        sin_x = -sin_x
    return sin_x, cos_x


def atan2(y: float, x: float) -> float:
    """The angle of ``(x, y)`` in [−π, π], as :func:`math.atan2` (0 at the origin)."""
    ax = abs(x)
    ay = abs(y)
    hi = max(ax, ay)
    lo = min(ax, ay)
    # t = lo/hi in [0, 1]. Cephes: above 0.66, atan t = π/4 + atan((t − 1)/(t + 1)), and
    # (t − 1)/(t + 1) = (lo − hi)/(lo + hi): one division either way (divisions bound the
    # vectorised loops).
    big = lo > 0.66 * hi
    num = lo - hi if big else lo
    den = lo + hi if big else hi
    u = num / den if hi > 0.0 else 0.0
    z = u * u
    p = (((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4
    q = ((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4
    r = u + u * (z * p / q)
    r = (_PIO4 + (r + 0.5 * _MOREBITS)) if big else r
    if ay > ax:
        r = _PIO2 - r
    if math.copysign(1.0, x) < 0.0:  # x < 0, and x = −0 (atan2(±0, −0) = ±π)
        r = _PI - r
    return math.copysign(r, y)


def bearing_gap(y: float, x: float, r: float) -> float:
    """``|atan2(y, x)|`` in [0, π], given ``r`` = hypot(x, y) (the kernel's link terms have it
    already: the distance to the neighbour).

    Two half-angle steps bring the angle φ = atan2(|y|, |x|) ∈ [0, π/2] down to φ/4 ≤ π/8:
    t = tan(φ/2) = |y| / (r + |x|), w = tan(φ/4) = t / (1 + √(1 + t²)), both without
    cancellation; then atan w by Cephes' rational approximation (the one of :func:`atan2`,
    within an ulp on |w| ≤ 0.66), and |atan2| = 4 atan w, or π − 4 atan w when x < 0. No
    selects of ranges and no sign handling: fewer operations than :func:`atan2` in a
    vectorised loop (``benchmarks/RESULTS.md`` section 10f); within a few units in the last
    place of ``abs(math.atan2(y, x))`` (``tests/cost/test_vector_math.py``).
    """
    ax = abs(x)
    t = abs(y) / (r + ax) if r > 0.0 else 0.0
    w = t / (1.0 + math.sqrt(1.0 + t * t))
    z = w * w
    p = (((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4
    q = ((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4
    phi = 4.0 * (w + w * (z * p / q))
    return _PI - phi if x < 0.0 else phi
