"""The compiled cost kernel equals the numpy reference path to 1e-12."""

import os

import numpy as np
import pytest

from first_problems import first_problems_of
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario
from swarmpc.control.mpc import batched_objective
from swarmpc.cost.kernel import KernelCost, numba_available, resolve_kernel
from swarmpc.cost.terms import LocalData
from swarmpc.sim.build import build_setup

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba not installed")

CASES = {
    "example1": ("example1-circle-cgwo-v1", []),
    "example3-zones-bands-effort-rate": (
        "example3-line-nofly-v1",
        [
            "formation.distance_band_m=5.0",
            "formation.angle_band_deg=0.5",
            "cost.effort=0.3",
            "cost.rate=0.7",
            "cost.no_fly=2.0",
        ],
    ),
    "example2-case-b": ("example2-circle-case-b-v1", ["cost.terminal=0.0"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_kernel_equals_numpy(case):
    name, overrides = CASES[case]
    scenario = load_scenario(resolve_scenario_path(name), [*overrides, "mpc.kernel=numpy"])
    setup, problems = first_problems_of(scenario)
    kernel = KernelCost.from_cost(setup.model, setup.cost)
    assert kernel is not None
    rng = np.random.default_rng(3)
    h = setup.horizon
    x = setup.bounds.from_unit(rng.random((len(problems), 257, 2 * h)))
    numpy_f = batched_objective(setup.model, setup.cost, problems, h)
    kernel_f = batched_objective(setup.model, setup.cost, problems, h, kernel)
    a, b = numpy_f(x), kernel_f(x)
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)


def _example3_batch(candidates=301, seed=5, extra=("cost.rate=0.3",)):
    """Example 3 with uav1 moved next to zone 0 (the no-fly term binds), random candidates
    (3, candidates, 2H). uav2 has two neighbours and the others one, so the data is padded."""
    scenario = load_scenario(
        resolve_scenario_path("example3-line-nofly-v1"),
        ["uav.uav1.position_m=[7660.0, 4900.0]", "uav.uav1.heading_deg=90.0", *extra],
    )
    setup, problems = first_problems_of(scenario)
    c = setup.constraints
    assert c is not None
    kernel = KernelCost.from_cost(setup.model, setup.cost, c.separation_steps, c.zone_margin)
    unit = np.random.default_rng(seed).random((3, candidates, 2 * setup.horizon))
    return setup, problems, kernel, setup.bounds.from_unit(unit)


def test_kernel_sees_zones_and_padding():
    setup, problems, kernel, x = _example3_batch(64, 0, ("mpc.kernel=numpy",))
    a = batched_objective(setup.model, setup.cost, problems, setup.horizon, None,
                          setup.constraints)(x)  # fmt: skip
    b = batched_objective(setup.model, setup.cost, problems, setup.horizon, kernel)(x)
    assert a[0].min() > 0.5  # the zone penalty is in the cost
    np.testing.assert_allclose(b, a, rtol=1e-12)


def test_non_finite_costs_become_inf():
    scenario = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"), ["mpc.kernel=numpy"])
    setup, problems = first_problems_of(scenario)
    data = problems[0].data
    broken = LocalData(
        **{**data.__dict__, "reference_position": np.full_like(data.reference_position, np.nan)}
    )
    problem = type(problems[0])(problems[0].name, 0, problems[0].state, broken, None)
    kernel = KernelCost.from_cost(setup.model, setup.cost)
    x = np.zeros((1, 4, 2 * setup.horizon))
    assert np.all(
        batched_objective(setup.model, setup.cost, [problem], setup.horizon, kernel)(x) == np.inf
    )


def test_kernel_choice():
    assert resolve_kernel("numpy", "euler") == "numpy"
    assert resolve_kernel("auto", "rk4") == "numpy"
    assert resolve_kernel("auto", "euler") == "numba"
    scenario = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"), ["mpc.kernel=numba"])
    assert build_setup(scenario).kernel == "numba"


@pytest.fixture
def two_threads(monkeypatch):
    """Two kernel threads and the parallel kernel for every call; restores numba's setting."""
    import numba

    from swarmpc.cost import kernel as kernels
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba may use only one thread here")
    before = kernels.kernel_threads()
    monkeypatch.setattr(kernels, "PARALLEL_MIN_WORK", 1)
    monkeypatch.setattr(kernels._pace, "choose", lambda: (True, False))  # never the measured pick
    if kernels.set_kernel_threads(2) != 2:
        pytest.skip("the parallel kernel does not run here (workqueue layer, or a forked process)")
    yield kernels
    kernels.set_kernel_threads(before)


def test_parallel_kernel_gives_the_serial_bits(two_threads):
    setup, problems, kernel, x = _example3_batch()
    parallel = batched_objective(setup.model, setup.cost, problems, setup.horizon, kernel)(x)
    two_threads.set_kernel_threads(1)
    serial = batched_objective(setup.model, setup.cost, problems, setup.horizon, kernel)(x)
    assert parallel[0].max() > 1e3  # some candidates enter the zone
    np.testing.assert_array_equal(parallel, serial)


def test_kernel_called_from_several_threads_at_once(two_threads):
    # The default threading layer cannot run two parallel kernels at once; a call that finds the
    # parallel kernel busy runs the serial one, with the same bits.
    from concurrent.futures import ThreadPoolExecutor

    setup, problems, kernel, x = _example3_batch()
    f = batched_objective(setup.model, setup.cost, problems, setup.horizon, kernel)
    expected = f(x)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: f(x), range(40)))
    for r in results:
        np.testing.assert_array_equal(r, expected)


