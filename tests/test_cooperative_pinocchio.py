"""The cooperative plant against Pinocchio 4's ``constraintDynamics`` with two ``CONTACT_6D``
rigid constraints: joint accelerations, the object's acceleration and the grasp wrenches agree to
1e-8 at random consistent states and torques, for ZA91-coop (two planar 3-link arms holding a bar)
and for two Pandas holding a box (spatial, 9 joints each, from example-robot-data's URDF).

Pinocchio's model is built here from the numbers of SPEC.md section 3 (independently of the Rust
builder): each arm a chain of three revolute-z joints with uniform rods, the bar a free-flyer
joint (so the out-of-plane constraint rows have full rank), each grasp a 6-D constraint between
the arm's tip and the bar's grasp frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from adaptarm import _core

pin = pytest.importorskip("pinocchio")

LENGTHS = (0.45, 0.40, 0.15)
MASSES = ((2.0, 1.5, 0.5), (2.2, 1.3, 0.6))
BASES = ((0.0, 0.0), (1.2, 0.0))
BAR_MASS, BAR_LENGTH = 1.5, 0.4


def rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rod(mass: float, length: float) -> "pin.Inertia":
    i = mass * length**2 / 12.0
    return pin.Inertia(mass, np.array([length / 2.0, 0.0, 0.0]), np.diag([1e-9 * mass * length**2, i, i]))


def pinocchio_case():
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    tips = []
    for a, (base, masses) in enumerate(zip(BASES, MASSES)):
        parent, offset = 0, np.array([base[0], base[1], 0.0])
        for i, (length, mass) in enumerate(zip(LENGTHS, masses)):
            j = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), offset), f"arm{a + 1}_joint{i + 1}")
            model.appendBodyToJoint(j, rod(mass, length), pin.SE3.Identity())
            parent, offset = j, np.array([length, 0.0, 0.0])
        tips.append(parent)
    bar = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "bar")
    i_bar = BAR_MASS * BAR_LENGTH**2 / 12.0
    model.appendBodyToJoint(bar, pin.Inertia(BAR_MASS, np.zeros(3), np.diag([1e-9, i_bar, i_bar])), pin.SE3.Identity())
    tip = pin.SE3(np.eye(3), np.array([LENGTHS[-1], 0.0, 0.0]))
    grasps = [pin.SE3(np.eye(3), np.array([-BAR_LENGTH / 2, 0.0, 0.0])), pin.SE3(rz(np.pi), np.array([BAR_LENGTH / 2, 0.0, 0.0]))]
    models = pin.StdVec_RigidConstraintModel(
        [pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, t, tip, bar, g, pin.ReferenceFrame.LOCAL) for t, g in zip(tips, grasps)]
    )
    datas = pin.StdVec_RigidConstraintData([c.createData() for c in models])
    data = model.createData()
    pin.initConstraintDynamics(model, data, models, datas)
    return model, data, models, datas, tips


def to_pinocchio(x: np.ndarray):
    """adaptarm's planar state -> Pinocchio's q, v (the bar's free-flyer twist in its own axes)."""
    q_arms, (px, py, th) = x[:6], x[6:9]
    qd_arms, (vx, vy, w) = x[9:15], x[15:18]
    quat = np.array([0.0, 0.0, np.sin(th / 2), np.cos(th / 2)])  # x, y, z, w
    q = np.concatenate([q_arms, [px, py, 0.0], quat])
    r = rz(th)
    v = np.concatenate([qd_arms, r.T @ np.array([vx, vy, 0.0]), [0.0, 0.0, w]])
    return q, v


def test_accelerations_and_grasp_wrenches_agree_with_constraint_dynamics() -> None:
    plant = _core.za91_coop_plant()
    model, data, cmodels, cdatas, tips = pinocchio_case()
    # two 6-D grasps of a free-flying bar over-constrain its out-of-plane motion (6 rows, 3 degrees of
    # freedom): the Delassus matrix is singular there, so the proximal iterations (mu > 0) solve it
    prox = pin.ProximalSettings(1e-14, 1e-6, 1000)
    rng = np.random.default_rng(7)
    worst = {"qdd": 0.0, "bar": 0.0, "wrench": 0.0}
    for _ in range(20):
        pose = np.array([0.6, 0.45, 0.0]) + rng.uniform([-0.06, -0.05, -0.25], [0.06, 0.12, 0.25])
        twist = rng.uniform(-0.5, 0.5, 3)
        q, qd = plant.holding_configuration(pose, twist)
        x = plant.consistent_state(q, qd)
        assert plant.grasp_residual(x) < 1e-12
        tau = rng.uniform(-15.0, 15.0, 6)
        qdd, nu_dot, f = plant.forward_dynamics(x, tau)
        assert qdd.shape == (6,) and nu_dot.shape == (3,) and f.shape == (2, 3)  # a wrench a row, as a run's

        qp, vp = to_pinocchio(x)
        a = pin.constraintDynamics(model, data, qp, vp, np.concatenate([tau, np.zeros(6)]), cmodels, cdatas, prox)
        # joints
        worst["qdd"] = max(worst["qdd"], float(np.max(np.abs(a[:6] - qdd))))
        # the bar: Pinocchio's free-flyer acceleration is d/dt of the body-axes twist; adaptarm's is
        # d/dt [v; w] in world axes: vdot_world = R (a_lin + w_b x v_b), wdot_world = R a_ang
        r = rz(x[8])
        v_b, w_b = vp[6:9], vp[9:12]
        lin = r @ (a[6:9] + np.cross(w_b, v_b))
        ang = r @ a[9:12]
        bar_pin = np.array([lin[0], lin[1], ang[2]])
        worst["bar"] = max(worst["bar"], float(np.max(np.abs(bar_pin - nu_dot))))
        # the grasp wrenches: Pinocchio's lambda is the constraint force on the arm's tip (joint 1
        # of the constraint), in the contact frame (LOCAL) about the tip; adaptarm's F_i is the
        # wrench the arm applies to the bar at the same point, world axes: F_i = -R_tip lambda_i
        pin.framesForwardKinematics(model, data, qp)
        for i, tip in enumerate(tips):
            lam = data.lambda_c[6 * i : 6 * i + 6]
            r_tip = data.oMi[tip].rotation
            force = -(r_tip @ lam[:3])
            moment = -(r_tip @ lam[3:])
            f_pin = np.array([force[0], force[1], moment[2]])
            worst["wrench"] = max(worst["wrench"], float(np.max(np.abs(f_pin - f[i]))))
            # out of the plane nothing is needed to hold the bar
            assert abs(force[2]) < 1e-8 and abs(moment[0]) < 1e-8 and abs(moment[1]) < 1e-8
    print(worst)
    assert worst["qdd"] < 1e-8, worst
    assert worst["bar"] < 1e-8, worst
    assert worst["wrench"] < 1e-8, worst


def test_the_consistent_state_refuses_arms_that_do_not_hold_the_bar() -> None:
    plant = _core.za91_coop_plant()
    q, qd = plant.holding_configuration([0.6, 0.45, 0.0], [0.0, 0.0, 0.0])
    q = q.copy()
    q[4] += 0.01
    with pytest.raises(_core.OptionError, match="grasp off the object"):
        plant.consistent_state(q, qd)


# ---------------------------------------------------------------------------------------------
# two Pandas holding a 0.3 m box (spatial, redundant arms: 9 joints each with the fingers)

BOX = 0.3
PANDA_BASES = ((0.0, -0.55, 0.0), (0.0, 0.55, 0.0))
READY = [0.0, -0.3, 0.0, -2.0, 0.0, 1.9, 0.785, 0.02, 0.02]


def two_pandas_scenario(urdf: str) -> dict:
    """Two Pandas facing each other across a box held at its -y and +y faces, the hands' approach
    axes (z) pointing into the box."""
    arms = []
    for i, (base, roll) in enumerate(zip(PANDA_BASES, (-np.pi / 2, np.pi / 2))):
        side = -1.0 if i == 0 else 1.0
        arms.append(
            {
                "name": f"panda{i + 1}",
                "kind": "urdf",
                "urdf": urdf,
                "frame": "panda_hand",
                "base": [*base, 0.0, 0.0, 0.0],
                "grasp": [0.0, side * BOX / 2, 0.0, roll, 0.0, 0.0],
                "posture": [side * -0.5 if k == 0 else v for k, v in enumerate(READY)],
            }
        )
    return {
        "duration": 1.0,
        "space": "spatial",
        "gravity": [0.0, 0.0, -9.81],
        "arms": arms,
        "object": {"mass": 1.2, "inertia": [1.2 * BOX**2 / 6] * 3, "trajectory": {"kind": "hold", "start": [0.45, 0.0, 0.4, 0.0, 0.0, 0.0]}},
        "controller": {"kind": "none"},
    }


def rpy(roll: float) -> np.ndarray:
    c, s = np.cos(roll), np.sin(roll)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def pinocchio_two_pandas(urdf: str):
    text = Path(urdf).read_text()
    model = pin.Model()
    hands = []
    for i, base in enumerate(PANDA_BASES):
        arm = pin.buildModelFromXML(text.replace('"panda_', f'"p{i + 1}_panda_'))
        model = pin.appendModel(model, arm, 0, pin.SE3(np.eye(3), np.array(base)))
        hands.append(model.getFrameId(f"p{i + 1}_panda_hand"))
    box = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "box")
    model.appendBodyToJoint(box, pin.Inertia(1.2, np.zeros(3), np.eye(3) * 1.2 * BOX**2 / 6), pin.SE3.Identity())
    cms = []
    for i, f in enumerate(hands):
        side = -1.0 if i == 0 else 1.0
        frame = model.frames[f]
        grasp = pin.SE3(rpy(-np.pi / 2 if i == 0 else np.pi / 2), np.array([0.0, side * BOX / 2, 0.0]))
        cms.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, frame.parentJoint, frame.placement, box, grasp, pin.ReferenceFrame.LOCAL))
    cms = pin.StdVec_RigidConstraintModel(cms)
    cds = pin.StdVec_RigidConstraintData([c.createData() for c in cms])
    data = model.createData()
    pin.initConstraintDynamics(model, data, cms, cds)
    return model, data, cms, cds, hands


