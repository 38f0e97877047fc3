"""Mass-point UAV model (docs/method.md), batched over any leading axes.

State ``z = [x, y, θ, v]`` (m, m, rad, m/s), input ``u = [a, ω]`` (m/s², rad/s). The input is
held over one sampling period; the speed is clipped to its box after each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ACCEL",
    "INTEGRATORS",
    "THETA",
    "YAW_RATE",
    "UAVModel",
    "V",
    "X",
    "Y",
    "euler_advance",
    "euler_positions_loop",
]

# Named indices into the state and input vectors (no magic slices elsewhere).
X, Y, THETA, V = 0, 1, 2, 3
ACCEL, YAW_RATE = 0, 1

INTEGRATORS = ("euler", "rk4")


def euler_advance(
    px: float,
    py: float,
    theta: float,
    speed: float,
    cos_theta: float,
    sin_theta: float,
    accel: float,
    yaw_rate: float,
    dt: float,
    speed_min: float,
    speed_max: float,
) -> tuple[float, float, float, float]:
    """One forward-Euler step of one UAV on scalars: the model's single scalar definition.

    ``cos_theta``, ``sin_theta`` are cos θ and sin θ of the current heading, computed by the
    caller (once per step, shared with the heading's own cost terms; the compiled cost kernel
    computes them with :func:`swarmpc.cost.vector_math.sincos`, which vectorises). Returns
    ``(x, y, θ, v)`` after the step. Plain Python on floats: the compiled cost kernel compiles
    it with numba; :func:`euler_positions_loop` runs it in Python.
    """
    step = dt * speed
    px += step * cos_theta
    py += step * sin_theta
    theta += dt * yaw_rate
    speed = min(max(speed + dt * accel, speed_min), speed_max)
    return px, py, theta, speed


def euler_positions_loop(
    model: UAVModel, z0: np.ndarray, accel: np.ndarray, yaw_rate: np.ndarray
) -> np.ndarray:
    """States z(1..H) ``(H, 4)`` of one UAV by :func:`euler_advance` (the per-step reference
    the vectorised rollouts are tested against)."""
    px, py, th, v = (float(c) for c in z0)
    c, s = math.cos(th), math.sin(th)
    out = np.empty((len(accel), 4))
    for k, (a, w) in enumerate(zip(accel, yaw_rate, strict=True)):
        px, py, th, v = euler_advance(
            px, py, th, v, c, s, float(a), float(w), model.dt, model.speed_min, model.speed_max
        )
        c, s = math.cos(th), math.sin(th)
        out[k] = (px, py, th, v)
    return out


def _derivative(z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Continuous dynamics ż = f(z, u); shapes ``(..., 4)`` and ``(..., 2)``."""
    theta = z[..., THETA]
    speed = z[..., V]
    return np.stack(
        (speed * np.cos(theta), speed * np.sin(theta), u[..., YAW_RATE], u[..., ACCEL]), axis=-1
    )


