"""IPOPT on the symbolic local cost, the gradient-based baseline (optional ``swarmpc[ipopt]``).

Wächter and Biegler, "On the implementation of an interior-point filter line-search algorithm
for large-scale nonlinear programming", Mathematical Programming 106(1), 2006,
doi:10.1007/s10107-004-0559-y, called through CasADi (Andersson et al., "CasADi: a software
framework for nonlinear optimization and optimal control", Mathematical Programming Computation
11, 2019, doi:10.1007/s12532-018-0139-4) with exact derivatives of the cost of
:mod:`swarmpc.cost.symbolic`.

A solve is a multi-start ask/tell in two rounds, so it keeps every invariant of the optimizer
interface (box, warm start, best never worse, NaN never wins):

1. *screening*: P candidates (the warm start and P − 1 uniform draws) are evaluated by the numpy
   objective; the ``multi_starts`` best become IPOPT's starting points;
2. *polish*: IPOPT runs from each start on the symbolic cost (box constraints only); the
   solutions are evaluated by the numpy objective, and the best point of both rounds is the
   result. ``solver.iterations`` is not used (IPOPT stops at ``max_iter`` or ``tol``).

IPOPT needs the cost itself, not just its values, so a solve needs the problem in symbolic form
(a :class:`SymbolicProblem`, plain arrays and a compiled solver): :meth:`IPOPT.init` takes it as
``problem=``. The MPC layer builds it from a local problem and drives the solve
(:class:`swarmpc.control.solver.IpoptSolver`, behind the same ``ProblemSolver`` seam as the
population optimizers); there, after step 0 a problem with a warm start skips the screening and
gets one IPOPT run from the warm start, the shifted previous plan (``later_starts = "warm"``, the
default; ``"screened"`` screens at every step). Calling
:func:`~swarmpc.optimizers.base.minimize` on a plain numpy objective raises
:class:`~swarmpc.errors.StateError`.

CasADi is imported on first use; without it, building an :class:`IPOPT` raises
``ScenarioError("solver.algorithm", "ipopt", "casadi installed: pip install 'swarmpc[ipopt]'")``.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers.base import (
    Bounds,
    PopulationOptimizer,
    Progress,
    check_choice,
    check_count,
    check_real,
    check_warm_start,
    readonly,
)

__all__ = [
    "IPOPT",
    "IpoptParams",
    "IpoptState",
    "SymbolicProblem",
    "casadi_available",
    "symbolic_module",
]

MISSING_CASADI = "casadi installed: pip install 'swarmpc[ipopt]'"


def casadi_available() -> bool:
    """Whether ``casadi`` can be imported."""
    try:
        importlib.import_module("casadi")
    except ImportError:
        return False
    return True


def symbolic_module() -> Any:
    """The :mod:`swarmpc.cost.symbolic` module; imported late because it needs casadi and because
    it imports :mod:`swarmpc.control.mpc`, which imports this package."""
    try:
        return importlib.import_module("swarmpc.cost.symbolic")
    except ImportError:
        raise ScenarioError("solver.algorithm", "ipopt", MISSING_CASADI) from None


@dataclass(frozen=True)
class IpoptParams:
    """Parameters of the IPOPT baseline (scenario table ``[solver.ipopt]``).

    Attributes
    ----------
    multi_starts
        IPOPT runs per solve, from the best screened candidates (at most the population size).
    max_iter
        IPOPT's iteration limit per run.
    tol
        IPOPT's convergence tolerance (``tol``, > 0).
    later_starts
        ``"warm"``: after step 0, a problem with a warm start (the shifted previous plan) gets
        one IPOPT run from it and no screening; ``"screened"``: every solve screens P points and
        runs ``multi_starts`` times, as at step 0.
    derivatives
        ``"interpreted"``: CasADi evaluates the cost and its derivatives in its virtual machine;
        ``"compiled"``: as C compiled once per structure and cached on disk
        (:mod:`swarmpc.cost.symbolic_jit`; interpreted, with a warning, without a C compiler).
    """

    multi_starts: int = 4
    max_iter: int = 200
    tol: float = 1e-8
    later_starts: str = "warm"
    derivatives: str = "interpreted"

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "multi_starts", check_count(self.multi_starts, "solver.ipopt.multi_starts", 1)
        )
        object.__setattr__(self, "max_iter", check_count(self.max_iter, "solver.ipopt.max_iter", 1))
        tol = check_real(self.tol, "solver.ipopt.tol", 0.0, open_low=True)
        object.__setattr__(self, "tol", tol)
        check_choice(self.later_starts, "solver.ipopt.later_starts", ("warm", "screened"))
        check_choice(self.derivatives, "solver.ipopt.derivatives", ("interpreted", "compiled"))


@dataclass(frozen=True, eq=False)
class _CompiledNLP:
    """A parametric IPOPT solver ``solver(x0, p, lbx, ubx)`` for one problem structure."""

    solver: Any
    cost: Any  # swarmpc.cost.symbolic.SymbolicCost


@dataclass(frozen=True, eq=False)
class SymbolicProblem:
    """One local problem ready for IPOPT: the compiled solver and the parameter vector ``p``."""

    nlp: _CompiledNLP
    parameters: np.ndarray

    def cost(self, x: np.ndarray) -> np.ndarray:
        """Symbolic J at decision vectors ``x (B, D)``, shape ``(B,)`` (for checks)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        batch = self.nlp.cost.function.map(x.shape[0])
        out = batch(x.T, np.repeat(self.parameters[:, None], x.shape[0], axis=1))
        return np.asarray(out, dtype=float).reshape(x.shape[0])