def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    return pin.Quaternion(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix()


def test_two_pandas_holding_a_box_agree_with_constraint_dynamics(tmp_path) -> None:
    from conftest import robots_dir

    urdf = str(robots_dir() / "panda_description/urdf/panda.urdf")
    plant = _core.cooperative_plant(two_pandas_scenario(urdf))
    assert plant.space == "spatial" and plant.dof == 18
    model, data, cms, cds, hands = pinocchio_two_pandas(urdf)
    assert model.nv == 18 + 6
    prox = pin.ProximalSettings(1e-14, 0.0, 1)
    rng = np.random.default_rng(3)
    worst = {"qdd": 0.0, "box": 0.0, "wrench": 0.0}
    for _ in range(6):
        rot = pin.exp3(rng.uniform(-0.2, 0.2, 3))
        quat = pin.Quaternion(rot)
        pose = np.concatenate([[0.45, 0.0, 0.4] + rng.uniform(-0.04, 0.04, 3), [quat.w, quat.x, quat.y, quat.z]])
        twist = rng.uniform(-0.2, 0.2, 6)
        q, qd = plant.holding_configuration(pose, twist)
        x = plant.consistent_state(q, qd)
        assert plant.grasp_residual(x) < 1e-10
        tau = rng.uniform(-10.0, 10.0, 18)
        qdd, nu_dot, f = plant.forward_dynamics(x, tau)
        assert qdd.shape == (18,) and nu_dot.shape == (6,) and f.shape == (len(hands), 6)  # a wrench a row, as a run's
        # adaptarm's state -> Pinocchio's
        p, qw = x[18:21], x[21:25]
        r = quat_wxyz_to_matrix(qw)
        v_w, w_w = x[43:46], x[46:49]
        qp = np.concatenate([x[:18], p, [qw[1], qw[2], qw[3], qw[0]]])
        v_b, w_b = r.T @ v_w, r.T @ w_w
        vp = np.concatenate([x[25:43], v_b, w_b])
        a = pin.constraintDynamics(model, data, qp, vp, np.concatenate([tau, np.zeros(6)]), cms, cds, prox)
        worst["qdd"] = max(worst["qdd"], float(np.max(np.abs(a[:18] - qdd))))
        box_pin = np.concatenate([r @ (a[18:21] + np.cross(w_b, v_b)), r @ a[21:24]])
        worst["box"] = max(worst["box"], float(np.max(np.abs(box_pin - nu_dot))))
        pin.framesForwardKinematics(model, data, qp)
        for i, fid in enumerate(hands):
            lam = data.lambda_c[6 * i : 6 * i + 6]
            r_hand = data.oMf[fid].rotation
            f_pin = -np.concatenate([r_hand @ lam[:3], r_hand @ lam[3:]])
            worst["wrench"] = max(worst["wrench"], float(np.max(np.abs(f_pin - f[i]))))
    print(worst)
    assert worst["qdd"] < 1e-8, worst
    assert worst["box"] < 1e-8, worst
    assert worst["wrench"] < 1e-8, worst