@dataclass(frozen=True)
class UAVModel:
    """Discrete-time UAV model.

    Parameters
    ----------
    dt
        Sampling period T_s in seconds.
    speed_min, speed_max
        Speed box in m/s; the speed is clipped to it after every step.
    integrator
        ``"euler"`` (forward Euler, the paper's model) or ``"rk4"`` (classical Runge-Kutta with
        the input held over the period).
    """

    dt: float
    speed_min: float
    speed_max: float
    integrator: str = "euler"

    def __post_init__(self) -> None:
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise ValueError(f"dt must be a finite float > 0, got {self.dt!r}")
        if not self.speed_min < self.speed_max:
            raise ValueError(
                f"speed_min must be < speed_max, got {self.speed_min}, {self.speed_max}"
            )
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")

    def step(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Advance one sampling period.

        Parameters
        ----------
        z
            States, shape ``(..., 4)``.
        u
            Inputs held over the period, shape broadcastable to ``(..., 2)``.

        Returns
        -------
        numpy.ndarray
            Next states, shape ``(..., 4)``.
        """
        z = np.asarray(z, dtype=float)
        u = np.asarray(u, dtype=float)
        dt = self.dt
        if self.integrator == "euler":
            nxt = z + dt * _derivative(z, u)
        else:
            k1 = _derivative(z, u)
            k2 = _derivative(z + 0.5 * dt * k1, u)
            k3 = _derivative(z + 0.5 * dt * k2, u)
            k4 = _derivative(z + dt * k3, u)
            nxt = z + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        nxt[..., V] = np.clip(nxt[..., V], self.speed_min, self.speed_max)
        return nxt

    def rollout(self, z0: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Roll the model forward over a control sequence.

        Parameters
        ----------
        z0
            Initial states, shape broadcastable to ``(..., 4)`` against ``controls[..., 0, :]``.
        controls
            Control sequences, shape ``(..., H, 2)``.

        Returns
        -------
        numpy.ndarray
            States ``z(0..H)``, shape ``(..., H+1, 4)``; index 0 is ``z0`` (broadcast).
        """
        controls = np.asarray(controls, dtype=float)
        z0 = np.asarray(z0, dtype=float)
        horizon = controls.shape[-2]
        lead = np.broadcast_shapes(z0.shape[:-1], controls.shape[:-2])
        if self.integrator == "euler":
            return self._rollout_euler(np.broadcast_to(z0, (*lead, 4)), controls, horizon)
        out = np.empty((*lead, horizon + 1, 4))
        out[..., 0, :] = z0
        for k in range(horizon):
            out[..., k + 1, :] = self.step(out[..., k, :], controls[..., k, :])
        return out

    def rollout_positions(
        self, z0: np.ndarray, accel: np.ndarray, yaw_rate: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions and headings at k = 1..H for separate input sequences.

        ``z0 (..., 4)``; ``accel`` and ``yaw_rate`` ``(..., H)``. Returns ``x``, ``y`` (m) and
        ``θ`` (rad), each contiguous ``(..., H)`` — the layout the cost terms work on.
        """
        if self.integrator != "euler":
            traj = self.rollout(z0, np.stack((accel, yaw_rate), axis=-1))[..., 1:, :]
            return (
                np.ascontiguousarray(traj[..., X]),
                np.ascontiguousarray(traj[..., Y]),
                np.ascontiguousarray(traj[..., THETA]),
            )
        dt = self.dt
        horizon = accel.shape[-1]
        lead = np.broadcast_shapes(z0.shape[:-1], accel.shape[:-1])
        # θ_k and v_k for k = 0..H−1 drive the position at k+1 (forward Euler). Arrays are
        # kept contiguous: numpy's vectorised cos/sin are several times slower on strided views.
        head = np.empty((*lead, horizon))
        head[..., 0] = z0[..., THETA]
        np.multiply(yaw_rate[..., :-1], dt, out=head[..., 1:])
        np.cumsum(head, axis=-1, out=head)
        theta = np.empty((*lead, horizon))
        theta[..., :-1] = head[..., 1:]
        theta[..., -1] = head[..., -1] + yaw_rate[..., -1] * dt
        speed = np.empty((*lead, horizon))
        speed[..., 0] = z0[..., V]
        np.multiply(accel[..., :-1], dt, out=speed[..., 1:])
        # Without clipping the speed is a running sum (the same additions in the same order as
        # the step-by-step loop); only sequences that leave the speed box need the loop.
        np.cumsum(speed, axis=-1, out=speed)
        lo, hi = self.speed_min, self.speed_max
        flat = speed.reshape(-1, horizon)
        outside = np.flatnonzero(np.any((flat < lo) | (flat > hi), axis=-1))
        if outside.size:
            sub = flat[outside]
            dv = np.broadcast_to(accel, speed.shape).reshape(-1, horizon)[outside] * dt
            for k in range(horizon - 1):
                nxt = sub[:, k + 1]
                np.add(sub[:, k], dv[:, k], out=nxt)
                np.maximum(nxt, lo, out=nxt)
                np.minimum(nxt, hi, out=nxt)
            flat[outside] = sub
        speed *= dt
        px = np.cos(head)
        px *= speed
        px[..., 0] += z0[..., X]
        np.cumsum(px, axis=-1, out=px)
        py = np.sin(head)
        py *= speed
        py[..., 0] += z0[..., Y]
        np.cumsum(py, axis=-1, out=py)
        return px, py, theta

    def _rollout_euler(self, z0: np.ndarray, controls: np.ndarray, horizon: int) -> np.ndarray:
        # Euler: θ and the position are running sums, so trigonometry is taken once per step
        # on whole arrays; only the clipped speed needs the sequential loop.
        dt = self.dt
        lead = z0.shape[:-1]
        out = np.empty((*lead, horizon + 1, 4))
        out[..., 0, :] = z0
        theta = out[..., THETA]
        theta[..., 1:] = dt * controls[..., YAW_RATE]
        np.cumsum(theta, axis=-1, out=theta)
        speed = out[..., V]
        dv = dt * controls[..., ACCEL]
        lo, hi = self.speed_min, self.speed_max
        if not lead:
            # One trajectory (the estimates and plans of the control layer): the clip in Python
            # floats, the same IEEE operations as np.clip without its per-call cost.
            v, rows = float(speed[0]), []
            for step in dv.tolist():
                v = min(max(v + step, lo), hi)
                rows.append(v)
            speed[1:] = rows
        else:
            for k in range(horizon):
                nxt = np.add(speed[..., k], dv[..., k], out=speed[..., k + 1])
                np.minimum(np.maximum(nxt, lo, out=nxt), hi, out=nxt)
        step_len = dt * speed[..., :-1]
        out[..., 1:, X] = step_len * np.cos(theta[..., :-1])
        out[..., 1:, Y] = step_len * np.sin(theta[..., :-1])
        np.cumsum(out[..., X], axis=-1, out=out[..., X])
        np.cumsum(out[..., Y], axis=-1, out=out[..., Y])
        return out
