"""Identities of rigid-arm dynamics, checked through the Python API on real and closed-form arms.

* `Y(q, qd, qd, qdd) theta = rnea`; `Y(q, qd, b, a) theta = H a + C b + G`;
* CRBA column j equals `rnea(q, 0, e_j) - rnea(q, 0, 0)`;
* `x^T (H' - 2C) x = 0` and `H' = C + C^T` (H' by central differences);
* `tau = d/dt (Y_p theta) + Y_g theta` (the acceleration-free form composite adaptation uses);
* the unforced frictionless plant keeps its energy;
* the papers' arms: parameter and base-parameter counts, and URDFs of them that reproduce them.
"""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm
from urdf_text import kco89_urdf, planar_2r, pt01_urdf

STEP = 1e-6


@pytest.fixture(scope="module", params=["demo", "panda", "ur5", "kco89", "pt01"])
def arm(request, robot_files) -> adaptarm.Robot:
    name = request.param
    if name == "demo":
        return adaptarm.robots.demo_arm()
    if name == "kco89":
        return adaptarm.robots.kco89_arm()
    if name == "pt01":
        return adaptarm.robots.pt01_arm()
    return adaptarm.Robot.from_urdf(robot_files[name])


def random_states(n: int, rng: np.random.Generator, count: int = 8):
    for _ in range(count):
        yield tuple(rng.uniform(-1.5, 1.5, n) for _ in range(6))


def scale_of(*xs) -> float:
    return max(1.0, *(float(np.max(np.abs(x))) for x in xs))


def h_dot(arm: adaptarm.Robot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    return (arm.mass_matrix(q + STEP * qd) - arm.mass_matrix(q - STEP * qd)) / (2 * STEP)


def test_regressor_times_parameters_is_inverse_dynamics(arm, rng):
    theta = arm.parameters()
    for q, qd, qdd, *_ in random_states(arm.dof, rng):
        tau = arm.rnea(q, qd, qdd)
        np.testing.assert_allclose(arm.regressor(q, qd, qd, qdd) @ theta, tau, rtol=0, atol=1e-11 * scale_of(tau))


def test_slotine_li_regressor_is_h_a_plus_c_b_plus_g(arm, rng):
    theta = arm.parameters()
    for q, qd, a, b, *_ in random_states(arm.dof, rng):
        rhs = arm.mass_matrix(q) @ a + arm.coriolis_matrix(q, qd) @ b + arm.gravity(q)
        np.testing.assert_allclose(arm.regressor(q, qd, b, a) @ theta, rhs, rtol=0, atol=1e-11 * scale_of(rhs))


def test_crba_columns_are_rnea_with_unit_accelerations(arm, rng):
    n = arm.dof
    zero = np.zeros(n)
    for q, *_ in random_states(n, rng, 4):
        h = arm.mass_matrix(q)
        g = arm.rnea(q, zero, zero)
        np.testing.assert_allclose(g, arm.gravity(q), rtol=0, atol=1e-12 * scale_of(g))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            np.testing.assert_allclose(h[:, j], arm.rnea(q, zero, e) - g, rtol=0, atol=1e-11 * scale_of(h, g))


def test_h_dot_minus_2c_is_skew(arm, rng):
    for q, qd, x, *_ in random_states(arm.dof, rng):
        hd = h_dot(arm, q, qd)
        c = arm.coriolis_matrix(q, qd)
        # H' - 2C skew <=> x^T (H' - 2C) x = 0 for every x <=> H' = C + C^T
        assert abs(x @ (hd - 2 * c) @ x) < 1e-7 * scale_of(hd) * (x @ x)
        np.testing.assert_allclose(hd, c + c.T, rtol=0, atol=1e-7 * scale_of(hd))
        # and the finite difference is not simply zero: the identity is tested on a moving matrix
        assert np.max(np.abs(hd)) > 1e-6


def test_acceleration_free_form(arm, rng):
    theta = arm.parameters()
    for q, qd, qdd, *_ in random_states(arm.dof, rng, 4):
        # d/dt (Y_p(q, qd) theta) along (q, qd, qdd), by a central difference in time
        p_plus = arm.momentum_regressor(q + STEP * qd, qd + STEP * qdd) @ theta
        p_minus = arm.momentum_regressor(q - STEP * qd, qd - STEP * qdd) @ theta
        tau = (p_plus - p_minus) / (2 * STEP) + arm.gravity_coriolis_transpose_regressor(q, qd) @ theta
        expected = arm.rnea(q, qd, qdd)
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-6 * scale_of(expected))


def test_kinetic_energy_is_quadratic_form(arm, rng):
    for q, qd, *_ in random_states(arm.dof, rng, 4):
        t = arm.kinetic_energy(q, qd)
        assert t == pytest.approx(0.5 * qd @ arm.mass_matrix(q) @ qd, rel=1e-12, abs=1e-14)
        assert t > 0