def test_closed_loop_does_not_depend_on_kernel_threads(two_threads):
    from swarmpc.io.write import run_summary
    from swarmpc.sim.loop import simulate

    scenario = load_scenario(
        resolve_scenario_path("example3-line-nofly-v1"), ["simulation.steps=12"]
    )
    two = simulate(scenario)
    two_threads.set_kernel_threads(1)
    one = simulate(scenario)
    assert (two.kernel, two.kernel_threads, one.kernel_threads) == ("numba", 2, 1)
    assert run_summary(two).kernel_threads == 2
    np.testing.assert_array_equal(two.states, one.states)
    np.testing.assert_array_equal(two.cost, one.cost)


def _sum_of_costs(_: int) -> float:
    setup, problems, kernel, x = _example3_batch()
    return float(
        batched_objective(setup.model, setup.cost, problems, setup.horizon, kernel)(x).sum()
    )


def test_fork_after_the_parallel_kernel_ran(two_threads):
    # GNU OpenMP cannot be used in a child forked from a process that used it (numba would
    # terminate the child and the pool would hang): forked children run the serial kernel.
    import multiprocessing

    expected = _sum_of_costs(0)  # the parallel kernel, in this process
    pool = multiprocessing.get_context("fork").Pool(2)
    try:
        got = pool.map_async(_sum_of_costs, range(4)).get(timeout=60)
    finally:
        pool.terminate()
        pool.join()
    assert got == [expected] * 4


def test_pace_runs_the_faster_kernel_and_tries_the_other_less_and_less():
    from swarmpc.cost.serial_or_parallel import PROBE_FIRST, PROBE_LAST, Pace

    pace = Pace(spare=lambda: 1)  # a core free
    assert pace.choose() == (False, False)  # each kernel measured once first
    pace.record(False, False, 1e-3, 100)
    assert pace.choose() == (True, False)
    pace.record(True, False, 1e-2, 100)  # the parallel kernel is 10x slower (a busy machine)
    picks, tries = [], []
    for call in range(5000):
        parallel, trying = pace.choose()
        picks.append(parallel)
        if trying:
            tries.append(call)
        pace.record(parallel, trying, 1e-2 if parallel else 1e-3, 100)
    assert sum(picks) == len(tries)  # the slow kernel runs only when tried
    gaps = np.diff(tries)
    assert gaps[0] == PROBE_FIRST * 2 and gaps.max() == PROBE_LAST  # waits double, up to a cap
    assert len(tries) < 20
    # The load goes away: the parallel kernel becomes faster and is picked from the next try on.
    for _ in range(2 * PROBE_LAST):
        parallel, trying = pace.choose()
        pace.record(parallel, trying, 1e-4 if parallel else 1e-3, 100)
    assert pace.choose()[0] is True


