"""The closed loop as a stepper: ``reset(seed)`` then ``step()`` until done.

:func:`swarmpc.sim.loop.simulate` drives it for the CLI and the networked world; a script or a
learning environment can drive it step by step. Phase order of every step ``t`` (documented
contract):

1. **measure** — every agent takes its measured state from the sensors (the true state of the
   plant, projected onto the controller's state, when ``[sensing]`` adds nothing);
2. **exchange** — every agent sends its message of step t (state, assumed controls) to its
   neighbours, and forwards relayed messages, round after round until nothing new is sent, so
   all agents hold the messages of step t before anyone re-plans (synchronous exchange);
3. **trigger** — every agent decides from what it holds whether to re-solve;
4. **solve** — the solving agents' problems are solved in one batched optimizer run
   (lockstep over agents; each agent still uses only its own data and random stream);
5. **apply** — every agent applies the next element of its plan; the plant flies it for one
   period in the wind of ``[disturbance]``;
6. **record** — true and measured states, inputs and solve records go to the log.

Agents are visited in order of their names, and nothing depends on that order: problems are
independent and random streams are keyed by (seed, UAV name, step).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from swarmpc.config.load import Scenario, with_seed
from swarmpc.cost.kernel import kernel_threads
from swarmpc.errors import SwarmpcError
from swarmpc.plant.base import Plant
from swarmpc.plant.build import build_plant, build_sensors, build_wind
from swarmpc.sim.build import Setup, build_setup
from swarmpc.sim.transport import InProcessTransport, StepResult, Transport

__all__ = ["Stepper"]


class Stepper:
    """One closed-loop run, a step at a time.

    Parameters
    ----------
    scenario
        A validated scenario.
    transport
        Factory ``transport(setup, scenario) -> Transport`` (default: in-process agents).

    Notes
    -----
    ``reset(seed)`` builds everything afresh (a seed other than the scenario's replaces it);
    ``step()`` runs one step and returns its :class:`~swarmpc.sim.transport.StepResult`;
    ``measured`` is what the controllers hold at the current step and ``plant_time_s`` the wall
    time the plant took so far; :func:`swarmpc.sim.loop.log_of` assembles the
    :class:`~swarmpc.sim.loop.SimulationLog` of the steps run so far. :meth:`close` releases the
    transport (also called by the next ``reset``).
    """

    def __init__(
        self, scenario: Scenario, transport: Callable[..., Transport] | None = None
    ) -> None:
        self.scenario = scenario
        self.transport = transport or InProcessTransport
        self.carrier: Transport | None = None
        self.t = 0
        self.failure: str | None = None
        self.network: dict[str, object] | None = None

    # --- life cycle ----------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start the run over (with master seed ``seed`` if given); returns the measured states
        ``(A, 4)`` of step 0."""
        self.close()
        self.wall0 = time.perf_counter()
        if seed is not None:
            self.scenario = with_seed(self.scenario, seed)
        sc = self.scenario
        self.setup: Setup = build_setup(sc)
        self.plant: Plant = build_plant(sc, self.setup.model, self.setup.step_plant)
        self.wind = build_wind(sc)
        self.sensors = build_sensors(sc)
        steps, a_count = sc.simulation.steps, len(self.setup.names)
        # Every log array is written in full up front (np.full, not np.empty/zeros), so its
        # memory is committed at the start and a long run's resident size does not creep.
        self.states = np.full((steps + 1, a_count, 4), np.nan)
        self.measured_states = (
            np.full((steps + 1, a_count, 4), np.nan) if self.sensors is not None else None
        )
        extra = len(self.plant.extra_columns)
        self.extras = np.full((steps + 1, a_count, extra), np.nan)
        self.controls = np.full((steps, a_count, 2), 0.0)
        self.solved = np.full((steps, a_count), False)
        self.cost = np.full((steps, a_count), np.nan)
        self.solve_time = np.full((steps, a_count), 0.0)
        self.evaluations = np.full((steps, a_count), 0, dtype=np.int64)
        self.trigger_bits = np.full((steps, a_count), 0, dtype=np.uint8)
        self.late = np.full((steps, a_count), 0, dtype=np.uint8)
        self.fallback = np.full((steps, a_count), 0, dtype=np.uint8)
        self.traces: dict[str, np.ndarray] = {}
        self.t = 0
        self.failure = None
        self.plant_time_s = 0.0  # wall time spent in the plant (reset and steps)
        t0 = time.perf_counter()
        self.plant.reset(self.setup.initial_states)
        self.plant_time_s += time.perf_counter() - t0
        self._record_state(0)
        self.carrier = self.transport(self.setup, sc)
        return self.measured

    def accounting(self) -> dict[str, object] | None:
        """The message accounting so far (``summary.json`` "network")."""
        return self.network if self.carrier is None else self.carrier.accounting()

    def close(self) -> None:
        """Release the transport (processes, sockets); the log stays readable."""
        if self.carrier is not None:
            carrier, self.carrier = self.carrier, None
            self.network = carrier.accounting()
            carrier.close()

    @property
    def done(self) -> bool:
        """Whether every step of the scenario has run."""
        return self.t >= self.scenario.simulation.steps

    @property
    def measured(self) -> np.ndarray:
        """The measured states ``(A, 4)`` the controllers hold at the current step."""
        rows = self.states if self.measured_states is None else self.measured_states
        return rows[self.t].copy()

    # --- one step ------------------------------------------------------------------------

    def _record_state(self, t: int) -> None:
        self.states[t] = self.plant.state()
        self.extras[t] = self.plant.extras()
        if self.sensors is not None:
            assert self.measured_states is not None
            self.measured_states[t] = self.sensors.measure(t, self.states[t])

    def step(self) -> StepResult:
        """Run step ``t`` (phases 1-6) and advance to ``t + 1``.

        Raises
        ------
        swarmpc.plant.base.PlantFailure
            When an aircraft cannot follow; the log keeps the steps before it.
        """
        if self.carrier is None:
            raise SwarmpcError("the stepper is not running: call reset() first")
        if self.done:
            raise SwarmpcError(f"the run has ended (all {self.t} steps done): call reset()")
        t = self.t
        out = self.carrier.step(t, self.measured)  # 1.-5. measure, exchange, trigger, solve
        self.controls[t] = out.controls
        wind = None if self.wind is None else self.wind.at(t)
        t0 = time.perf_counter()
        try:
            self.plant.step(t, self.controls[t], wind)  # 5. the plant flies the controls
        except SwarmpcError as error:
            self.failure = str(error)
            raise
        finally:
            self.plant_time_s += time.perf_counter() - t0
        self.solved[t], self.cost[t], self.solve_time[t] = out.solved, out.cost, out.solve_time_s
        self.evaluations[t], self.trigger_bits[t], self.late[t] = (
            out.evaluations, out.trigger_bits, out.late,
        )  # fmt: skip
        if out.fallback is not None:
            self.fallback[t] = out.fallback
        self.traces.update(out.traces)
        self.t = t + 1
        self._record_state(t + 1)  # 6. record
        return out

    def kernel_threads(self) -> int:
        """The compiled kernel's threads (1 for the numpy kernel)."""
        return kernel_threads() if self.setup.kernel == "numba" else 1