def _rk4(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("which", ["ur5", "demo", "kco89"])
def test_unforced_frictionless_plant_keeps_its_energy(which, robot_files):
    arm = {
        "ur5": lambda: adaptarm.Robot.from_urdf(robot_files["ur5"]),
        "demo": adaptarm.robots.demo_arm,
        "kco89": adaptarm.robots.kco89_arm,
    }[which]()
    assert not any(name.endswith((".viscous", ".coulomb")) for name in arm.parameter_names)
    n = arm.dof
    rng = np.random.default_rng(7)
    zero = np.zeros(n)

    def f(x):
        q, qd = x[:n], x[n:]
        return np.concatenate([qd, arm.forward_dynamics(q, qd, zero)])

    def energy(x):
        return arm.kinetic_energy(x[:n], x[n:]) + arm.potential_energy(x[:n])

    x0 = np.concatenate([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)])
    e0 = energy(x0)
    scale = max(arm.kinetic_energy(x0[:n], x0[n:]), abs(e0))
    horizon = 0.2

    def drift(dt: float) -> tuple[float, np.ndarray]:
        x, worst = x0.copy(), 0.0
        for _ in range(round(horizon / dt)):
            x = _rk4(f, x, dt)
            worst = max(worst, abs(energy(x) - e0))
        return worst / scale, x

    coarse, _ = drift(5e-4)
    fine, x = drift(2.5e-4)
    assert fine < 1e-8, f"relative energy drift {fine:.3e}"
    # What drift there is comes from the integrator: it shrinks as dt^4 (RK4), so the continuous
    # dynamics keep the energy exactly (a modelling error would leave a drift that does not shrink).
    if coarse > 1e-12:
        assert coarse / fine > 8.0, f"drift {coarse:.3e} -> {fine:.3e} when halving dt"
    assert np.max(np.abs(x - x0)) > 1e-2, "the arm hardly moved"


def test_potential_energy_gradient_is_gravity(arm, rng):
    n = arm.dof
    for q, *_ in random_states(n, rng, 4):
        grad = np.array([(arm.potential_energy(q + STEP * e) - arm.potential_energy(q - STEP * e)) / (2 * STEP) for e in np.eye(n)])
        np.testing.assert_allclose(grad, arm.gravity(q), rtol=0, atol=1e-6 * scale_of(arm.gravity(q)))


# The papers' arms -------------------------------------------------------------------------------

KCO89_THETA = np.array([0.15, 0.04, 0.03, 0.025])
PT01_P = np.array([3.5, 0.3, 0.45])
RELATIVE_FROM_ABSOLUTE = np.array([[1.0, 0.0], [-1.0, 1.0]])  # q_rel = A phi_abs


def test_kco89_arm_counts_and_parameters():
    arm = adaptarm.robots.kco89_arm()
    assert arm.dof == 2
    assert arm.num_parameters == 4
    np.testing.assert_array_equal(arm.parameters(), KCO89_THETA)
    bp = arm.base_parameters()
    assert bp.count == 4
    np.testing.assert_allclose(bp.values, KCO89_THETA)


def test_pt01_arm_counts_and_parameters():
    arm = adaptarm.robots.pt01_arm()
    assert (arm.dof, arm.num_parameters, arm.base_parameters().count) == (2, 3, 3)
    np.testing.assert_array_equal(arm.parameters(), PT01_P)


def test_kco89_closed_form_matches_its_spec_equations(rng):
    arm = adaptarm.robots.kco89_arm()
    t1, t2, t3, t4 = KCO89_THETA
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        c21, s21 = np.cos(q[1] - q[0]), np.sin(q[1] - q[0])
        tau = np.array(
            [
                t1 * qdd[0] + (t3 * c21 + t4 * s21) * qdd[1] - t3 * s21 * qd[1] ** 2 + t4 * c21 * qd[1] ** 2,
                (t3 * c21 + t4 * s21) * qdd[0] + t2 * qdd[1] + t3 * s21 * qd[0] ** 2 - t4 * c21 * qd[0] ** 2,
            ]
        )
        np.testing.assert_allclose(arm.rnea(q, qd, qdd), tau, rtol=0, atol=1e-13)


def test_pt01_closed_form_matches_its_spec_equations(rng):
    arm = adaptarm.robots.pt01_arm()
    p1, p2, p3 = PT01_P
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        h = np.array([[p1 + 2 * p3 * c2, p2 + p3 * c2], [p2 + p3 * c2, p2]])
        c = np.array([[-p3 * qd[1] * s2, -p3 * (qd[0] + qd[1]) * s2], [p3 * qd[0] * s2, 0.0]])
        np.testing.assert_allclose(arm.mass_matrix(q), h, rtol=0, atol=1e-13)
        np.testing.assert_allclose(arm.coriolis_matrix(q, qd), c, rtol=0, atol=1e-13)


