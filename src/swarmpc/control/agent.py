"""One UAV's controller (docs/method.md).

An :class:`Agent` knows its own measured state, its own plan and the messages it received. It
never reads another agent's memory, so the same code can run as a separate networked process;
only the transport that carries :class:`~swarmpc.control.messages.PlanMessage` objects differs.

Per step the driver calls, in order: :meth:`Agent.measure`, then messages go out and in through
:meth:`Agent.outbox` / :meth:`Agent.receive` until nothing new is sent, then :meth:`Agent.decide`,
:meth:`Agent.problem` and :meth:`Agent.adopt` if it solves, and finally :meth:`Agent.next_control`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from swarmpc.control.agent_spec import AgentSpec, agent_key
from swarmpc.control.formation_targets import FormationTargets
from swarmpc.control.held import SharedHeld
from swarmpc.control.messages import PlanMessage, RelayBuffer
from swarmpc.control.mpc import LocalProblem, Plan, batched_objective, decode, encode
from swarmpc.control.near_planes import near_planes
from swarmpc.control.safety import right_of_way
from swarmpc.control.sides import side_rule
from swarmpc.control.triggers import TriggerDecision, TriggerSnapshot
from swarmpc.core.formation import link_measures
from swarmpc.core.model import THETA
from swarmpc.cost.constraints import INFEASIBLE
from swarmpc.cost.no_fly import heading_into
from swarmpc.cost.terms import LocalData
from swarmpc.optimizers.base import OptimizeResult

__all__ = ["Agent", "AgentSpec", "agent_key"]


@dataclass
class _Knowledge:
    """Estimates built from the messages held at one step."""

    data: LocalData
    neighbour_estimates: dict[str, np.ndarray]  # name -> (H+1, 4) states at t..t+H
    others_now: np.ndarray  # (M, 2) positions of the other known UAVs at t


class Agent:
    """UAV i's distributed MPC controller."""

    def __init__(self, spec: AgentSpec, initial_state: np.ndarray) -> None:
        self.spec = spec
        self.state = np.asarray(initial_state, dtype=float).copy()
        self.plan = Plan.initial(spec.horizon)
        self.previous_control = np.zeros(2)
        self.buffer = RelayBuffer(spec.name, spec.relay_delay_steps)
        self._knowledge: tuple[int, _Knowledge] | None = None
        self._sent: tuple[Plan, PlanMessage] | None = None  # own last message, and its plan
        # (step, plan, state) and the shifted plan, own path and margins of it (_own_path)
        self._own: tuple[tuple[object, ...], tuple[np.ndarray, ...]] | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    # -- measure and exchange -------------------------------------------------------------
    def measure(self, state: np.ndarray) -> None:
        """Take the measured state ``(4,)`` at the start of the step."""
        state = np.asarray(state, dtype=float)
        if state.shape != (4,) or not np.all(np.isfinite(state)):
            from swarmpc.errors import StateError

            raise StateError(f"{self.name}: measured state must be 4 finite numbers, got {state}")
        self.state = state.copy()
        self._knowledge = None

    def assumed_controls(self, step: int) -> np.ndarray:
        """û_i: the unused rest of the plan padded to H by holding the last element, ``(H, 2)``."""
        return self.plan.shifted(step, self.spec.horizon)

    def outbox(self, step: int, first_round: bool) -> list[PlanMessage]:
        """Messages to send to the neighbours in this exchange round."""
        out = self.buffer.to_forward(step)
        if first_round:
            own = PlanMessage(self.name, step, self.state.copy(), self.assumed_controls(step))
            self._sent = (self.plan, own)
            out.insert(0, own)
        return out

    def _own_path(self, step: int) -> tuple[np.ndarray, ...]:
        """The shifted plan ``(H, 2)``, the own predicted positions at steps 1..H ``(H, 2)``
        and the separation's margins R(k) of that plan ``(H,)`` (read-only; computed once per
        step, plan and measured state)."""
        key = (step, self.plan, self.state)
        if self._own is not None and all(a is b for a, b in zip(self._own[0], key, strict=True)):
            return self._own[1]
        plan = self.assumed_controls(step)
        own = self._own_states(step, plan)[1:, :2]
        sep = self.spec.separation
        margins = sep.margins(plan) if sep is not None else np.zeros(plan.shape[0])
        for a in (plan, margins):
            a.setflags(write=False)
        self._own = (key, (plan, own, margins))
        return plan, own, margins

    def _own_states(self, step: int, controls: np.ndarray) -> np.ndarray:
        """Own predicted states ``(H+1, 4)`` from the measured state under ``controls`` (the
        shifted plan, ``(H, 2)``): the estimate of the message this UAV sent at ``step``, when
        it holds the same state and plan (the same rollout, computed once and shared with its
        receivers), else the rollout."""
        sent = self._sent
        if (
            sent is not None
            and sent[0] is self.plan
            and sent[1].step == step
            and np.array_equal(sent[1].state, self.state)
        ):
            return sent[1].estimate(self.spec.model, step, self.spec.horizon)
        return self.spec.model.rollout(self.state, controls)

    def receive(self, messages: list[PlanMessage], step: int) -> int:
        """Store the newer messages; returns how many were new."""
        self._knowledge = None
        return self.buffer.receive(messages, step)

    def hold(self, messages: dict[str, PlanMessage], shared: SharedHeld | None = None) -> None:
        """Hold ``messages`` (sender → message) at the end of an exchange done elsewhere
        (:class:`swarmpc.sim.flood.Flood`); ``shared``: they are the table's messages but
        this UAV's own."""
        self._knowledge = None
        self.buffer.hold(messages, shared)

    # -- estimates ------------------------------------------------------------------------
    def _know(self, step: int) -> _Knowledge:
        if self._knowledge is not None and self._knowledge[0] == step:
            return self._knowledge[1]
        spec = self.spec
        h = spec.horizon
        model = spec.model
        shared = self.buffer.shared
        if shared is not None and shared.step == step:  # the step's messages of all the others
            return self._know_shared(step, shared)
        estimates = {s: m.estimate(model, step, h) for s, m in self._fresh(step)}
        if estimates:
            # (M, H+1, 2), contiguous: the estimates stacked whole, then their positions.
            stacked = np.ascontiguousarray(np.stack(list(estimates.values()))[..., :2])
            others_sum = stacked[:, 1:].sum(axis=0)
            others_now = stacked[:, 0]
        else:
            others_sum = np.zeros((h, 2))
            others_now = np.zeros((0, 2))
        # The centre is the mean over the UAVs this one knows about (all of them once messages
        # from every UAV have arrived; fewer only while relayed messages are still on the way).
        n_known = 1 + len(estimates)
        times = (step + np.arange(1, h + 1)) * model.dt
        stale = [n for n in self.buffer.newest if n not in estimates]
        targets = spec.targets(step)
        if stale and targets.slot_offsets:  # a UAV went silent (lost messages, crashed agent)
            others_sum = others_sum + targets.stale_slots(stale, estimates, spec.reference,
                                                          times)  # fmt: skip
            n_known += len(stale)
        # Separation: only the UAVs whose estimated paths come within reach of this UAV's own
        # (its plan shifted, what the others hold of it) enter the term and the constraint
        # (SeparationReach); every message held counts, stale ones too, with a keep-out widened
        # by its age (SafetyPolicy.keepout).
        held = sorted(self.buffer.newest.items())
        paths = np.stack(
            [(estimates[s] if s in estimates else m.estimate(model, step, h))[:, :2]
             for s, m in held]
        ) if spec.separation is not None and held else np.zeros((0, h + 1, 2))  # fmt: skip
        ages = np.array([step - m.step for _, m in held])
        return self._remember(step, estimates, others_sum, others_now, n_known, times, targets,
                              paths, ages, [s for s, _ in held], None,
                              np.arange(1, len(held) + 1))  # fmt: skip

    def _know_shared(self, step: int, shared: SharedHeld) -> _Knowledge:
        """:meth:`_know` from the table of the step's messages, of which this UAV holds all
        but its own: the same local problem, to the bit, in array operations."""
        spec, h, model = self.spec, self.spec.horizon, self.spec.model
        i = shared.index[self.name]
        every = shared.estimates(model, h)
        estimates = {n: every[shared.index[n]] for n in spec.neighbours if n in shared.index}
        others_sum = shared.others_sum(i, model, h)
        rows = np.zeros(0, dtype=int)
        if spec.separation is not None:
            # Only the others whose paths come within the test's largest reach can enter.
            _, own, margins = self._own_path(step)
            safety = spec.safety
            keep = safety.keepout(np.zeros(1))[0] if safety is not None else 0.0
            least = safety.shares(np.zeros(2), np.array([True, False])).min() if (
                safety is not None) else 1.0  # fmt: skip
            sep = spec.separation
            reach = sep.min_distance + margins.max() / least + max(keep - sep.min_distance, 0.0)
            rows = shared.within(i, own, reach, model, h)
        times = (step + np.arange(1, h + 1)) * model.dt
        return self._remember(step, estimates, others_sum, np.delete(every[:, 0, :2], i, axis=0),
                              len(shared.senders), times, spec.targets(step), every[rows, :, :2],
                              np.zeros(rows.shape[0], dtype=int),
                              [shared.senders[r] for r in rows], (every, i, shared.boxes(model, h)),
                              rows)  # fmt: skip

    def _remember(
        self,
        step: int,
        estimates: dict[str, np.ndarray],
        others_sum: np.ndarray,
        others_now: np.ndarray,
        n_known: int,
        times: np.ndarray,
        targets: FormationTargets,
        paths: np.ndarray,
        ages: np.ndarray,
        names: list[str],
        table: tuple[np.ndarray, int, np.ndarray] | None,
        rows: np.ndarray,
    ) -> _Knowledge:
        """The local data from the estimates held (sender → ``(H+1, 4)``, the neighbours' at
        least), and the estimated positions ``paths (M, H+1, 2)`` at steps t..t+H, ``ages (M,)``
        and senders of the others that may enter the separation term; kept for the step.

        ``table`` is the step's table of every estimate held, ``(N, H+1, 4)``, with this UAV's
        row and the rows' bounding boxes over steps 1..H ``(N, 4)`` (None: ``paths`` holds
        every estimate held, and this UAV's own is row 0 before them); ``rows (M,)`` are the
        rows of ``paths`` in it (for the side rule's counts)."""
        spec = self.spec
        h = spec.horizon
        model = spec.model
        known_nb = [n for n in spec.neighbours if n in estimates]
        idx = [spec.neighbours.index(n) for n in known_nb]
        near = np.zeros((0, h, 2))
        planes = np.zeros((0, h, 3))
        soft = np.zeros(0)
        if spec.separation is not None and names:
            tracks = paths[:, 1:]
            # Right of way (SafetyPolicy.right_of_way): this UAV takes the yielding share of
            # each pair's slack from the UAVs that have it over this one (and the separation
            # term acts only against them), the other share from the rest.
            now = paths[:, 0]
            ahead = (
                right_of_way(self.state[:2], now, float(spec.reference.heading(
                    np.array([step * model.dt]))[0]), spec.safety.keepout_m,
                    self.name, names)
                if spec.safety is not None
                else np.ones(len(names), dtype=bool)
            )  # fmt: skip
            if spec.safety is not None:
                keep = spec.safety.keepout(ages)
                share = spec.safety.shares(ages, ahead)
            else:
                keep = np.zeros(len(names))
                share = np.ones(len(names))
            _, own, margins = self._own_path(step)
            d = spec.separation.min_distance
            limit = d + margins[None] / share[:, None] + np.maximum(keep - d, 0.0)[:, None]
            # SeparationReach.near's test and separating_planes, in one pass:
            bias = spec.safety.right_hand_bias if spec.safety is not None else 0.0
            chosen, planes = near_planes(own, tracks, now - self.state[:2], limit, keep, share,
                                         right_hand=bias)  # fmt: skip
            near = np.ascontiguousarray(tracks[chosen])
            if bias > 0.0 and planes.shape[0]:
                planes = self._side_rule(planes, own, near, keep[chosen], share[chosen],
                                         (now - self.state[:2])[chosen], ages[chosen],
                                         paths, table, rows[chosen])  # fmt: skip
            soft = ahead[chosen].astype(float)
        data = LocalData(
            # (J, H, 2); empty when no neighbour's message is held (lost, crashed, late).
            neighbour_positions=np.array([estimates[n][1:, :2] for n in known_nb]).reshape(
                len(known_nb), h, 2
            ),
            neighbour_mask=np.ones(len(known_nb)),
            desired_distance=targets.desired_distance[idx],
            desired_bearing=targets.desired_bearing[idx],
            others_position_sum=others_sum,
            n_uavs=n_known,
            reference_position=spec.reference.position(times),
            reference_heading=spec.reference.heading(times),
            previous_control=self.previous_control.copy(),
            slot_offset=spec.slot_offset_at(step),
            others_positions=near,
            others_mask=soft,
            block_steps=spec.block_steps,
            others_planes=planes,
            times=times if spec.zones.moving else None,
        )
        know = _Knowledge(data, {n: estimates[n] for n in known_nb}, others_now)
        self._knowledge = (step, know)
        return know

    def _side_rule(
        self,
        planes: np.ndarray,
        own: np.ndarray,
        near: np.ndarray,
        keep: np.ndarray,
        share: np.ndarray,
        now_gap: np.ndarray,
        ages: np.ndarray,
        paths: np.ndarray,
        table: tuple[np.ndarray, int, np.ndarray] | None,
        rows: np.ndarray,
    ) -> np.ndarray:
        """:func:`~swarmpc.control.sides.side_rule` over every estimate held, positions over the
        constraint's look-ahead (``table``: the step's table, this UAV's row and the rows'
        boxes; None: ``paths`` holds them all, this UAV's own put first)."""
        assert self.spec.safety is not None
        look = self.spec.constraints.separation_steps if self.spec.constraints else own.shape[0]
        look = max(1, min(int(look), own.shape[0]))
        if table is None:
            positions = np.concatenate((own[None, :look], paths[:, 1 : look + 1]), axis=0)
            own_row, boxes = 0, None
        else:
            positions, own_row, boxes = table[0][:, 1 : look + 1, :2], table[1], table[2]
        return side_rule(planes, own, near, keep, share, now_gap, ages, positions, own_row, rows,
                         self.spec.safety.keepout_m, boxes)  # fmt: skip

    def neighbour_estimates(self, step: int) -> dict[str, np.ndarray]:
        """Estimated states ``(H+1, 4)`` at steps ``step..step+H`` of the neighbours whose
        messages it holds at ``step`` (name → estimate)."""
        return dict(self._know(step).neighbour_estimates)

    # -- trigger --------------------------------------------------------------------------
    def steps_since_solve(self, step: int) -> int:
        if self.plan.solved_step < 0:
            return self.spec.policy.thresholds.max_interval_steps
        return step - self.plan.solved_step

    def snapshot(self, step: int) -> TriggerSnapshot:
        """What the trigger conditions see at ``step``."""
        spec = self.spec
        th = spec.policy.thresholds
        needed = spec.policy.needed
        know = self._know(step)
        k = self.steps_since_solve(step)
        p = th.predict_steps if spec.policy.enabled else 0
        # Own predicted states under the stored plan, steps t..t+p.
        own = self._own_states(step, self.assumed_controls(step))[: p + 1]
        zone_inward = np.zeros(len(spec.zones), dtype=bool)
        if "E1" in needed and len(spec.zones):
            zone_inward = heading_into(spec.zones, self.state[:2], float(self.state[THETA]),
                                       step * spec.model.dt)  # fmt: skip
        times = (step + np.arange(p + 1)) * spec.model.dt
        ref = spec.reference.position(times)
        others = [e[: p + 1, :2] for e in self._all_estimates(step)]
        centre = (own[:, :2] + (np.sum(others, axis=0) if others else 0.0)) / (1 + len(others))
        centre_error = np.hypot(*(centre - ref).T)
        nb = list(know.neighbour_estimates)
        idx = [spec.neighbours.index(n) for n in nb]
        targets = spec.targets(step)
        if nb:
            nbp = np.stack([know.neighbour_estimates[n][: p + 1, :2] for n in nb], axis=1)
            vec = nbp - own[:, None, :2]  # (p+1, J, 2)
            ref_heading = spec.reference.heading(times)[:, None]
            dist, bearing_err = link_measures(vec, ref_heading, targets.desired_bearing[idx])
            dist_err = np.abs(dist - targets.desired_distance[idx])
            ang_err = np.abs(bearing_err)
        else:
            dist_err = ang_err = np.zeros((p + 1, 0))
        deviation = np.zeros(0)
        if self.plan.solved_step >= 0 and k <= spec.horizon:
            dev = [
                float(np.hypot(*(know.neighbour_estimates[n][0, :2] - pred[k])))
                for n, pred in self.plan.neighbour_prediction.items()
                if n in know.neighbour_estimates
            ]
            deviation = np.asarray(dev)
        cost_now = float("nan")
        violation = 0.0
        if self.plan.solved_step >= 0 and ("E6" in needed or self.checks_plans):
            # The stored plan's rank now: its cost, or above every cost by its violation.
            rank = float(self.evaluate(step, encode(self.assumed_controls(step))))
            cost_now = rank
            violation = max(rank - INFEASIBLE, 0.0) if self.checks_plans else 0.0
        return TriggerSnapshot(
            steps_since_solve=k,
            zone_inward=zone_inward,
            centre_error_m=centre_error,
            distance_error_m=dist_err,
            angle_error_rad=ang_err,
            neighbour_deviation_m=deviation,
            cost_now=cost_now,
            cost_at_solve=self.plan.cost,
            plan_violation_m=violation,
        )

    @property
    def checks_plans(self) -> bool:
        """Whether the stored plan is re-checked against the constraints at every step (a
        separation keep-out or a zone exists)."""
        spec = self.spec
        return (spec.safety is not None and spec.safety.keepout_m > 0.0) or len(spec.zones) > 0

    def _fresh(self, step: int) -> list[tuple[str, PlanMessage]]:
        """Held messages by sender, without those older than ``stale_steps``."""
        stale = self.spec.stale_steps
        held = sorted(self.buffer.newest.items())
        return held if stale is None else [(s, m) for s, m in held if step - m.step <= stale]

    def _all_estimates(self, step: int) -> list[np.ndarray]:
        h = self.spec.horizon
        return [m.estimate(self.spec.model, step, h) for _, m in self._fresh(step)]

    def decide(self, step: int) -> TriggerDecision:
        """Apply the trigger policy; with triggering disabled every step solves."""
        if not self.spec.policy.enabled:
            k = self.steps_since_solve(step)
            fired = ("E7",) if k >= self.spec.policy.thresholds.max_interval_steps else ()
            return TriggerDecision(True, fired, ())
        return self.spec.policy.decide(self.snapshot(step))

    # -- solve ----------------------------------------------------------------------------
    def problem(self, step: int) -> LocalProblem:
        """The FHOCP at ``step`` with the shifted previous plan as warm start."""
        know = self._know(step)
        spec = self.spec
        warm = (
            encode(self.plan.shifted(step, spec.horizon), spec.block_steps)
            if spec.warm_start
            else None
        )
        return LocalProblem(self.name, step, self.state.copy(), know.data, warm)

    def evaluate(self, step: int, x: np.ndarray) -> np.ndarray:
        """Cost of step-by-step decision vectors ``x (..., 2H)`` (no move blocking: a plan as
        it is flown, e.g. the shifted one) for this UAV now, shape ``x.shape[:-1]``."""
        problem = self.problem(step)
        problem = dataclasses.replace(
            problem, data=dataclasses.replace(problem.data, block_steps=1), warm_start=None
        )
        spec = self.spec
        f = batched_objective(
            spec.model, spec.cost, [problem], spec.horizon, spec.kernel, spec.constraints
        )
        x = np.asarray(x, dtype=float)
        return f(x.reshape(1, -1, x.shape[-1]))[0].reshape(x.shape[:-1])

    def rng(self, seed: int, step: int, repair: int = 0) -> np.random.Generator:
        """Random stream of this UAV's solve at ``step``, keyed by (seed, UAV, step), and of
        its repair solve ``repair`` (1, 2, ...) by (seed, UAV, step, repair)."""
        key = [seed, agent_key(self.name), step]
        return np.random.default_rng(key if repair == 0 else [*key, repair])

    def adopt(self, step: int, result: OptimizeResult) -> None:
        """Store the solved plan; remember the neighbour predictions for condition E3.

        A solve that found no feasible plan (rank above :data:`INFEASIBLE`) is not adopted
        when the rest of the stored plan, as it is flown (not move-blocked like the solve's
        warm start), breaks the constraints no more: the UAV flies on with the plan the others
        hold of it, which keeps its separating planes whenever the last plans kept theirs.
        """
        know = self._know(step)
        if result.cost > INFEASIBLE and self.plan.solved_step >= 0 and self.checks_plans:
            kept = float(self.evaluate(step, encode(self.assumed_controls(step))))
            if kept <= float(result.cost):
                return
        self.plan = Plan(
            controls=decode(np.asarray(result.x), self.spec.horizon, self.spec.block_steps),
            solved_step=step,
            cost=float(result.cost),
            neighbour_prediction={n: e[:, :2] for n, e in know.neighbour_estimates.items()},
        )

    def broadcast_plan(self) -> tuple[int, np.ndarray] | None:
        """``(step, controls (H, 2))`` of the plan message this UAV sent last: what every other
        UAV holds of it (None before the first)."""
        if self._sent is None:
            return None
        return self._sent[1].step, self._sent[1].controls

    # -- apply ----------------------------------------------------------------------------
    def next_control(self, step: int) -> np.ndarray:
        """Control ``(2,)`` to apply during ``step``: the next element of the stored plan."""
        rest = self.plan.remaining(step)
        u = rest[0] if rest.shape[0] else self.plan.controls[-1]
        self.previous_control = np.array(u, dtype=float)
        return self.previous_control.copy()