@dataclass(frozen=True, eq=False)
class IpoptState:
    """State of an IPOPT solve.

    Attributes
    ----------
    bounds, rng
        Box and random source (the screening draws).
    progress
        Iteration (-1, 0 after screening, 1 after polish), evaluations told, best and trace.
    problem
        The symbolic problem.
    warm_start
        Clipped warm start (D,) or ``None``.
    starts
        IPOPT starting points, shape (K, D), chosen at screening.
    pending
        Batch asked for and not yet told: (P, D) screening, then (K, D) IPOPT solutions.
    ipopt_evaluations
        Cost evaluations made inside IPOPT (``n_call_nlp_f`` summed over the runs).
    statuses
        IPOPT return status of each run.
    single
        No screening: the first batch is the warm start alone, IPOPT runs once from it.
    """

    bounds: Bounds
    rng: np.random.Generator
    progress: Progress
    problem: SymbolicProblem
    warm_start: np.ndarray | None = None
    starts: np.ndarray | None = None
    pending: np.ndarray | None = None
    ipopt_evaluations: int = 0
    statuses: tuple[str, ...] = ()
    single: bool = False


class IPOPT(PopulationOptimizer[IpoptParams]):
    """Multi-start IPOPT with exact derivatives of the symbolic local cost.

    Evaluations per solve: P + K numpy rows plus IPOPT's own cost evaluations, K =
    ``min(multi_starts, P)``.

    Parameters
    ----------
    population_size
        P >= 4 screening candidates (field ``solver.population``).
    iterations
        Validated like the other algorithms (``solver.iterations``) and otherwise unused: a solve
        is one screening and one polish round, IPOPT's own limit is ``max_iter``.
    params
        :class:`IpoptParams`.

    Raises
    ------
    ScenarioError
        ``solver.algorithm``: casadi is not installed.
    """

    name = "ipopt"
    params_type = IpoptParams
    requires_problem: ClassVar[bool] = True
    """Marks optimizers that cannot run on a numpy objective alone (see control/solver.py)."""

    def __init__(
        self,
        population_size: int = 30,
        iterations: int = 30,
        params: IpoptParams | None = None,
    ) -> None:
        if not casadi_available():
            raise ScenarioError("solver.algorithm", "ipopt", MISSING_CASADI)
        super().__init__(population_size, iterations, params)
        self.iterations = 1
        self.multi_starts = min(self.params.multi_starts, self.population_size)
        # Memo of compiled solvers by problem structure; it never changes a result.
        self._compiled: dict[tuple[Any, ...], _CompiledNLP] = {}

    # -- symbolic problems --------------------------------------------------------------------
    def nlp_for(self, key: tuple[Any, ...], build: Callable[[], Any]) -> _CompiledNLP:
        """The compiled solver of the problem structure ``key``; ``build()`` gives its symbolic
        cost (:func:`swarmpc.cost.symbolic.symbolic_cost`) the first time ``key`` is seen."""
        nlp = self._compiled.get(key)
        if nlp is None:
            nlp = self._compiled[key] = self._compile(build())
        return nlp

    def _compile(self, symbolic_cost: Any) -> _CompiledNLP:
        options: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.params.max_iter,
            "ipopt.tol": self.params.tol,
        }
        jit = importlib.import_module("swarmpc.cost.symbolic_jit")
        solver = jit.nlp_solver(symbolic_cost, options, self.params.derivatives)
        return _CompiledNLP(solver, symbolic_cost)

    # -- ask / tell -----------------------------------------------------------------------------
    def init(
        self,
        bounds: Bounds,
        rng: np.random.Generator,
        warm_start: ArrayLike | None = None,
        problem: SymbolicProblem | None = None,
        screen: bool = True,
    ) -> IpoptState:
        """Start a solve of ``problem`` (from :meth:`symbolic`); ``warm_start`` (D,) is screened.

        With ``screen=False`` and a warm start, the first batch is the warm start alone (1, D)
        and IPOPT runs once, from it.

        Raises
        ------
        StateError
            If ``problem`` is missing: IPOPT cannot work from cost values alone.
        """
        if problem is None:
            raise StateError(
                "ipopt needs the problem in symbolic form: solve through "
                "swarmpc.control.solver.IpoptSolver (or IPOPT.init(..., problem=...)), not "
                "minimize with a numpy objective"
            )
        start = check_warm_start(warm_start, bounds)
        state = IpoptState(bounds, rng, Progress(best_x=start), problem, warm_start=start)
        if not screen and start is not None:
            state = dataclasses.replace(state, single=True)
        return state

    def ask(self, state: IpoptState) -> tuple[IpoptState, np.ndarray]:
        """Screening candidates (P, D) first, then the IPOPT solutions (K, D)."""
        self._begin_ask(state)
        if state.starts is None and state.single:
            assert state.warm_start is not None
            batch = readonly(np.array(state.warm_start[None, :]))
            return dataclasses.replace(state, pending=batch), batch
        if state.starts is None:
            draws = state.rng.random((self.population_size, state.bounds.dim))
            batch = state.bounds.from_unit(draws)
            if state.warm_start is not None:
                batch[0] = state.warm_start
            batch = readonly(batch)
            return dataclasses.replace(state, pending=batch), batch
        solutions, evaluations, statuses = self._polish(state)
        batch = readonly(solutions)
        new = dataclasses.replace(
            state,
            pending=batch,
            ipopt_evaluations=state.ipopt_evaluations + evaluations,
            statuses=statuses,
        )
        return new, batch

    def _polish(self, state: IpoptState) -> tuple[np.ndarray, int, tuple[str, ...]]:
        """Run IPOPT from every start; a failed run returns its start."""
        assert state.starts is not None
        solver = state.problem.nlp.solver
        lower, upper = state.bounds.lower, state.bounds.upper
        out = np.array(state.starts, dtype=float)
        evaluations = 0
        statuses = []
        for k, x0 in enumerate(state.starts):
            try:
                sol = solver(x0=x0, p=state.problem.parameters, lbx=lower, ubx=upper)
                x = np.asarray(sol["x"], dtype=float).reshape(-1)
                stats = solver.stats()
                status = str(stats.get("return_status", "unknown"))
                evaluations += int(stats.get("n_call_nlp_f", 0))
            except RuntimeError as error:  # IPOPT gave up (e.g. a non-finite derivative)
                x, status = x0, f"error: {str(error).splitlines()[0]}"
            if np.all(np.isfinite(x)):
                out[k] = state.bounds.clip(x)
            statuses.append(status)
        return out, evaluations, tuple(statuses)

    def tell(self, state: IpoptState, candidates: np.ndarray, costs: ArrayLike) -> IpoptState:
        """Costs of the batch; after screening, the ``multi_starts`` best become the starts."""
        x, f = self._begin_tell(state, candidates, costs)
        progress = state.progress.record(x, f)
        if state.starts is None:
            count = 1 if state.single else self.multi_starts
            starts = readonly(np.array(x[np.argsort(f, kind="stable")[:count]]))
            return dataclasses.replace(state, progress=progress, starts=starts, pending=None)
        return dataclasses.replace(state, progress=progress, pending=None)

    def evaluations(self, state: IpoptState) -> int:
        """Numpy rows told plus IPOPT's own cost evaluations."""
        return int(state.progress.evaluations) + int(state.ipopt_evaluations)

    def stop_reason(self, state: IpoptState) -> str:
        """``"ipopt: <status>"`` of the most frequent IPOPT status, or ``"screening"``."""
        if not state.statuses:
            return "screening"
        values, counts = np.unique(np.array(state.statuses), return_counts=True)
        return f"ipopt: {values[int(np.argmax(counts))]}"

