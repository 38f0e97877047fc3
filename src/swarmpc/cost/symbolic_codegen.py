"""IPOPT's NLP functions as compiled C, built once per problem structure and cached on disk.

CasADi evaluates an SX function (the cost, its gradient and its Hessian) in a virtual machine
by default. With ``[solver.ipopt] derivatives = "compiled"`` the NLP functions IPOPT calls
(``nlp_f``, ``nlp_grad_f``, ``nlp_hess_l`` and the others ``nlpsol`` asks for at set-up) are
written as C by CasADi's code generator, compiled to a shared library with the system C
compiler and loaded with ``casadi.nlpsol(name, "ipopt", "<library>.so")`` (CasADi's documented
route for code-generated NLPs).

The library is cached in ``$SWARMPC_CACHE_DIR/ipopt`` (default ``~/.cache/swarmpc/ipopt``,
``$XDG_CACHE_HOME`` respected), named by a hash of the cost function's serialized expression,
the casadi version, the compiler and its flags: one compile serves every step of a run and
every later run of the same structure (model, terms, weights, horizon, neighbour count, zones).
Compiling is slow (seconds to a minute per structure, measured in benchmarks/RESULTS.md
section 9) and the gain per solve is the function evaluations only, so it is off by default.

Without a C compiler, or when the compile fails, the solver falls back to CasADi's virtual
machine with a logged warning; the results are the same either way (the C code does the same
operations in the same order).
"""

from __future__ import annotations

import hashlib
import logging
import os
import shlex
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca

from swarmpc.cost.symbolic import SymbolicCost

__all__ = [
    "COMPILE_FLAGS",
    "DERIVATIVES",
    "c_compiler",
    "cache_folder",
    "compiled_library",
    "nlp_solver",
]

logger = logging.getLogger(__name__)

DERIVATIVES = ("interpreted", "compiled")
"""Values of ``[solver.ipopt] derivatives``."""

# -O1, not -O2: on Example 3 it compiles in about half the time and its functions run about
# 25 % slower than at -O2 (benchmarks/RESULTS.md section 9); every new structure compiles anew.
COMPILE_FLAGS = ("-O1", "-fPIC", "-shared")
# Longest compile allowed before falling back (Example 3: 30-50 s at -O1 on a loaded machine).
COMPILE_TIMEOUT_S = 900.0


def cache_folder() -> Path:
    """Where compiled libraries are kept: ``$SWARMPC_CACHE_DIR/ipopt``, else
    ``$XDG_CACHE_HOME/swarmpc/ipopt``, else ``~/.cache/swarmpc/ipopt``."""
    root = os.environ.get("SWARMPC_CACHE_DIR")
    if root:
        return Path(root) / "ipopt"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "swarmpc" / "ipopt"


def c_compiler() -> list[str] | None:
    """The C compiler command (``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on the path),
    or ``None`` when there is none."""
    wanted = os.environ.get("CC")
    if wanted:
        command = shlex.split(wanted)
        found = shutil.which(command[0]) if command else None
        return [found, *command[1:]] if found else None
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    return None


def _key(cost: SymbolicCost, compiler: list[str]) -> str:
    """Hash naming the library: the expression itself and the constraints (so any change of
    structure gives a new library), the casadi version (the generated code and its loader must
    match) and the compile command."""
    digest = hashlib.sha256()
    version = str(getattr(ca, "__version__", "unknown"))
    for part in (version, " ".join(compiler), " ".join(COMPILE_FLAGS)):
        digest.update(part.encode())
        digest.update(b"\0")
    digest.update(cost.function.serialize().encode())
    constraints = getattr(cost, "constraints", None)
    if constraints is not None:
        g = ca.Function("g", [cost.x, cost.p], [constraints])
        digest.update(b"\0g")
        digest.update(g.serialize().encode())
    return digest.hexdigest()[:32]


