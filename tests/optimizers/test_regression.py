"""Regression: every solve gives exactly the results recorded before the speed-up of issue 5.

The numbers below were computed with the optimizers as they stood before their hot paths were
vectorised over agents and the chaos guards were rewritten (issue 5), and are compared exactly:
the rewrite promised the same random draws and the same floating-point operations. Each case
records the best cost and a digest of every batch asked for, the best point and the trace.

What moves them: any change to an algorithm's arithmetic (operation order included), to the
order or shape of the random draws, to the chaotic maps or their guards, or to the defaults.
A different numpy, BLAS or libm could move the last bits too (CGWO's leader mix is a matrix
product; most maps call sin/cos); if that happens on a new platform, recompute the table with
the code of that platform's last passing commit, never with the code under test. Every case
runs twice, with CGWO's compiled steps (numba) and with numpy only.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from swarmpc.optimizers import Bounds, CGWOParams, compiled, make, minimize, minimize_many

from .objectives import small_box

MAPS = ("tent", "sine", "chebyshev", "circle", "gauss", "iterative", "piecewise", "singer")
CASES: dict[str, tuple[str, int, int, dict[str, object] | None, str]] = {
    "cgwo": ("cgwo", 30, 30, None, "problem"),
    "cgwo-local": ("cgwo", 8, 6, {"chaotic_search": "local"}, "small"),
    "cgwo-equal-pure": ("cgwo", 8, 6, {"leader_weights": "equal", "chaotic_a": "pure"}, "small"),
    "cgwo-nosearch": ("cgwo", 8, 6, {"chaotic_search_steps": 0}, "small"),
    "gwo": ("gwo", 30, 30, None, "problem"),
    "pso": ("pso", 30, 30, None, "problem"),
    **{f"cgwo-{m}": ("cgwo", 8, 6, {"chaotic_map": m}, "small") for m in (*MAPS, "sinusoidal")},
}

# (case, seed): (best cost, digest of batches, best point and trace), from the code before issue 5.
RECORDED: dict[tuple[str, int], tuple[float, str]] = {
    ("cgwo", 0): (3.0419891725130306, "c396916a5e8c7ba7"),
    ("cgwo", 1): (4.759049105204619, "b93757181da42e32"),
    ("cgwo", 2): (2.1807097375804076, "ecd2e7cfd8ad10f4"),
    ("cgwo-local", 0): (100.47047796925557, "aca79b6b5b152584"),
    ("cgwo-local", 1): (100.63515857679212, "289442cca79ff295"),
    ("cgwo-local", 2): (103.95788660754967, "44367b5f08d3cf90"),
    ("cgwo-equal-pure", 0): (100.41439454409547, "fe1947c93e6d648f"),
    ("cgwo-equal-pure", 1): (100.09232322976494, "36f825b851c97e69"),
    ("cgwo-equal-pure", 2): (101.38149268839965, "f7cce24df0d27db1"),
    ("cgwo-nosearch", 0): (102.2281455462575, "236ebdc68d214e8a"),
    ("cgwo-nosearch", 1): (101.94136841245114, "b3a9553ce82ed8f9"),
    ("cgwo-nosearch", 2): (104.94105775684356, "42b438d1f2e4ce26"),
    ("gwo", 0): (1.2537689350997532, "4780a0eca6b5310b"),
    ("gwo", 1): (1.9266451549834471, "6d2bbe6b0c0b2c4f"),
    ("gwo", 2): (1.6420246892927608, "a5c1741eb43c5805"),
    ("pso", 0): (2.84123225544775, "3dad5c8e5c2c5a83"),
    ("pso", 1): (2.396582140144286, "7736c46120a5c119"),
    ("pso", 2): (2.473890248454815, "ac434ff078a2e863"),
    ("cgwo-tent", 0): (100.37936772465584, "951b8fb22af5bd1d"),
    ("cgwo-tent", 1): (100.89427225828211, "09a9363e66759ea0"),
    ("cgwo-tent", 2): (101.03336886932661, "a3fcb8edfad53867"),
    ("cgwo-sine", 0): (100.88163106288593, "cef8376811312232"),
    ("cgwo-sine", 1): (100.55776243967857, "836128ce08f5c787"),
    ("cgwo-sine", 2): (101.07813580576268, "c903d4531b55c3d0"),
    ("cgwo-chebyshev", 0): (100.97278110293904, "dc3c6b9cd69e7236"),
    ("cgwo-chebyshev", 1): (100.1459576543326, "2b0cdfa673f745f2"),
    ("cgwo-chebyshev", 2): (102.15509607538483, "c746577bf7a0f8f9"),
    ("cgwo-circle", 0): (103.18121462353304, "273abeddf9dd18f6"),
    ("cgwo-circle", 1): (100.56897872301755, "a0937c56989ab7e4"),
    ("cgwo-circle", 2): (102.3882987505179, "b7006bdb2b53fd86"),
    ("cgwo-gauss", 0): (103.08861414123668, "3c850c2133ff52f9"),
    ("cgwo-gauss", 1): (101.22709937786959, "fecd8579273f0593"),
    ("cgwo-gauss", 2): (100.72773996770826, "c4583cf4d0b0065f"),
    ("cgwo-iterative", 0): (102.6920582756548, "91e26a9e1c7b3547"),
    ("cgwo-iterative", 1): (101.0592994906384, "0472fc8b282d822f"),
    ("cgwo-iterative", 2): (102.954383110899, "e498fea31e478ea0"),
    ("cgwo-piecewise", 0): (100.48022785085811, "831e27fd6b49fc4a"),
    ("cgwo-piecewise", 1): (100.20547889715866, "aaca5f7075314760"),
    ("cgwo-piecewise", 2): (100.91456363330848, "4df1a3c578ec8aa1"),
    ("cgwo-singer", 0): (101.51669175662823, "a6f1c7631c5b69c7"),
    ("cgwo-singer", 1): (101.99184074967765, "136e857756738297"),
    ("cgwo-singer", 2): (101.62115691905598, "e1f90524603bb93a"),
    ("cgwo-sinusoidal", 0): (103.24015371802949, "d499634e75e6f82d"),
    ("cgwo-sinusoidal", 1): (101.11822485878318, "07a666658eed76ab"),
    ("cgwo-sinusoidal", 2): (101.87697429498537, "7f01eca9bdd49fe5"),
}


def problem_box() -> Bounds:
    """The paper's local problem box at horizon 10: accelerations ±5, turn rates ±0.1; D = 20."""
    return Bounds(
        np.r_[np.full(10, -5.0), np.full(10, -0.1)], np.r_[np.full(10, 5.0), np.full(10, 0.1)]
    )


