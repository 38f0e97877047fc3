"""UAV model: analytic answers, batching and the speed box."""

import math

import numpy as np
import pytest

from swarmpc.core.model import UAVModel


def test_euler_step_matches_the_formula():
    m = UAVModel(0.5, 80.0, 200.0)
    z = np.array([1.0, 2.0, 0.3, 100.0])
    u = np.array([2.0, 0.05])
    nxt = m.step(z, u)
    assert nxt[0] == pytest.approx(1.0 + 0.5 * 100.0 * math.cos(0.3))
    assert nxt[1] == pytest.approx(2.0 + 0.5 * 100.0 * math.sin(0.3))
    assert nxt[2] == pytest.approx(0.3 + 0.5 * 0.05)
    assert nxt[3] == pytest.approx(101.0)


def test_speed_is_clipped():
    m = UAVModel(1.0, 80.0, 200.0)
    assert m.step(np.array([0, 0, 0, 199.0]), np.array([5.0, 0]))[3] == 200.0
    assert m.step(np.array([0, 0, 0, 81.0]), np.array([-5.0, 0]))[3] == 80.0


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_rollout_equals_repeated_steps_and_batches(integrator):
    rng = np.random.default_rng(1)
    m = UAVModel(0.5, 80.0, 200.0, integrator)
    z0 = np.column_stack(
        (rng.normal(size=(3, 2)) * 100, rng.uniform(-3, 3, 3), rng.uniform(90, 190, 3))
    )
    controls = np.stack((rng.uniform(-5, 5, (3, 7, 5)), rng.uniform(-0.1, 0.1, (3, 7, 5))), axis=-1)
    traj = m.rollout(z0[:, None, :], controls)
    assert traj.shape == (3, 7, 6, 4)
    for a in range(3):
        for b in range(7):
            z = z0[a]
            for k in range(5):
                z = m.step(z, controls[a, b, k])
                np.testing.assert_allclose(traj[a, b, k + 1], z, rtol=1e-12, atol=1e-9)


def test_rk4_turns_on_an_exact_circle_better_than_euler():
    # Constant speed and yaw rate: the exact path is a circle of radius v/ω.
    v, w, dt, n = 150.0, 0.05, 0.5, 200
    exact_centre = np.array([0.0, v / w])
    errs = {}
    for integ in ("euler", "rk4"):
        m = UAVModel(dt, 80.0, 200.0, integ)
        traj = m.rollout(np.array([0.0, 0.0, 0.0, v]), np.tile([0.0, w], (n, 1)))
        radius = np.hypot(*(traj[:, :2] - exact_centre).T)
        errs[integ] = np.abs(radius - v / w).max()
    assert errs["rk4"] < 1e-3 < errs["euler"]


def test_bad_model_parameters():
    with pytest.raises(ValueError, match="dt"):
        UAVModel(0.0, 80, 200)
    with pytest.raises(ValueError, match="integrator"):
        UAVModel(0.5, 80, 200, "midpoint")


def test_every_euler_rollout_agrees_with_the_scalar_step():
    # One scalar definition (core.model.euler_advance, also compiled into the cost kernel);
    # the vectorised rollouts, the step-by-step loop and the symbolic rollout must equal it.
    import importlib.util

    from swarmpc.core.model import euler_positions_loop

    model = UAVModel(0.5, 80.0, 200.0)
    rng = np.random.default_rng(4)
    z0 = np.array([10.0, -20.0, 0.4, 195.0])  # near v_max: the clipping is exercised
    accel = rng.uniform(-5.0, 5.0, 12)
    yaw = rng.uniform(-0.1, 0.1, 12)
    reference = euler_positions_loop(model, z0, accel, yaw)
    controls = np.stack((accel, yaw), axis=-1)
    np.testing.assert_allclose(model.rollout(z0, controls)[1:], reference, rtol=1e-12)
    px, py, th = model.rollout_positions(z0, accel, yaw)
    np.testing.assert_allclose(np.stack((px, py, th), -1), reference[:, :3], rtol=1e-12)
    z = z0
    for k in range(12):
        z = model.step(z, controls[k])
        np.testing.assert_allclose(z, reference[k], rtol=1e-12)
    if importlib.util.find_spec("casadi") is not None:
        from swarmpc.cost.symbolic import symbolic_rollout

        states = symbolic_rollout(model, list(z0), [tuple(u) for u in controls])
        got = np.array([[float(v) for v in s] for s in states[1:]])
        np.testing.assert_allclose(got, reference, rtol=1e-12)
