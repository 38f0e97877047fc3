"""Compiled IPOPT derivatives (swarmpc.cost.symbolic_codegen): same solutions as the interpreted
ones, one compile per structure cached on disk, clean fallback without a compiler."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
import pytest

from swarmpc.cli import main
from swarmpc.config.load import load_scenario
from swarmpc.errors import ScenarioError

ca = pytest.importorskip("casadi", reason="casadi not installed (the ipopt extra)")

from swarmpc.cost import symbolic_codegen as jit  # noqa: E402  (needs casadi)
from swarmpc.cost.symbolic import ParameterLayout, SymbolicCost  # noqa: E402
from swarmpc.optimizers.ipopt import IpoptParams  # noqa: E402

needs_compiler = pytest.mark.skipif(jit.c_compiler() is None, reason="no C compiler (cc/gcc)")
OPTIONS = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10}


def small_cost(scale: float = 100.0) -> SymbolicCost:
    """A parametric Rosenbrock-like cost, small enough to compile in well under a second."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    f = (p[0] - x[0]) ** 2 + scale * (x[1] - x[0] ** 2) ** 2 + ca.sin(p[1] * x[1])
    return SymbolicCost(ca.Function("J", [x, p], [f], ["x", "p"], ["J"]), x, p, f,
                        ParameterLayout(1, 0))  # fmt: skip


def solve(solver, p) -> np.ndarray:
    return np.asarray(solver(x0=[-1.0, 1.5], p=p, lbx=-2.0, ubx=2.0)["x"], dtype=float).ravel()


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("SWARMPC_CACHE_DIR", str(tmp_path))
    return tmp_path / "ipopt"


def test_the_cache_folder_follows_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SWARMPC_CACHE_DIR", "/somewhere")
    assert jit.cache_folder() == Path("/somewhere/ipopt")
    monkeypatch.delenv("SWARMPC_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/xdg")
    assert jit.cache_folder() == Path("/xdg/swarmpc/ipopt")


@needs_compiler
def test_compiled_solver_gives_the_interpreted_solutions_and_is_cached(cache: Path) -> None:
    cost = small_cost()
    plain = jit.nlp_solver(cost, OPTIONS, "interpreted")
    compiled = jit.nlp_solver(cost, OPTIONS, "compiled")
    libraries = sorted(cache.glob("nlp-*.so"))
    assert len(libraries) == 1
    assert not list(cache.glob("build-*"))  # the build folder is removed
    for p in ([1.0, 0.0], [0.5, 2.0], [-1.5, 0.3]):
        np.testing.assert_allclose(solve(compiled, p), solve(plain, p), rtol=0, atol=1e-12)
    # The same structure again: loaded from the cache, not compiled (no compiler needed).
    stamp = libraries[0].stat().st_mtime_ns
    again = jit.nlp_solver(small_cost(), OPTIONS, "compiled")
    assert sorted(cache.glob("nlp-*.so")) == libraries
    assert libraries[0].stat().st_mtime_ns == stamp
    np.testing.assert_allclose(solve(again, [1.0, 0.0]), solve(plain, [1.0, 0.0]), atol=1e-12)
    # Another structure: another library.
    jit.nlp_solver(small_cost(scale=50.0), OPTIONS, "compiled")
    assert len(list(cache.glob("nlp-*.so"))) == 2


def test_no_compiler_falls_back_with_a_warning(
    cache: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv("CC", "no-such-compiler-swarmpc")
    assert jit.c_compiler() is None
    plain = jit.nlp_solver(small_cost(), OPTIONS, "interpreted")
    with caplog.at_level(logging.WARNING, logger="swarmpc.cost.symbolic_codegen"):
        solver = jit.nlp_solver(small_cost(), OPTIONS, "compiled")
    assert "needs a C compiler" in caplog.text
    np.testing.assert_array_equal(solve(solver, [1.0, 0.0]), solve(plain, [1.0, 0.0]))
    assert not cache.exists() or not list(cache.iterdir())


@pytest.mark.skipif(os.name != "posix", reason="uses the POSIX 'false' command as a compiler")
def test_a_failing_compile_falls_back_with_a_warning(
    cache: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv("CC", "false")
    with caplog.at_level(logging.WARNING, logger="swarmpc.cost.symbolic_codegen"):
        solver = jit.nlp_solver(small_cost(), OPTIONS, "compiled")
    assert "compiling the derivatives failed" in caplog.text
    assert solve(solver, [1.0, 0.0]).shape == (2,)
    assert not list(cache.glob("nlp-*.so")) and not list(cache.glob("build-*"))


@needs_compiler
def test_a_damaged_library_in_the_cache_falls_back(
    cache: Path, caplog: pytest.LogCaptureFixture
) -> None:
    jit.nlp_solver(small_cost(), OPTIONS, "compiled")
    (library,) = cache.glob("nlp-*.so")
    library.write_bytes(b"not a shared library")
    with caplog.at_level(logging.WARNING, logger="swarmpc.cost.symbolic_codegen"):
        solver = jit.nlp_solver(small_cost(), OPTIONS, "compiled")
    assert "loading" in caplog.text and "failed" in caplog.text
    assert solve(solver, [1.0, 0.0]).shape == (2,)


def test_derivatives_is_validated(capsys: pytest.CaptureFixture[str]) -> None:
    assert IpoptParams().derivatives == "interpreted"
    with pytest.raises(ScenarioError) as info:
        IpoptParams(derivatives="fast")
    assert info.value.field == "solver.ipopt.derivatives"
    with pytest.raises(ValueError, match="derivatives"):
        jit.nlp_solver(small_cost(), OPTIONS, "fast")
    code = main(["-q", "validate", "example1-circle-cgwo-v1", "--set", "solver.algorithm=ipopt",
                 "--set", "solver.ipopt.derivatives=fast"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert "solver.ipopt.derivatives" in err and "fast" in err and "Traceback" not in err


@needs_compiler
def test_closed_loop_with_compiled_derivatives_flies_the_same(cache: Path) -> None:
    from swarmpc.sim.loop import simulate

    overrides = ["simulation.steps=3", "mpc.horizon=3", "solver.algorithm=ipopt"]
    plain = simulate(load_scenario("example1-circle-cgwo-v1", overrides))
    compiled = load_scenario(
        "example1-circle-cgwo-v1", [*overrides, 'solver.ipopt.derivatives="compiled"']
    )
    assert compiled.solver.params.derivatives == "compiled"
    log = simulate(compiled)
    assert list(cache.glob("nlp-*.so"))
    np.testing.assert_allclose(log.states, plain.states, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(log.cost, plain.cost, rtol=1e-12, atol=0)
