"""adaptarm against Pinocchio (PyPI `pin`) on the Panda (with its two finger joints), the UR5 and
Baxter (a tree: two arms and a head on one torso) of `example-robot-data`.

Every quantity must agree to 1e-10, relative to the size of the quantity (``atol = 1e-10 *
max(1, max |reference|)``), at random states. Joints are matched by name, so the test does not
depend on both libraries numbering the joints alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

import adaptarm

pin = pytest.importorskip("pinocchio")

TOL = 1e-10
STATES = 10


@dataclass
class Pair:
    """An adaptarm robot, the Pinocchio model of the same URDF and the index maps between them."""

    robot: adaptarm.Robot
    model: object
    data: object
    order: np.ndarray  # order[i] = Pinocchio velocity index of adaptarm joint i
    blocks: np.ndarray  # blocks[i] = Pinocchio joint id - 1 of adaptarm body i

    def to_pin(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self.order] = x
        return out

    def from_pin_vec(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x)[self.order]

    def from_pin_mat(self, m: np.ndarray) -> np.ndarray:
        return np.asarray(m)[np.ix_(self.order, self.order)]

    def regressor_columns(self) -> np.ndarray:
        """Pinocchio regressor column of each adaptarm parameter."""
        return np.concatenate([10 * b + np.arange(10) for b in self.blocks])


def make_pair(path, inertia_check: str = "physical") -> Pair:
    robot = adaptarm.Robot.from_urdf(path, inertia_check=inertia_check)
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == model.nv, "the comparison assumes no continuous (cos/sin) joints"
    assert model.nv == robot.dof
    ids = [model.getJointId(name) for name in robot.joint_names]
    assert all(i < model.njoints for i in ids), "joint names differ between the libraries"
    order = np.array([model.joints[i].idx_v for i in ids])
    blocks = np.array([i - 1 for i in ids])
    return Pair(robot, model, model.createData(), order, blocks)


@pytest.fixture(scope="module", params=["panda", "ur5", "baxter"])
def pair(request, robot_files) -> Pair:
    return make_pair(robot_files[request.param])


def states(pair: Pair, rng: np.random.Generator, count: int = STATES):
    n = pair.robot.dof
    lo = np.maximum(pair.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(pair.model.upperPositionLimit, np.pi)
    lo, hi = pair.from_pin_vec(lo), pair.from_pin_vec(hi)
    for _ in range(count):
        q = rng.uniform(lo, hi)
        yield q, rng.uniform(-2, 2, n), rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)


def close(actual, expected, what: str) -> None:
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected)))) if expected.size else 1.0
    np.testing.assert_allclose(actual, expected, rtol=0, atol=TOL * scale, err_msg=what)


def pin_mass_matrix(p: Pair, qp: np.ndarray) -> np.ndarray:
    m = np.array(pin.crba(p.model, p.data, qp))
    return np.triu(m) + np.triu(m, 1).T


def test_dimensions_and_names(pair):
    r = pair.robot
    assert r.dof == pair.model.nv
    assert sorted(r.joint_names) == sorted(pair.model.names[1:])
    assert r.num_parameters == 10 * r.dof
    assert len(r.parameter_names) == r.num_parameters


def test_parameters_equal_pinocchio_dynamic_parameters(pair):
    expected = np.concatenate([np.asarray(pair.model.inertias[int(b) + 1].toDynamicParameters()) for b in pair.blocks])
    close(pair.robot.parameters(), expected, "parameters")


def test_rnea(pair, rng):
    for q, qd, qdd, _, _ in states(pair, rng):
        ref = pin.rnea(pair.model, pair.data, pair.to_pin(q), pair.to_pin(qd), pair.to_pin(qdd))
        close(pair.robot.rnea(q, qd, qdd), pair.from_pin_vec(ref), "rnea")


def test_mass_matrix(pair, rng):
    for q, *_ in states(pair, rng):
        ref = pair.from_pin_mat(pin_mass_matrix(pair, pair.to_pin(q)))
        h = pair.robot.mass_matrix(q)
        close(h, ref, "mass matrix")
        np.testing.assert_array_equal(h, h.T)


def test_coriolis_matrix(pair, rng):
    for q, qd, *_ in states(pair, rng):
        ref = pin.computeCoriolisMatrix(pair.model, pair.data, pair.to_pin(q), pair.to_pin(qd))
        close(pair.robot.coriolis_matrix(q, qd), pair.from_pin_mat(ref), "coriolis")


def test_gravity(pair, rng):
    for q, *_ in states(pair, rng):
        ref = pin.computeGeneralizedGravity(pair.model, pair.data, pair.to_pin(q))
        close(pair.robot.gravity(q), pair.from_pin_vec(ref), "gravity")


def test_forward_dynamics(pair, rng):
    for q, qd, _, tau, _ in states(pair, rng):
        tau = 5.0 * tau
        ref = pin.aba(pair.model, pair.data, pair.to_pin(q), pair.to_pin(qd), pair.to_pin(tau))
        close(pair.robot.forward_dynamics(q, qd, tau), pair.from_pin_vec(ref), "forward dynamics")


def test_energies(pair, rng):
    for q, qd, *_ in states(pair, rng):
        qp, vp = pair.to_pin(q), pair.to_pin(qd)
        t = pin.computeKineticEnergy(pair.model, pair.data, qp, vp)
        close(pair.robot.kinetic_energy(q, qd), t, "kinetic energy")
        # Pinocchio: U = -sum_i m_i g^T c_i, zero with every centre of mass at the root's height;
        # with gravity along -z that is sum_i m_i 9.81 z_i, the same convention as adaptarm.
        u = pin.computePotentialEnergy(pair.model, pair.data, qp)
        close(pair.robot.potential_energy(q), u, "potential energy")


def test_inverse_dynamics_regressor(pair, rng):
    cols = pair.regressor_columns()
    for q, qd, qdd, _, _ in states(pair, rng):
        ref = np.asarray(pin.computeJointTorqueRegressor(pair.model, pair.data, pair.to_pin(q), pair.to_pin(qd), pair.to_pin(qdd)))
        ref = ref[pair.order][:, cols]
        close(pair.robot.regressor(q, qd, qd, qdd), ref, "joint torque regressor")


def test_slotine_li_regressor(pair, rng):
    theta = pair.robot.parameters()
    for q, qd, _, qd_r, qdd_r in states(pair, rng):
        qp, vp = pair.to_pin(q), pair.to_pin(qd)
        h = pin_mass_matrix(pair, qp)
        c = np.asarray(pin.computeCoriolisMatrix(pair.model, pair.data, qp, vp))
        g = np.asarray(pin.computeGeneralizedGravity(pair.model, pair.data, qp))
        ref = pair.from_pin_vec(h @ pair.to_pin(qdd_r) + c @ pair.to_pin(qd_r) + g)
        close(pair.robot.regressor(q, qd, qd_r, qdd_r) @ theta, ref, "Y(q, qd, qd_r, qdd_r) theta")


def test_momentum_regressor(pair, rng):
    theta = pair.robot.parameters()
    for q, qd, *_ in states(pair, rng):
        ref = pair.from_pin_vec(pin_mass_matrix(pair, pair.to_pin(q)) @ pair.to_pin(qd))
        close(pair.robot.momentum_regressor(q, qd) @ theta, ref, "Y_p theta = H qd")


def test_gravity_coriolis_transpose_regressor(pair, rng):
    theta = pair.robot.parameters()
    for q, qd, *_ in states(pair, rng):
        qp, vp = pair.to_pin(q), pair.to_pin(qd)
        c = np.asarray(pin.computeCoriolisMatrix(pair.model, pair.data, qp, vp))
        g = np.asarray(pin.computeGeneralizedGravity(pair.model, pair.data, qp))
        ref = pair.from_pin_vec(g - c.T @ vp)
        close(pair.robot.gravity_coriolis_transpose_regressor(q, qd) @ theta, ref, "Y_g theta = G - C^T qd")


def test_base_parameters_reproduce_the_dynamics(pair, rng):
    r = pair.robot
    bp = r.base_parameters()
    assert 0 < bp.count < r.num_parameters
    assert bp.map.shape == (bp.count, r.num_parameters)
    close(bp.values, bp.map @ r.parameters(), "values = map theta")
    for q, qd, qdd, qd_r, qdd_r in states(pair, rng, 5):
        close(bp.regressor(r, q, qd, qd_r, qdd_r) @ bp.values, r.regressor(q, qd, qd_r, qdd_r) @ r.parameters(), "Y_b theta_b")
        close(bp.regressor(r, q, qd, qd, qdd) @ bp.values, r.rnea(q, qd, qdd), "Y_b theta_b = rnea")


def test_base_parameter_count_is_the_rank_of_pinocchios_regressor(pair):
    """The base-parameter count equals the numerical rank (SVD) of Pinocchio's joint-torque
    regressors stacked at random states: an independent computation of the same number."""
    rng = np.random.default_rng(11)
    m, d = pair.model, pair.data
    w = np.vstack(
        [pin.computeJointTorqueRegressor(m, d, rng.uniform(-3, 3, m.nq), rng.uniform(-3, 3, m.nv), rng.uniform(-3, 3, m.nv)) for _ in range(60)]
    )
    s = np.linalg.svd(w, compute_uv=False)
    assert pair.robot.base_parameters().count == int(np.sum(s > 1e-9 * s[0]))


def test_trees_load_whole(robot_files):
    """Trees, not only chains: the Panda keeps its two finger joints (prismatic) and Baxter its two
    seven-joint arms and head pan on one torso."""
    panda = adaptarm.Robot.from_urdf(robot_files["panda"])
    assert panda.dof == 9 and {"panda_finger_joint1", "panda_finger_joint2"} <= set(panda.joint_names)
    baxter = adaptarm.Robot.from_urdf(robot_files["baxter"])
    names = set(baxter.joint_names)
    assert baxter.dof == 19 and "head_pan" in names
    for side in ("left", "right"):
        assert {f"{side}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")} <= names
    # the two arms are independent branches: no inertia couples them
    q = np.zeros(baxter.dof)
    h = baxter.mass_matrix(q)
    left = [i for i, n in enumerate(baxter.joint_names) if n.startswith("left_")]
    right = [i for i, n in enumerate(baxter.joint_names) if n.startswith("right_")]
    assert np.all(h[np.ix_(left, right)] == 0.0)


# real robots whose URDF link inertias break the triangle inequality (rounded or guessed values):
# rejected by default, loaded with inertia_check="semidefinite", and then as Pinocchio computes them
NON_PHYSICAL = {
    "allegro_left_hand": ("allegro_hand_description/urdf/allegro_left_hand.urdf", "link_3.0"),
    "hyq": ("hyq_description/robots/hyq_no_sensors.urdf", "lf_foot"),
    "romeo_small": ("romeo_description/urdf/romeo_small.urdf", "RShoulderYawLink"),
    "pr2": ("pr2_description/urdf/pr2.urdf", "sensor_mount_link"),
}


@pytest.mark.parametrize("name", sorted(NON_PHYSICAL))
def test_non_physical_inertias_are_refused_by_default_and_load_semidefinite(name):
    from conftest import robots_dir

    rel, link = NON_PHYSICAL[name]
    path = robots_dir() / rel
    with pytest.raises(adaptarm.ModelError) as info:
        adaptarm.Robot.from_urdf(path)
    assert "triangle" in str(info.value) and link in str(info.value)
    robot = adaptarm.Robot.from_urdf(path, inertia_check="semidefinite")
    assert robot.dof == pin.buildModelFromUrdf(str(path)).nv


# those without continuous joints (Pinocchio's q is then (cos, sin) per joint; the PR2 has some)
@pytest.mark.parametrize("name", ["allegro_left_hand", "hyq", "romeo_small"])
def test_non_physical_inertias_loaded_semidefinite_agree_with_pinocchio(name, rng):
    from conftest import robots_dir

    p = make_pair(robots_dir() / NON_PHYSICAL[name][0], inertia_check="semidefinite")
    for q, qd, qdd, _, _ in states(p, rng, 3):
        qp, vp, ap = p.to_pin(q), p.to_pin(qd), p.to_pin(qdd)
        close(p.robot.rnea(q, qd, qdd), p.from_pin_vec(pin.rnea(p.model, p.data, qp, vp, ap)), f"{name} rnea")
        close(p.robot.mass_matrix(q), p.from_pin_mat(pin_mass_matrix(p, qp)), f"{name} mass matrix")
        tau = p.robot.rnea(q, qd, qdd)
        close(p.robot.forward_dynamics(q, qd, tau), qdd, f"{name} forward dynamics")


def test_the_inertia_check_is_named_or_refused():
    with pytest.raises(adaptarm.OptionError) as info:
        adaptarm.Robot.from_urdf_string("<robot name='x'/>", inertia_check="loose")
    assert "inertia_check" in str(info.value) and "semidefinite" in str(info.value)


def test_continuous_joints_agree_with_pinocchio_on_the_pr2(rng):
    """The PR2 (30 joints, loaded semidefinite) has continuous joints, whose Pinocchio
    configuration is (cos q, sin q): mapped here, the dynamics agree as for the others."""
    from conftest import robots_dir

    path = robots_dir() / NON_PHYSICAL["pr2"][0]
    robot = adaptarm.Robot.from_urdf(path, inertia_check="semidefinite")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    ids = [model.getJointId(name) for name in robot.joint_names]
    assert sum(model.joints[i].nq == 2 for i in ids) >= 3, "the PR2 has continuous joints"
    v_index = np.array([model.joints[i].idx_v for i in ids])
    assert sorted(v_index) == list(range(model.nv))

    def q_pin(q: np.ndarray) -> np.ndarray:
        out = np.array(pin.neutral(model))
        for qi, i in zip(q, ids):
            j = model.joints[i]
            if j.nq == 2:
                out[j.idx_q : j.idx_q + 2] = (np.cos(qi), np.sin(qi))
            else:
                out[j.idx_q] = qi
        return out

    def v_pin(x: np.ndarray) -> np.ndarray:
        out = np.zeros(model.nv)
        out[v_index] = x
        return out

    n = robot.dof
    for _ in range(3):
        q, qd, qdd = rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)
        qp = q_pin(q)
        close(robot.rnea(q, qd, qdd), np.asarray(pin.rnea(model, data, qp, v_pin(qd), v_pin(qdd)))[v_index], "pr2 rnea")
        h = np.array(pin.crba(model, data, qp))
        h = np.triu(h) + np.triu(h, 1).T
        close(robot.mass_matrix(q), h[np.ix_(v_index, v_index)], "pr2 mass matrix")
        close(robot.gravity(q), np.asarray(pin.computeGeneralizedGravity(model, data, qp))[v_index], "pr2 gravity")