def test_pace_gives_a_tie_to_the_serial_kernel():
    # Threads that save less than 1 - PARALLEL_GAIN of the time are not worth the cores they
    # take from other work.
    from swarmpc.cost.serial_or_parallel import PARALLEL_GAIN, Pace

    for ratio, expected in ((1.0, False), (PARALLEL_GAIN * 1.01, False), (0.5, True)):
        pace = Pace(spare=lambda: None)  # the free cores unknown: the times decide
        pace.choose()
        pace.record(False, False, 1e-3, 100)
        pace.choose()
        pace.record(True, False, ratio * 1e-3, 100)
        picks = []
        for _ in range(100):
            parallel, trying = pace.choose()
            if not trying:
                picks.append(parallel)
            pace.record(parallel, trying, (ratio if parallel else 1.0) * 1e-3, 100)
        assert set(picks) == {expected}, ratio


def test_pace_runs_the_parallel_kernel_only_while_a_core_is_free(tmp_path):
    from swarmpc.cost.serial_or_parallel import PROBE_FIRST, Pace, spare_cores

    free = [0]
    pace = Pace(spare=lambda: free[0])
    picks = []
    for _ in range(3 * PROBE_FIRST):  # busy: the parallel kernel is never run, not even once
        parallel, trying = pace.choose()
        picks.append(parallel)
        pace.record(parallel, trying, 1e-3, 100)
    assert not any(picks) and pace.ns[True] != pace.ns[True]  # never measured (NaN)
    free[0] = 1  # a core comes free: measured at once, and picked while it is faster
    assert pace.choose() == (True, False)
    pace.record(True, False, 1e-4, 100)
    picks = []
    for _ in range(PROBE_FIRST):
        parallel, trying = pace.choose()
        picks.append(parallel or trying)
        pace.record(parallel, trying, 1e-4 if parallel else 1e-3, 100)
    assert all(picks)  # the parallel kernel, or a try of the serial one
    free[0] = 0  # busy again: serial, though the parallel kernel was faster
    assert not any(pace.choose()[0] for _ in range(3 * PROBE_FIRST))
    # The snapshot: CPUs less the running tasks, this one counted; None without the file.
    load = tmp_path / "loadavg"
    load.write_text("2.00 1.50 1.20 1/300 4242\n")
    assert spare_cores(str(load)) == min(len(os.sched_getaffinity(0)), os.cpu_count()) - 1
    load.write_text(f"2.00 1.50 1.20 {os.cpu_count() + 1}/300 4242\n")
    assert spare_cores(str(load)) == 0
    assert spare_cores(str(tmp_path / "absent")) is None


@pytest.mark.skipif(not numba_available(), reason="numba is not installed")
@pytest.mark.parametrize("given", [None, "ACTIVE"])
def test_numbas_threads_sleep_when_idle_unless_the_user_says_otherwise(given):
    # OpenMP's threads spin between two parallel calls by default, burning a core; swarmpc
    # asks for the passive policy before numba starts them, and keeps a policy set by the user.
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    code = (
        "import os; from swarmpc.cost.kernel import kernel_threads; kernel_threads(); "
        "print(os.environ.get('OMP_WAIT_POLICY'))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-1] == (given or "PASSIVE")


def test_setup_reuses_the_objective_only_for_the_same_states_and_data():
    # The warm-start screen, the solve, its repairs and its descent differ only in the warm
    # starts: they share one objective. New states or data build a new one, and the shared
    # objective gives what a fresh one gives.
    from dataclasses import replace

    scenario = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"))
    setup, problems = first_problems_of(scenario)
    f = setup.objective(problems)
    warmed = [replace(p, warm_start=np.zeros(2 * setup.horizon)) for p in problems]
    assert setup.objective(warmed) is f
    assert setup.objective(problems[:2]) is not f
    moved = [replace(problems[0], state=problems[0].state + 1.0), *problems[1:]]
    g = setup.objective(moved)
    assert g is not f and setup.objective(moved) is g
    x = setup.bounds.from_unit(np.random.default_rng(1).random((3, 17, 2 * setup.horizon)))
    fresh = batched_objective(setup.model, setup.cost, moved, setup.horizon,
                              setup.kernel_cost, setup.constraints)  # fmt: skip
    assert np.array_equal(g(x), fresh(x))
    assert not np.array_equal(g(x), f(x))