def compiled_library(solver: Any, cost: SymbolicCost, folder: Path | None = None) -> Path | None:
    """The shared library of ``solver``'s NLP functions, compiled now or found in the cache.

    Parameters
    ----------
    solver
        An interpreted ``casadi.nlpsol`` IPOPT solver of ``cost`` (its functions are generated).
    cost
        The symbolic cost it solves (its expression keys the cache).
    folder
        Cache folder (default :func:`cache_folder`).

    Returns
    -------
    Path or None
        The library, or ``None`` (with a logged warning) when there is no C compiler or the
        compile failed.
    """
    compiler = c_compiler()
    if compiler is None:
        logger.warning(
            "ipopt: derivatives = 'compiled' needs a C compiler (set CC, or install cc/gcc); "
            "using CasADi's interpreted derivatives"
        )
        return None
    folder = cache_folder() if folder is None else folder
    library = folder / f"nlp-{_key(cost, compiler)}.so"
    if library.is_file():
        return library
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix="build-") as tmp:
            start = time.perf_counter()
            generator = ca.CodeGenerator("nlp.c")
            generator.add(solver.oracle())  # the loader looks for the "nlp" function itself
            for name in solver.get_function():
                generator.add(solver.get_function(name))
            generator.generate(tmp + os.sep)
            built = Path(tmp) / "nlp.so"
            command = [*compiler, *COMPILE_FLAGS, str(Path(tmp) / "nlp.c"), "-o", str(built)]
            done = subprocess.run(
                command, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S, check=False
            )
            if done.returncode != 0:
                lines = (done.stderr or done.stdout).strip().splitlines()
                reason = lines[0] if lines else f"exit code {done.returncode}"
                logger.warning(
                    "ipopt: compiling the derivatives failed (%s); using CasADi's interpreted "
                    "derivatives",
                    reason,
                )
                return None
            # Atomic: a concurrent run compiling the same structure replaces it with the same.
            os.replace(built, library)
            logger.info(
                "ipopt: compiled the derivatives in %.1f s into %s",
                time.perf_counter() - start,
                library,
            )
    except (OSError, subprocess.SubprocessError) as error:
        logger.warning(
            "ipopt: compiling the derivatives failed (%s); using CasADi's interpreted derivatives",
            error,
        )
        return None
    return library


def nlp_solver(
    cost: SymbolicCost,
    options: dict[str, Any],
    derivatives: str = "interpreted",
    folder: Path | None = None,
) -> Any:
    """The parametric IPOPT solver ``solver(x0, p, lbx, ubx[, lbg, ubg])`` of ``cost``: box
    bounds, and ``cost.constraints`` g ≥ 0 when it has any.

    Parameters
    ----------
    cost
        The symbolic local cost.
    options
        ``casadi.nlpsol`` options (IPOPT's included).
    derivatives
        ``"interpreted"`` (CasADi's virtual machine) or ``"compiled"`` (a cached C library, see
        the module docstring; falls back to interpreted without a compiler).
    folder
        Cache folder of the compiled libraries (default :func:`cache_folder`).

    Returns
    -------
    casadi.Function
    """
    if derivatives not in DERIVATIVES:
        raise ValueError(f"derivatives must be one of {DERIVATIVES}, got {derivatives!r}")
    nlp = {"x": cost.x, "p": cost.p, "f": cost.expression}
    constraints = getattr(cost, "constraints", None)  # a cost of a test may have none
    if constraints is not None:
        nlp["g"] = constraints
    solver = ca.nlpsol("ipopt", "ipopt", nlp, options)
    if derivatives == "interpreted":
        return solver
    library = compiled_library(solver, cost, folder)
    if library is None:
        return solver
    try:
        return ca.nlpsol("ipopt", "ipopt", str(library), options)
    except RuntimeError as error:  # a library that does not load (damaged cache, say)
        reason = str(error).strip().splitlines()[0] if str(error).strip() else "load failed"
        logger.warning(
            "ipopt: loading %s failed (%s); using CasADi's interpreted derivatives",
            library,
            reason,
        )
        return solver
