"""IPOPT on the symbolic local cost, the gradient-based baseline (optional ``swarmpc[ipopt]``).

Wächter and Biegler, "On the implementation of an interior-point filter line-search algorithm
for large-scale nonlinear programming", Mathematical Programming 106(1), 2006,
doi:10.1007/s10107-004-0559-y, called through CasADi (Andersson et al., "CasADi: a software
framework for nonlinear optimization and optimal control", Mathematical Programming Computation
11, 2019, doi:10.1007/s12532-018-0139-4) with exact derivatives of the cost of
:mod:`swarmpc.cost.symbolic`.

A solve is a multi-start ask/tell in two rounds over A problems at once, so it keeps every
invariant of the optimizer interface (box, warm start, best never worse, NaN never wins):

1. *screening*: per problem P candidates (the warm start and P − 1 uniform draws) are evaluated by
   the numpy objective; the ``multi_starts`` best become IPOPT's starting points;
2. *polish*: IPOPT runs from each start on the problem's symbolic cost (box constraints only);
   the solutions are evaluated by the numpy objective, and the best point of both rounds is the
   result. IPOPT stops at ``max_iter`` or ``tol``; ``solver.iterations`` does not apply (the
   ``iterations`` of this optimizer is its one polish round).

IPOPT needs the cost itself, not just its values, so a solve needs each problem in symbolic form
(a :class:`SymbolicProblem`: a compiled solver and its parameter vector): :meth:`IPOPT.init_many`
takes them as ``problems=``. The MPC layer builds them from its local problems and drives the
solve with :func:`~swarmpc.optimizers.base.run` (:class:`swarmpc.control.solver.IpoptSolver`,
behind the same ``ProblemSolver`` seam as the population optimizers); there, after step 0 a
problem with a warm start skips the screening and gets one IPOPT run from the warm start, the
shifted previous plan (``later_starts = "warm"``, the default; ``"screened"`` screens at every
step). Problems whose batches differ in size (one screened beside one warm) are padded with
their last row; the padding's costs are dropped. Without ``problems``
(e.g. :func:`~swarmpc.optimizers.base.minimize` on a plain numpy objective) ``init_many`` raises
:class:`~swarmpc.errors.StateError`.

CasADi is imported on first use; without it, building an :class:`IPOPT` raises
``ScenarioError("solver.algorithm", "ipopt", "casadi installed: pip install 'swarmpc[ipopt]'")``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers.base import OptimizeResult, Rngs, WarmRows
from swarmpc.optimizers.box import Bounds, Boxes, readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    PopulationState,
    check_choice,
    check_count,
    check_real,
    evolve,
)
from swarmpc.optimizers.progress import Progress, WarmStarts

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
        (:mod:`swarmpc.cost.symbolic_codegen`; interpreted, with a warning, without a C compiler).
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
class IpoptState(PopulationState):
    """State of A IPOPT solves in lockstep: :class:`PopulationState` (the generators draw the
    screening; iteration 0 is the screening, 1 the polish; pending batches are padded) and

    Attributes
    ----------
    problems
        The A symbolic problems.
    screen
        Which problems are screened, shape (A,); the others (a warm start and
        ``screen=False``) get the warm start alone as first batch and one IPOPT run from it.
    rows
        Real rows of each problem in the pending batch, shape (A,).
    told
        Rows told so far per problem, shape (A,).
    starts
        IPOPT starting points of each problem, shape (K_a, D), chosen at screening.
    ipopt_evaluations
        Cost evaluations made inside IPOPT (``n_call_nlp_f`` summed over the runs), per problem.
    statuses
        IPOPT return status of each run, per problem.
    """

    problems: tuple[SymbolicProblem, ...] = ()
    screen: np.ndarray | None = None
    rows: np.ndarray | None = None
    told: np.ndarray | None = None
    starts: tuple[np.ndarray, ...] | None = None
    ipopt_evaluations: np.ndarray | None = None
    statuses: tuple[tuple[str, ...], ...] = ()


def _padded(batches: Sequence[np.ndarray]) -> np.ndarray:
    """Batches (B_a, D) stacked into (A, max B_a, D), each padded with its last row."""
    size = max(b.shape[0] for b in batches)
    return np.stack([np.concatenate((b, np.repeat(b[-1:], size - b.shape[0], 0))) for b in batches])


class IPOPT(PopulationOptimizer[IpoptState, IpoptParams]):
    """Multi-start IPOPT with exact derivatives of the symbolic local cost.

    Evaluations per solve: P + K numpy rows plus IPOPT's own cost evaluations, K =
    ``min(multi_starts, P)``.

    Parameters
    ----------
    population_size
        P >= 4 screening candidates (field ``solver.population``).
    iterations
        Validated like the other algorithms (``solver.iterations``); a solve is always one
        screening and one polish round (``self.iterations == 1``), IPOPT's own limit is
        ``max_iter``.
    params
        :class:`IpoptParams`.

    Raises
    ------
    ScenarioError
        ``solver.algorithm``: casadi is not installed.
    """

    name = "ipopt"
    params_type = IpoptParams
    state_type = IpoptState
    requires_problem = True
    iterations = 1

    def __init__(
        self,
        population_size: int = 30,
        iterations: int = 30,
        params: IpoptParams | None = None,
    ) -> None:
        if not casadi_available():
            raise ScenarioError("solver.algorithm", "ipopt", MISSING_CASADI)
        self.population_size = check_count(population_size, "solver.population", 4)
        check_count(iterations, "solver.iterations", 1)
        if params is not None and not isinstance(params, IpoptParams):
            raise TypeError(f"params must be IpoptParams, got {type(params).__name__}")
        self.params = params if params is not None else IpoptParams()
        self.multi_starts = min(self.params.multi_starts, self.population_size)
        # Memo of compiled solvers by problem structure; it never changes a result.
        self._compiled: dict[tuple[Any, ...], _CompiledNLP] = {}

    def __repr__(self) -> str:
        return f"IPOPT(population_size={self.population_size}, params={self.params!r})"

    # -- symbolic problems --------------------------------------------------------------------
    def nlp_for(self, key: tuple[Any, ...], build: Callable[[], Any]) -> _CompiledNLP:
        """The compiled solver of the problem structure ``key``; ``build()`` gives its symbolic
        cost the first time ``key`` is seen: an object with CasADi ``x``, ``p``, ``expression``
        and ``function`` (``J(x, p)``), e.g. :func:`swarmpc.cost.symbolic.symbolic_cost`."""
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
        jit = importlib.import_module("swarmpc.cost.symbolic_codegen")
        solver = jit.nlp_solver(symbolic_cost, options, self.params.derivatives)
        return _CompiledNLP(solver, symbolic_cost)

    # -- ask / tell -----------------------------------------------------------------------------
    def init_many(
        self,
        boxes: Boxes,
        rngs: Rngs,
        warm_starts: WarmRows = None,
        problems: Sequence[SymbolicProblem] | None = None,
        screen: Sequence[bool] | None = None,
    ) -> IpoptState:
        """Start A solves of ``problems`` (one :class:`SymbolicProblem` each).

        ``screen[a] = False`` with a warm start: the first batch of problem a is the warm start
        alone and IPOPT runs once, from it (default: every problem is screened).

        Raises
        ------
        StateError
            If ``problems`` is missing or of the wrong length: IPOPT cannot work from cost
            values alone.
        """
        if problems is None or len(problems) != boxes.count or len(rngs) != boxes.count:
            raise StateError(
                "ipopt needs one problem in symbolic form per problem solved: solve through "
                "swarmpc.control.solver.IpoptSolver (or IPOPT.init_many(..., problems=...)), "
                "not minimize with a numpy objective"
            )
        warm = WarmStarts.of(warm_starts, boxes)
        wanted = np.ones(boxes.count, bool) if screen is None else np.array(screen, bool)
        count = np.zeros(boxes.count, dtype=int)
        return IpoptState(
            boxes,
            tuple(rngs),
            Progress.start(warm),
            warm,
            problems=tuple(problems),
            screen=readonly(wanted | ~warm.given),
            rows=count,
            told=count,
        )

    def _ask(self, state: IpoptState) -> tuple[IpoptState, np.ndarray]:
        """Screening candidates (P, D) (or the warm start alone) per problem first, then the
        IPOPT solutions (K_a, D); padded to (A, B, D)."""
        assert state.screen is not None
        if state.starts is None:
            batches = []
            for a, (rng, box) in enumerate(zip(state.rngs, state.boxes.bounds, strict=True)):
                if not state.screen[a]:
                    batches.append(state.warm.points[a : a + 1])
                    continue
                batch = box.from_unit(rng.random((self.population_size, box.dim)))
                if state.warm.given[a]:
                    batch[0] = state.warm.points[a]
                batches.append(batch)
            rows = np.array([b.shape[0] for b in batches])
            return evolve(state, rows=rows), _padded(batches)
        runs = [
            self._polish(problem, starts, box)
            for problem, starts, box in zip(
                state.problems, state.starts, state.boxes.bounds, strict=True
            )
        ]
        batch = _padded([r[0] for r in runs])
        new = evolve(
            state,
            rows=np.array([r[0].shape[0] for r in runs]),
            ipopt_evaluations=np.array([r[1] for r in runs]),
            statuses=tuple(r[2] for r in runs),
        )
        return new, batch

    def _polish(
        self, problem: SymbolicProblem, starts: np.ndarray, bounds: Bounds
    ) -> tuple[np.ndarray, int, tuple[str, ...]]:
        """Run IPOPT from every start; a failed run returns its start."""
        solver = problem.nlp.solver
        extra: dict[str, Any] = {}
        g = getattr(problem.nlp.cost, "constraints", None)
        if g is not None:  # the constraints g(x) ≥ 0
            extra = {"lbg": 0.0, "ubg": np.inf}
        out = np.array(starts, dtype=float)
        evaluations = 0
        statuses = []
        for k, x0 in enumerate(starts):
            try:
                sol = solver(x0=x0, p=problem.parameters, lbx=bounds.lower, ubx=bounds.upper,
                             **extra)  # fmt: skip
                x = np.asarray(sol["x"], dtype=float).reshape(-1)
                stats = solver.stats()
                status = str(stats.get("return_status", "unknown"))
                evaluations += int(stats.get("n_call_nlp_f", 0))
            except RuntimeError as error:  # IPOPT gave up (e.g. a non-finite derivative)
                x, status = x0, f"error: {str(error).splitlines()[0]}"
            if np.all(np.isfinite(x)):
                out[k] = bounds.clip(x)
            statuses.append(status)
        return out, evaluations, tuple(statuses)

    def _tell(self, state: IpoptState, candidates: np.ndarray, costs: np.ndarray) -> IpoptState:
        """Costs (A, B) of the batches; after screening, the ``multi_starts`` best of each
        problem become its starts. Costs of padding rows are dropped."""
        f = costs
        assert state.rows is not None and state.told is not None
        f[np.arange(f.shape[1])[None, :] >= state.rows[:, None]] = np.inf
        progress = state.progress.record(candidates, f)
        told = state.told + state.rows
        if state.starts is not None:
            return evolve(state, progress=progress, told=told)
        starts = tuple(
            readonly(np.array(x[np.argsort(c[:n], kind="stable")[: self.multi_starts]]))
            for x, c, n in zip(candidates, f, state.rows, strict=True)
        )
        return evolve(state, progress=progress, told=told, starts=starts)

    def results(self, state: IpoptState) -> list[OptimizeResult]:
        """One result per problem; evaluations count the numpy rows told plus IPOPT's own
        cost evaluations, the stop reason is ``"ipopt: <status>"`` of the most frequent IPOPT
        status of the problem's runs (``"screening"`` before the polish)."""
        inside = state.ipopt_evaluations
        assert state.told is not None
        evaluations = state.told + (0 if inside is None else inside)
        reasons = [_stop_reason(s) for s in state.statuses] or ["screening"] * state.boxes.count
        return state.progress.results(state.boxes, [int(e) for e in evaluations], reasons)


def _stop_reason(statuses: tuple[str, ...]) -> str:
    values, counts = np.unique(np.array(statuses), return_counts=True)
    return f"ipopt: {values[int(np.argmax(counts))]}"
