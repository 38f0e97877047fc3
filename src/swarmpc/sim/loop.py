"""Closed-loop simulation of the distributed MPC formation: the log and :func:`simulate`.

The loop itself, and the phase order of every step, is :class:`swarmpc.sim.stepper.Stepper`;
:func:`simulate` drives it over every step of the scenario.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.rules import bits_of_labels, labels_of_bits
from swarmpc.errors import ArgumentTypeError, ScenarioError
from swarmpc.plant.base import PlantFailure
from swarmpc.sim.stepper import Stepper
from swarmpc.sim.transport import Transport, exchange

__all__ = [
    "SimulationLog", "bits_of_labels", "exchange", "labels_of_bits", "log_of", "simulate",
]  # fmt: skip



@dataclass
class SimulationLog:
    """Everything recorded by one closed-loop run; agent axis in scenario-file order.

    Shapes: T steps, A agents, I optimizer iterations.
    ``states (T+1, A, 4)``: row t is the true state (the plant's, projected onto the
    controller's) at the start of step t, row T the final state;
    the columns are x (m), y (m), heading (rad, from the x axis towards y) and speed (m/s).
    ``controls (T, A, 2)``: acceleration (m/s²) and yaw rate (rad/s) applied during each step.
    ``solved (T, A)``, ``trigger_bits (T, A)``
    (bit i set when condition E(i+1) fired; :attr:`triggers` gives the labels),
    ``cost (T, A)`` (NaN when not solved), ``solve_time_s (T, A)``,
    ``evaluations (T, A)``, ``reference (T, 2)``, ``reference_heading (T,)``,
    ``traces`` name → ``(I+1,)`` best cost per iteration of the step-0 solve.
    ``kernel`` is the cost kernel that ran (``"numpy"`` or ``"numba"``) and ``kernel_threads``
    the threads of the compiled kernel (they change the timings, never the results).
    ``measured (T+1, A, 4)`` is what the controllers measured (``None``: the true ``states``);
    ``plant`` the plant's name and ``plant_columns`` its extra states, name → ``(T+1, A)``.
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
    late: np.ndarray | None = None  # (T, A) codes of sim.names: ON_TIME, LATE, DOWN
    fallback: np.ndarray | None = None  # (T, A) 1 where no feasible plan was found (see safety)
    network: dict[str, object] | None = None  # message accounting (summary.json "network")
    measured: np.ndarray | None = None
    plant: str = "prediction"
    plant_columns: dict[str, np.ndarray] = field(default_factory=dict)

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

    Raises
    ------
    swarmpc.plant.base.PlantFailure
        When an aircraft cannot follow its commands; its ``log`` attribute holds the run up to
        the step before (to be written like any run).
    """
    if not isinstance(scenario, Scenario):  # a clear message, not an AttributeError deep inside
        raise ArgumentTypeError("simulate", "scenario", scenario, "a Scenario (load_scenario)")
    stepper = Stepper(scenario, transport)
    try:
        stepper.reset()
        steps = scenario.simulation.steps
        for t in range(steps):
            try:
                stepper.step()
            except PlantFailure as error:
                stepper.close()
                if stepper.t > 0:
                    try:
                        error.log = log_of(stepper)
                    except ScenarioError:  # the shortened run contradicts the file (a crash
                        pass  # after its end): nothing to write, the failure says it all
                raise
            if progress is not None:
                progress(t + 1, steps)
    finally:
        stepper.close()
    return log_of(stepper)


def log_of(stepper: Stepper) -> SimulationLog:
    """The :class:`SimulationLog` of the steps ``stepper`` has run (all of them, or those before
    a plant failure: then the log's scenario says so in its notes and has that many steps)."""
    t = stepper.t
    scenario = stepper.scenario
    if t < scenario.simulation.steps:
        note = f"plant: the run stopped after {t} steps ({stepper.failure})"
        simulation = dataclasses.replace(scenario.simulation, steps=t)
        scenario = dataclasses.replace(
            scenario, simulation=simulation, notes=(*scenario.notes, note)
        )
    times = np.arange(t) * scenario.simulation.dt_s
    setup = stepper.setup
    measured = stepper.measured_states
    return SimulationLog(
        scenario=scenario,
        names=setup.names,
        states=stepper.states[: t + 1],
        controls=stepper.controls[:t],
        solved=stepper.solved[:t],
        trigger_bits=stepper.trigger_bits[:t],
        cost=stepper.cost[:t],
        solve_time_s=stepper.solve_time[:t],
        evaluations=stepper.evaluations[:t],
        reference=setup.reference.position(times),
        reference_heading=setup.reference.heading(times),
        traces=stepper.traces,
        wall_time_s=time.perf_counter() - stepper.wall0,
        kernel=setup.kernel,
        kernel_threads=stepper.kernel_threads(),
        late=stepper.late[:t],
        fallback=stepper.fallback[:t],
        network=stepper.accounting(),
        measured=None if measured is None else measured[: t + 1],
        plant=stepper.plant.name,
        plant_columns={
            name: stepper.extras[: t + 1, :, k]
            for k, name in enumerate(stepper.plant.extra_columns)
        },
    )