def test_urdf_of_the_kco89_arm_has_4_base_parameters_and_its_dynamics(rng):
    """Planar 2R, horizontal, link 2's centre of mass off its axis: 4 base parameters, and under
    the change to absolute angles the URDF arm's dynamics are the KCO89 closed form."""
    urdf_arm = adaptarm.Robot.from_urdf_string(kco89_urdf())
    paper = adaptarm.robots.kco89_arm()
    assert urdf_arm.base_parameters().count == 4
    a = RELATIVE_FROM_ABSOLUTE
    for _ in range(5):
        phi, phid, b = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        q, qd = a @ phi, a @ phid
        np.testing.assert_allclose(a.T @ urdf_arm.mass_matrix(q) @ a, paper.mass_matrix(phi), atol=1e-14)
        np.testing.assert_allclose(a.T @ urdf_arm.coriolis_matrix(q, qd) @ a @ b, paper.coriolis_matrix(phi, phid) @ b, atol=1e-13)
        np.testing.assert_allclose(urdf_arm.gravity(q), 0.0, atol=1e-14)


def test_urdf_of_the_pt01_arm_reproduces_its_dynamics(rng):
    """The PT01 arm as a URDF (link 2's centre of mass on the line of the links).

    A URDF cannot say that link 2's `m c_y` is zero by construction, so its regressor keeps that
    column and the URDF arm has 4 structural base parameters (as the KCO89 URDF); at the true values
    exactly one of them is zero, and the other three are PT01's `p` (`p1 = b0 + b3`, `p2 = b3`,
    `p3 = l1 b1`). The closed-form PT01 arm drops the zero one by construction: 3.
    """
    urdf_arm = adaptarm.Robot.from_urdf_string(pt01_urdf())
    paper = adaptarm.robots.pt01_arm()
    bp = urdf_arm.base_parameters()
    assert bp.count == 4
    assert int(np.sum(np.abs(bp.values) > 1e-12)) == 3
    zero = [name for name, v in zip(bp.names, bp.values) if abs(v) <= 1e-12]
    assert zero == ["link2.mcy"]
    for _ in range(5):
        q, qd, qdd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(urdf_arm.mass_matrix(q), paper.mass_matrix(q), atol=1e-13)
        np.testing.assert_allclose(urdf_arm.coriolis_matrix(q, qd), paper.coriolis_matrix(q, qd), atol=1e-13)
        np.testing.assert_allclose(urdf_arm.rnea(q, qd, qdd), paper.rnea(q, qd, qdd), atol=1e-12)


def test_base_parameter_count_of_planar_2r_does_not_depend_on_the_values():
    for com2 in [(0.2, 0.05, 0.0), (0.2, 0.0, 0.0), (0.0, 0.0, 0.0)]:
        assert adaptarm.Robot.from_urdf_string(planar_2r(com2)).base_parameters().count == 4


def test_base_parameters_map_and_project():
    arm = adaptarm.robots.demo_arm()
    bp = arm.base_parameters()
    assert len(bp) == bp.count == len(bp.independent) == len(bp.names) == len(bp.values)
    assert bp.independent == sorted(bp.independent)
    np.testing.assert_array_equal(bp.map[:, bp.independent], np.eye(bp.count))
    theta = np.random.default_rng(3).normal(size=arm.num_parameters)
    np.testing.assert_allclose(bp.project(theta), bp.map @ theta)
    np.testing.assert_allclose(bp.project(arm.parameters()), bp.values)
    # the same arm gives the same set
    again = arm.base_parameters()
    assert again.independent == bp.independent
    np.testing.assert_array_equal(again.map, bp.map)
    assert "BaseParameters(count=" in repr(bp)


@pytest.mark.parametrize("which", ["demo", "kco89"])
def test_base_form_has_the_same_dynamics_with_r_parameters(which, rng):
    arm = adaptarm.robots.demo_arm() if which == "demo" else adaptarm.robots.kco89_arm()
    bp = arm.base_parameters()
    base = arm.base_form()
    assert base.dof == arm.dof and base.joint_names == arm.joint_names
    assert base.num_parameters == bp.count == len(base.parameter_names)
    np.testing.assert_allclose(base.parameters(), bp.values)
    assert base.parameter_names == bp.names
    for q, qd, qdd, qd_r, qdd_r, _ in random_states(arm.dof, rng, 4):
        np.testing.assert_array_equal(base.rnea(q, qd, qdd), arm.rnea(q, qd, qdd))
        y = base.regressor(q, qd, qd_r, qdd_r)
        assert y.shape == (arm.dof, bp.count)
        np.testing.assert_array_equal(y, bp.regressor(arm, q, qd, qd_r, qdd_r))
        np.testing.assert_allclose(y @ base.parameters(), arm.regressor(q, qd, qd_r, qdd_r) @ arm.parameters(), atol=1e-11)
        yp = base.momentum_regressor(q, qd)
        np.testing.assert_allclose(yp @ base.parameters(), arm.mass_matrix(q) @ qd, atol=1e-11)
        yg = base.gravity_coriolis_transpose_regressor(q, qd)
        np.testing.assert_allclose(yg @ base.parameters(), arm.gravity_coriolis_transpose_regressor(q, qd) @ arm.parameters(), atol=1e-11)
