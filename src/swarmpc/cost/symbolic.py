"""The local cost J_i (docs/method.md) in CasADi symbolic form, for gradient solvers (IPOPT).

This mirrors :mod:`swarmpc.cost.terms` and :mod:`swarmpc.core.model` term by term, so that the
symbolic cost equals the numpy cost to rounding (``tests/test_ipopt.py`` checks it at random
points). It is *parametric*: everything a UAV knows at one step (its measured state and the
contents of :class:`~swarmpc.cost.terms.LocalData`) enters as one parameter vector ``p``, so one
compiled function serves every step of a run; only the structure (model, cost terms and weights,
horizon H, neighbour count J, zones) is fixed when it is built.

Non-smooth parts are kept as they are in numpy: speed clipping with ``fmin``/``fmax``, the bands
with ``fmax``, the wrap of the bearing error with ``floor``, and the no-fly penalty with its
guards as ``if_else`` (both branches are finite, so no NaN leaks into a derivative).

Requires ``casadi`` (the optional extra ``swarmpc[ipopt]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from swarmpc.core.model import UAVModel
from swarmpc.cost.base import CostFunction, CostTerm, LocalData
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.problem import LocalProblem, decision_blocks
from swarmpc.cost.zone_shapes import polygon_distance_symbolic

__all__ = [
    "ParameterLayout",
    "SymbolicCost",
    "cost_signature",
    "symbolic_cost",
    "symbolic_rollout",
]

Expr = Any  # a casadi.SX expression (casadi ships no type information)


@dataclass(frozen=True)
class ParameterLayout:
    """Order of the problem data in the parameter vector ``p`` (length :attr:`size`).

    ``p = [z0 (4), p̂_j (J·H·2, neighbour-major, then step, then x/y), mask (J), d_des (J),
    β_des (J), Σ_{l≠i} p̂_l (H·2), 1/N (1), r_p (H·2), θ_ref (H), u_prev (2), o_i (2),
    p̂_m (M·H·2, the others within reach), mask_m (M), the separation half-planes
    [n_x, n_y, b] (M·H·3, other-major, then step), t (H, the steps' times)]``; the decision
    vector has
    ``2 ceil(H / block_steps)`` entries.
    """

    horizon: int
    neighbours: int
    others: int = 0
    block_steps: int = 1

    @property
    def decisions(self) -> int:
        """Length D of the decision vector."""
        return 2 * decision_blocks(self.horizon, self.block_steps)

    def _sizes(self) -> tuple[tuple[str, int], ...]:
        h, j = self.horizon, self.neighbours
        return (
            ("state", 4),
            ("neighbour_positions", j * h * 2),
            ("neighbour_mask", j),
            ("desired_distance", j),
            ("desired_bearing", j),
            ("others_position_sum", h * 2),
            ("inverse_n", 1),
            ("reference_position", h * 2),
            ("reference_heading", h),
            ("previous_control", 2),
            ("slot_offset", 2),
            ("others_positions", self.others * h * 2),
            ("others_mask", self.others),
            ("others_planes", self.others * h * 3),
            ("times", h),
        )

    @property
    def size(self) -> int:
        """Length of ``p``."""
        return sum(n for _, n in self._sizes())

    def slices(self) -> dict[str, slice]:
        """Name → slice of ``p``."""
        out, start = {}, 0
        for name, n in self._sizes():
            out[name] = slice(start, start + n)
            start += n
        return out

    def pack(self, state: np.ndarray, data: LocalData) -> np.ndarray:
        """Parameter vector ``(size,)`` of a state ``(4,)`` and its data (no agent axis)."""
        h, j = self.horizon, self.neighbours
        others, others_mask = data.others()
        parts = (
            np.asarray(state, dtype=float).reshape(4),
            np.asarray(data.neighbour_positions, dtype=float).reshape(j * h * 2),
            np.asarray(data.neighbour_mask, dtype=float).reshape(j),
            np.asarray(data.desired_distance, dtype=float).reshape(j),
            np.asarray(data.desired_bearing, dtype=float).reshape(j),
            np.asarray(data.others_position_sum, dtype=float).reshape(h * 2),
            np.array([1.0 / data.n_uavs]),
            np.asarray(data.reference_position, dtype=float).reshape(h * 2),
            np.asarray(data.reference_heading, dtype=float).reshape(h),
            np.asarray(data.previous_control, dtype=float).reshape(2),
            np.asarray(data.slot(), dtype=float).reshape(2),
            np.asarray(others, dtype=float).reshape(self.others * h * 2),
            np.asarray(others_mask, dtype=float).reshape(self.others),
            np.asarray(data.planes(), dtype=float).reshape(self.others * h * 3),
            np.asarray(data.step_times(), dtype=float).reshape(h),
        )
        return np.concatenate(parts)

    @classmethod
    def of(cls, problem: LocalProblem) -> ParameterLayout:
        """The layout that fits ``problem`` (H from its reference, J from its neighbours, M from
        the others within reach, and its move blocking)."""
        data = problem.data
        _, others_mask = data.others()
        return cls(
            int(data.reference_heading.shape[-1]),
            int(data.neighbour_mask.shape[-1]),
            int(others_mask.shape[-1]),
            int(data.block_steps),
        )


@dataclass(frozen=True)
class _Symbols:
    """Symbolic problem data, sliced from ``p``; shapes as lists of scalar expressions."""

    state: list[Expr]
    neighbour_positions: list[list[tuple[Expr, Expr]]]  # [j][k] -> (x, y), k = 1..H
    neighbour_mask: list[Expr]
    desired_distance: list[Expr]
    desired_bearing: list[Expr]
    others_position_sum: list[tuple[Expr, Expr]]  # [k]
    inverse_n: Expr
    reference_position: list[tuple[Expr, Expr]]  # [k]
    reference_heading: list[Expr]  # [k]
    previous_control: tuple[Expr, Expr]
    slot_offset: tuple[Expr, Expr]
    others_positions: list[list[tuple[Expr, Expr]]]  # [m][k] -> (x, y), k = 1..H
    others_mask: list[Expr]
    others_planes: list[list[tuple[Expr, Expr, Expr]]]  # [m][k] -> (n_x, n_y, b)
    times: list[Expr]  # [k], s: where moving zones are

    @classmethod
    def from_vector(cls, p: Expr, layout: ParameterLayout) -> _Symbols:
        h, j = layout.horizon, layout.neighbours
        s = layout.slices()

        def seg(name: str) -> list[Expr]:
            sl = s[name]
            return [p[k] for k in range(sl.start, sl.stop)]

        nb = seg("neighbour_positions")
        others, ref = seg("others_position_sum"), seg("reference_position")
        prev = seg("previous_control")
        slot = seg("slot_offset")
        oth = seg("others_positions")
        pl = seg("others_planes")
        return cls(
            state=seg("state"),
            neighbour_positions=[
                [(nb[(m * h + k) * 2], nb[(m * h + k) * 2 + 1]) for k in range(h)] for m in range(j)
            ],
            neighbour_mask=seg("neighbour_mask"),
            desired_distance=seg("desired_distance"),
            desired_bearing=seg("desired_bearing"),
            others_position_sum=[(others[2 * k], others[2 * k + 1]) for k in range(h)],
            inverse_n=seg("inverse_n")[0],
            reference_position=[(ref[2 * k], ref[2 * k + 1]) for k in range(h)],
            reference_heading=seg("reference_heading"),
            previous_control=(prev[0], prev[1]),
            slot_offset=(slot[0], slot[1]),
            others_positions=[
                [(oth[(m * h + k) * 2], oth[(m * h + k) * 2 + 1]) for k in range(h)]
                for m in range(layout.others)
            ],
            others_mask=seg("others_mask"),
            others_planes=[
                [tuple(pl[(m * h + k) * 3 + c] for c in range(3)) for k in range(h)]
                for m in range(layout.others)
            ],
            times=seg("times"),
        )


@dataclass(frozen=True)
class _Rollout:
    """Symbolic candidate: positions and headings at k = 1..H, controls at k = 0..H−1."""

    positions: list[tuple[Expr, Expr]]
    headings: list[Expr]
    controls: list[tuple[Expr, Expr]]


def _derivative(z: Sequence[Expr], u: tuple[Expr, Expr]) -> list[Expr]:
    """ż = [v cos θ, v sin θ, ω, a] (docs/method.md)."""
    x, y, theta, v = z
    del x, y
    return [v * ca.cos(theta), v * ca.sin(theta), u[1], u[0]]


def symbolic_rollout(
    model: UAVModel, z0: Sequence[Expr], controls: Sequence[tuple[Expr, Expr]]
) -> list[list[Expr]]:
    """Roll the model forward symbolically, as :meth:`UAVModel.rollout` does numerically.

    Parameters
    ----------
    model
        The UAV model (integrator, dt, speed box).
    z0
        Initial state, 4 scalar expressions ``[x, y, θ, v]``.
    controls
        H pairs ``(a_k, ω_k)``.

    Returns
    -------
    list
        States ``z(0..H)``, H+1 lists of 4 expressions; the speed is clipped after every step
        with ``fmin``/``fmax`` exactly like ``np.clip``.
    """
    dt = model.dt
    out = [list(z0)]
    z = list(z0)
    for u in controls:
        if model.integrator == "euler":
            nxt = [zi + dt * di for zi, di in zip(z, _derivative(z, u), strict=True)]
        else:
            k1 = _derivative(z, u)
            k2 = _derivative([zi + 0.5 * dt * ki for zi, ki in zip(z, k1, strict=True)], u)
            k3 = _derivative([zi + 0.5 * dt * ki for zi, ki in zip(z, k2, strict=True)], u)
            k4 = _derivative([zi + dt * ki for zi, ki in zip(z, k3, strict=True)], u)
            nxt = [
                zi + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + d)
                for zi, a, b, c, d in zip(z, k1, k2, k3, k4, strict=True)
            ]
        nxt[3] = ca.fmin(ca.fmax(nxt[3], model.speed_min), model.speed_max)
        out.append(nxt)
        z = nxt
    return out


def _term_expression(term: CostTerm, cand: _Rollout, sym: _Symbols) -> Expr:
    builder = getattr(term, "symbolic", None)
    if builder is None:
        raise TypeError(f"no symbolic form of cost term {term.name!r} ({type(term).__name__})")
    return builder(cand, sym)


def cost_signature(
    model: UAVModel,
    cost: CostFunction,
    layout: ParameterLayout,
    constraints: Constraints | None = None,
) -> tuple[Any, ...]:
    """A hashable key of everything that fixes the symbolic structure (for caching solvers)."""
    terms = []
    for term in cost.terms:
        fields = {k: v for k, v in vars(term).items() if k != "zones"}
        zones = getattr(term, "zones", None)
        zone_key = None if zones is None else zones.key()
        terms.append((type(term).__name__, tuple(sorted(fields.items())), repr(zone_key)))
    weights = tuple(sorted((k, float(v)) for k, v in cost.weights.items()))
    shape = None
    if constraints is not None:
        z = constraints.zones
        shape = (constraints.separation_steps, z.key(), constraints.zone_margin)
    return (model, tuple(terms), weights, layout, repr(shape))


@dataclass(frozen=True, eq=False)
class SymbolicCost:
    """J_i as a CasADi function ``function(x (2H,), p (layout.size,)) -> J`` (scalar).

    Attributes
    ----------
    function
        The ``casadi.Function`` ``"J"``, inputs ``x`` and ``p``.
    x, p, expression
        Its symbolic input vectors and output (``casadi.SX``), for building an NLP.
    constraints
        The constraints g(x, p) ≥ 0 of the problem (``casadi.SX``, possibly empty): squared
        distance minus squared keep-out to every other UAV over the separation look-ahead, and
        squared distance minus squared radius to every zone over the horizon
        (:mod:`swarmpc.cost.constraints`).
    layout
        How :meth:`parameters` packs a :class:`~swarmpc.control.mpc.LocalProblem` into ``p``.
    """

    function: Any
    x: Any
    p: Any
    expression: Any
    layout: ParameterLayout
    constraints: Any = None

    def parameters(self, problem: LocalProblem) -> np.ndarray:
        """The parameter vector ``(layout.size,)`` of ``problem``."""
        if ParameterLayout.of(problem) != self.layout:
            raise ValueError(
                f"problem {problem.name!r} has layout {ParameterLayout.of(problem)}, "
                f"this cost was built for {self.layout}"
            )
        return self.layout.pack(problem.state, problem.data)

    def __call__(self, x: np.ndarray, problem: LocalProblem) -> np.ndarray:
        """Numeric J of decision vectors ``x (B, 2H)`` for ``problem``, shape ``(B,)``."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        p = self.parameters(problem)
        batch = self.function.map(x.shape[0])
        out = batch(x.T, np.repeat(p[:, None], x.shape[0], axis=1))
        return np.asarray(out, dtype=float).reshape(x.shape[0])


def symbolic_cost(
    model: UAVModel,
    cost: CostFunction,
    layout: ParameterLayout,
    constraints: Constraints | None = None,
) -> SymbolicCost:
    """Build J_i (docs/method.md) symbolically for one problem structure.

    Parameters
    ----------
    model
        UAV model used for the rollout (Euler or RK4, speed clipping).
    cost
        The weighted cost (terms with weight 0 are left out, as :meth:`CostFunction.total` does).
    layout
        Horizon H and neighbour count J of the problems it will serve.
    constraints
        The separation look-ahead and the zones, as constraints of the NLP (None: none).

    Returns
    -------
    SymbolicCost

    Raises
    ------
    TypeError
        If ``cost`` holds a term with no symbolic form.
    """
    h, block = layout.horizon, layout.block_steps
    n_blocks = layout.decisions // 2
    x = ca.SX.sym("x", layout.decisions)
    p = ca.SX.sym("p", layout.size)
    sym = _Symbols.from_vector(p, layout)
    # X = [a_0..a_{D/2-1}, ω_0..ω_{D/2-1}]; decision k // block drives step k.
    controls = [(x[k // block], x[n_blocks + k // block]) for k in range(h)]
    states = symbolic_rollout(model, sym.state, controls)
    cand = _Rollout(
        positions=[(z[0], z[1]) for z in states[1:]],
        headings=[z[2] for z in states[1:]],
        controls=controls,
    )
    total: Expr = ca.SX(0.0)
    for term in cost.terms:
        weight = float(cost.weights[term.name])
        if weight == 0.0:
            continue
        total = total + weight * _term_expression(term, cand, sym)
    function = ca.Function("J", [x, p], [total], ["x", "p"], ["J"])
    g = _constraint_expressions(cand, sym, constraints)
    return SymbolicCost(function=function, x=x, p=p, expression=total, layout=layout,
                        constraints=ca.vertcat(*g) if g else None)  # fmt: skip


def _constraint_expressions(
    cand: _Rollout, sym: _Symbols, constraints: Constraints | None
) -> list[Expr]:
    """g ≥ 0 of :class:`~swarmpc.cost.constraints.Constraints`: b − n · p for each separation
    half-plane (linear; [0, 0, 0], padding or separation off, gives 0 ≥ 0, always true), and
    each zone's distances (squared for circles, to stay smooth)."""
    if constraints is None:
        return []
    g: list[Expr] = []
    steps = min(constraints.separation_steps, len(cand.positions))
    for planes in sym.others_planes:
        for (px, py), (nx, ny, b) in zip(cand.positions[:steps], planes[:steps], strict=True):
            g.append(b - nx * px - ny * py)
    zones = constraints.zones
    margin = constraints.zone_margin
    for z in range(len(zones)):
        cx, cy = (float(v) for v in zones.centers[z])
        vx, vy = (float(v) for v in zones.velocity(z))
        radius = float(zones.radii[z]) + margin
        vertices = zones.polygon(z)
        for (px, py), t in zip(cand.positions, sym.times, strict=True):
            if zones.moving:  # the candidate in the zone's frame at t = 0
                px, py = px - vx * t, py - vy * t
            if vertices is None:
                g.append((px - cx) ** 2 + (py - cy) ** 2 - radius * radius)
            else:  # outside by the margin: −s − margin ≥ 0 (piecewise smooth)
                g.append(-polygon_distance_symbolic(px, py, vertices)[0] - margin)
    return g
