"""An independent implementation of the KCO89 reference case in plain numpy, for checking adaptarm.

Nothing here uses adaptarm: the arm's equations, the KCO89 controller with its acceleration-free
filter, the gradient law and the desired trajectory are written out again from SPEC.md section 2
(Kelly, Carelli & Ortega 1989, section 4.4, eqs. 4.1-4.4 and 4.17). It serves two uses:

* the correctness test integrates it with scipy's DOP853 at tight tolerance and compares adaptarm's
  run with it;
* the speed comparison (``benches/compare_peers.py``) runs the same closed loop as a plain numpy
  RK4 loop and through ``scipy.integrate.solve_ivp``.

State ``x = (q1, q2, q1', q2', w1, w2, theta^_1..4)``, error convention ``e = q - q_d``.
"""

from __future__ import annotations

import math

import numpy as np

THETA = np.array([0.15, 0.04, 0.03, 0.025])
K1, K2 = 20.0, 30.0
KV = np.array([2 * K1, 2 * K2])
KP = np.array([K1**2, K2**2])
LAMBDA = 30.0
GAMMA = 0.2
DURATION = 2.0
Q2_D = 1.745
MOVE_TIME = 0.5


def desired(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint 1: quintic rest-to-rest 0 -> 1 rad over 0.5 s, then hold; joint 2 at 1.745 rad."""
    if t >= MOVE_TIME:
        return np.array([1.0, Q2_D]), np.zeros(2), np.zeros(2)
    s = max(t, 0.0) / MOVE_TIME
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / MOVE_TIME
    ddp = (60 * s - 180 * s**2 + 120 * s**3) / MOVE_TIME**2
    return np.array([p, Q2_D]), np.array([dp, 0.0]), np.array([ddp, 0.0])


def regressor(q: np.ndarray, qd: np.ndarray, f1: np.ndarray, f2: np.ndarray) -> np.ndarray:
    """KCO89 eq. 4.17: Phi(q, q', f1, f2) with Phi theta = H(q) f1 + C(q, q') f2."""
    c, s = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
    return np.array(
        [
            [f1[0], 0.0, c * f1[1] - s * qd[1] * f2[1], s * f1[1] + c * qd[1] * f2[1]],
            [0.0, f1[1], c * f1[0] + s * qd[0] * f2[0], s * f1[0] - c * qd[0] * f2[0]],
        ]
    )


def plant_acceleration(q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q'' = H^-1 (tau - C q') for the KCO89 arm (absolute angles, horizontal plane)."""
    t1, t2, t3, t4 = THETA
    c, s = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
    m12 = t3 * c + t4 * s
    d = -t3 * s + t4 * c
    h = np.array([[t1, m12], [m12, t2]])
    cq = np.array([d * qd[1] ** 2, -d * qd[0] ** 2])
    return np.linalg.solve(h, tau - cq)


def initial_state() -> np.ndarray:
    """q(0) = q_d(0), q'(0) = 0, w(0) = -e'(0) = 0, theta^(0) = 0."""
    q0, _, _ = desired(0.0)
    return np.concatenate([q0, np.zeros(2), np.zeros(2), np.zeros(4)])


def closed_loop(t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The state derivative and the applied torque of the KCO89 closed loop."""
    q, qd, w, theta_hat = x[0:2], x[2:4], x[4:6], x[6:10]
    q_d, qd_d, qdd_d = desired(t)
    e, ed = q - q_d, qd - qd_d
    # filter (p + lambda) v = e'' + K_v e' + K_p e without acceleration: v = w + e'
    v = w + ed
    f1 = qdd_d - KV * ed - KP * e
    f2 = qd - v
    phi = regressor(q, qd, f1, f2)
    tau = phi @ theta_hat
    dx = np.empty(10)
    dx[0:2] = qd
    dx[2:4] = plant_acceleration(q, qd, tau)
    dx[4:6] = -LAMBDA * w - (LAMBDA - KV) * ed + KP * e
    dx[6:10] = -GAMMA * phi.T @ v
    return dx, tau


def rhs(t: float, x: np.ndarray) -> np.ndarray:
    """The state derivative alone (for solve_ivp)."""
    return closed_loop(t, x)[0]


def simulate_rk4(dt: float = 1e-3, duration: float = DURATION) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop by a plain numpy RK4 loop: returns times and states (time along axis 0)."""
    steps = int(round(duration / dt))
    x = initial_state()
    out = np.empty((steps + 1, x.size))
    out[0] = x
    t = 0.0
    for k in range(steps):
        k1 = rhs(t, x)
        k2 = rhs(t + dt / 2, x + dt / 2 * k1)
        k3 = rhs(t + dt / 2, x + dt / 2 * k2)
        k4 = rhs(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = (k + 1) * dt
        out[k + 1] = x
    return np.linspace(0.0, steps * dt, steps + 1), out


def reference(times: np.ndarray, rtol: float = 1e-12, atol: float = 1e-12) -> np.ndarray:
    """The closed loop by scipy's DOP853 at tight tolerance, evaluated at ``times`` (axis 0)."""
    from scipy.integrate import solve_ivp

    # the trajectory's jerk jumps at the end of the move: integrate the two pieces separately
    pieces = []
    x0 = initial_state()
    for lo, hi in ((0.0, MOVE_TIME), (MOVE_TIME, float(times[-1]))):
        mask = (times >= lo) & (times <= hi)
        sol = solve_ivp(rhs, (lo, hi), x0, method="DOP853", rtol=rtol, atol=atol, t_eval=times[mask], dense_output=True)
        if not sol.success:
            raise RuntimeError(sol.message)
        pieces.append((mask, sol.y.T))
        x0 = sol.sol(hi)
    out = np.empty((times.size, x0.size))
    for mask, values in pieces:
        out[mask] = values
    return out