def bumpy(x: np.ndarray) -> np.ndarray:
    """Shifted, rippled bowl over the last axis, NaN where x0 > 4.5 (sanitizing, ties at inf)."""
    z = x - np.linspace(-0.3, 0.3, x.shape[-1])
    f = (z * z - np.cos(3.0 * z)).sum(-1) + x.shape[-1]
    return np.where(x[..., 0] > 4.5, np.nan, f)


def build(case: str):
    name, population, iterations, params, box = CASES[case]
    opt = make(name, population, iterations, None if params is None else CGWOParams(**params))
    return opt, problem_box() if box == "problem" else small_box()


class Digest:
    """Objective wrapper hashing every batch it evaluates, then the result."""

    def __init__(self) -> None:
        self.hash = hashlib.sha256()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.hash.update(np.ascontiguousarray(x).tobytes())
        return bumpy(x)

    def finish(self, x: np.ndarray, trace: np.ndarray) -> str:
        for a in (x, trace):
            self.hash.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        return self.hash.hexdigest()[:16]


@pytest.fixture(params=["compiled", "numpy"], autouse=True)
def kernel(request):
    """Both paths of CGWO's hot steps must give the recorded bits (compiled.py)."""
    with compiled.use_compiled(request.param == "compiled"):
        yield request.param


@pytest.mark.parametrize(("case", "seed"), sorted(RECORDED))
def test_minimize_gives_the_recorded_result(case, seed):
    opt, bounds = build(case)
    digest = Digest()
    warm = bounds.lower + 0.3 * bounds.width
    result = minimize(opt, digest, bounds, np.random.default_rng([seed, 1]), warm)
    assert (result.cost, digest.finish(result.x, result.trace)) == RECORDED[case, seed]


@pytest.mark.parametrize("case", sorted(CASES))
def test_minimize_many_gives_the_recorded_results(case):
    """All three seeds solved together: each agent's batches, best and trace as recorded."""
    opt, bounds = build(case)
    seeds = (0, 1, 2)
    digests = [Digest() for _ in seeds]

    def many(x: np.ndarray) -> np.ndarray:
        return np.stack([d(row) for d, row in zip(digests, x, strict=True)])

    warm = np.tile(bounds.lower + 0.3 * bounds.width, (len(seeds), 1))
    rngs = [np.random.default_rng([seed, 1]) for seed in seeds]
    results = minimize_many(opt, many, bounds, rngs, warm)
    got = [(r.cost, d.finish(r.x, r.trace)) for r, d in zip(results, digests, strict=True)]
    assert got == [RECORDED[case, seed] for seed in seeds]
