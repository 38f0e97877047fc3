"""Helpers: the first-step local problems of a scenario, built as the simulator builds them."""

from swarmpc.control.agent import Agent
from swarmpc.sim.build import build_setup
from swarmpc.sim.loop import exchange


def first_problems_of(scenario):
    """``(setup, problems)`` at step 0, in sorted-name order."""
    setup = build_setup(scenario)
    agents = [Agent(setup.specs[n], setup.initial_states[k]) for k, n in enumerate(setup.names)]
    agents.sort(key=lambda a: a.name)
    for a in agents:
        a.measure(a.state)
    exchange(agents, {n: setup.specs[n].neighbours for n in setup.names}, 0)
    return setup, [a.problem(0) for a in agents]
