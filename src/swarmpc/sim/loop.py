"""Closed-loop simulation of the distributed MPC formation (the loop and nothing else).

Phase order of every step ``t`` (documented contract):

1. **measure** — every agent takes its true state z_i(t) from the plant;
2. **exchange** — every agent sends its message of step t (state, assumed controls) to its
   neighbours, and forwards relayed messages, round after round until nothing new is sent, so
   all agents hold the messages of step t before anyone re-plans (synchronous exchange);
3. **trigger** — every agent decides from what it holds whether to re-solve;
4. **solve** — the solving agents' problems are solved in one batched optimizer run
   (lockstep over agents; each agent still uses only its own data and random stream);
5. **apply** — every agent applies the next element of its plan; the plant advances;
6. **record** — states, inputs and solve records go to the log.

Agents are visited in order of their names, and nothing depends on that order: problems are
independent and random streams are keyed by (seed, UAV name, step).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.rules import CONDITIONS
from swarmpc.cost.kernel import kernel_threads
from swarmpc.errors import StateError
from swarmpc.sim.build import build_setup
from swarmpc.sim.transport import InProcessTransport, Transport, bits_of_labels, exchange

__all__ = ["SimulationLog", "bits_of_labels", "exchange", "labels_of_bits", "simulate"]

_LABELS = tuple(label for label, _ in CONDITIONS)


def labels_of_bits(bits: int) -> tuple[str, ...]:
    """Bit mask → condition labels in E1..E7 order."""
    return tuple(label for i, label in enumerate(_LABELS) if bits >> i & 1)


@dataclass
class SimulationLog:
    """Everything recorded by one closed-loop run; agent axis in scenario-file order.

    Shapes: T steps, A agents, I optimizer iterations.
    ``states (T+1, A, 4)``: row t is the state at the start of step t, row T the final state;
    the columns are x (m), y (m), heading (rad, from the x axis towards y) and speed (m/s).
    ``controls (T, A, 2)``: acceleration (m/s²) and yaw rate (rad/s) applied during each step.
    ``solved (T, A)``, ``trigger_bits (T, A)``
    (bit i set when condition E(i+1) fired; :attr:`triggers` gives the labels),
    ``cost (T, A)`` (NaN when not solved), ``solve_time_s (T, A)``,
    ``evaluations (T, A)``, ``reference (T, 2)``, ``reference_heading (T,)``,
    ``traces`` name → ``(I+1,)`` best cost per iteration of the step-0 solve.
    ``kernel`` is the cost kernel that ran (``"numpy"`` or ``"numba"``) and ``kernel_threads``
    the threads of the compiled kernel (they change the timings, never the results).
    """

    scenario: Scenario
    names: tuple[str, ...]
    states: np.ndarray
    controls: np.ndarray
    solved: np.ndarray
    trigger_bits: np.ndarray
    cost: np.ndarray
    solve_time_s: np.ndarray
    evaluations: np.ndarray
    reference: np.ndarray
    reference_heading: np.ndarray
    traces: dict[str, np.ndarray] = field(default_factory=dict)
    wall_time_s: float = 0.0
    kernel: str = "numpy"
    kernel_threads: int = 1
    late: np.ndarray | None = None  # (T, A) 0 on time, 1 late (missed the deadline), 2 down
    network: dict[str, object] | None = None  # message accounting (summary.json "network")

    def __repr__(self) -> str:
        # The arrays would make a repr of tens of thousands of characters: summarise instead.
        solves = int(self.solved.sum())
        return (
            f"SimulationLog({self.scenario.name!r}, {self.steps} steps of {self.dt:g} s, "
            f"{len(self.names)} UAVs, {solves} solves, {self.wall_time_s:.1f} s)"
        )

    @property
    def dt(self) -> float:
        return self.scenario.simulation.dt_s

    @property
    def triggers(self) -> list[list[tuple[str, ...]]]:
        """Labels that fired, T lists of A tuples (empty where the UAV did not solve)."""
        return [[labels_of_bits(int(b)) for b in row] for row in self.trigger_bits]

    @property
    def steps(self) -> int:
        return int(self.controls.shape[0])


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    transport: Callable[..., Transport] | None = None,
) -> SimulationLog:
    """Run the closed loop for ``scenario.simulation.steps`` steps.

    Parameters
    ----------
    scenario
        A validated scenario.
    progress
        Optional callback ``progress(step_done, steps)`` (the CLI draws a progress bar with it).
    transport
        Factory ``transport(setup, scenario) -> Transport`` of the transport that carries the
        agents (default: :class:`~swarmpc.sim.transport.InProcessTransport`).

    Returns
    -------
    SimulationLog
    """
    wall0 = time.perf_counter()
    setup = build_setup(scenario)
    names = setup.names
    carrier = (transport or InProcessTransport)(setup, scenario)
    steps = scenario.simulation.steps
    a_count = len(names)
    # Every log array is written in full up front (np.full, not np.empty/zeros), so its memory
    # is committed at the start and a long run's resident size does not creep while it fills.
    states = np.full((steps + 1, a_count, 4), np.nan)
    states[0] = setup.initial_states
    controls = np.full((steps, a_count, 2), 0.0)
    solved = np.full((steps, a_count), False)
    cost = np.full((steps, a_count), np.nan)
    solve_time = np.full((steps, a_count), 0.0)
    evaluations = np.full((steps, a_count), 0, dtype=np.int64)
    trigger_bits = np.full((steps, a_count), 0, dtype=np.uint8)
    late = np.full((steps, a_count), 0, dtype=np.uint8)
    times = np.arange(steps) * scenario.simulation.dt_s
    reference = setup.reference.position(times)
    reference_heading = setup.reference.heading(times)
    traces: dict[str, np.ndarray] = {}

    try:
        for t in range(steps):
            out = carrier.step(t, states[t])  # 1.-5. measure, exchange, trigger, solve, apply
            controls[t] = out.controls
            states[t + 1] = setup.step_plant(states[t], controls[t])
            if not np.all(np.isfinite(states[t + 1])):
                raise StateError(f"non-finite state at step {t + 1}: {states[t + 1].tolist()}")
            solved[t], cost[t], solve_time[t] = out.solved, out.cost, out.solve_time_s  # 6.
            evaluations[t], trigger_bits[t], late[t] = out.evaluations, out.trigger_bits, out.late
            traces.update(out.traces)
            if progress is not None:
                progress(t + 1, steps)
        network = carrier.accounting()
    finally:
        carrier.close()

    return SimulationLog(
        scenario=scenario,
        names=names,
        states=states,
        controls=controls,
        solved=solved,
        trigger_bits=trigger_bits,
        cost=cost,
        solve_time_s=solve_time,
        evaluations=evaluations,
        reference=reference,
        reference_heading=reference_heading,
        traces=traces,
        wall_time_s=time.perf_counter() - wall0,
        kernel=setup.kernel,
        kernel_threads=kernel_threads() if setup.kernel == "numba" else 1,
        late=late,
        network=network,
    )
