"""Frames against Pinocchio (PyPI `pin`) on the Panda (with its fingers, and with them locked), the
UR5 and Baxter of `example-robot-data`: every frame both have (every Pinocchio frame but
`universe`, matched by name and kind), all three references, at random states, to 1e-10 relative
(``atol = 1e-10 * max(1, max |reference|)``, as in test_pinocchio.py):

* placements against ``framesForwardKinematics`` + ``data.oMf``;
* Jacobians against ``computeJointJacobians`` + ``getFrameJacobian``;
* bias accelerations ``J' q'`` against ``getFrameClassicalAcceleration`` after
  ``forwardKinematics(model, data, q, v, 0 * v)``.

Then frames added with ``Robot.add_frame`` against Pinocchio's ``addFrame``, the frames of a
base-parameter form and of a scenario's robots, and every documented error.
"""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm
from test_pinocchio import Pair, close, make_pair, states

pin = pytest.importorskip("pinocchio")

REFERENCES = {
    "world": pin.ReferenceFrame.WORLD,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    "local": pin.ReferenceFrame.LOCAL,
}
KINDS = {
    pin.FrameType.BODY: "link",
    pin.FrameType.JOINT: "joint",
    pin.FrameType.FIXED_JOINT: "fixed_joint",
    pin.FrameType.OP_FRAME: "operational",
}
STATES = 4


@pytest.fixture(scope="module", params=["panda", "ur5", "baxter"])
def pair(request, robot_files) -> Pair:
    return make_pair(robot_files[request.param])


def frame_map(robot: adaptarm.Robot, model) -> list[tuple[int, int]]:
    """(adaptarm index, Pinocchio id) of every Pinocchio frame but universe, by name and kind."""
    out = []
    for fid in range(1, model.nframes):
        f = model.frames[fid]
        out.append((robot.frame_id(f.name, kind=KINDS[f.type]), fid))
    return out


def test_every_link_and_joint_is_a_frame_in_pinocchios_order(pair):
    r, m = pair.robot, pair.model
    assert len(r.frame_names) == m.nframes - 1
    assert r.frame_names == [f.name for f in m.frames][1:]
    # and each is found by its name and Pinocchio's kind at Pinocchio's index (less universe)
    assert all(k == fid - 1 for k, fid in frame_map(r, m))


def compare_frames(p: Pair, rng: np.random.Generator, count: int = STATES) -> None:
    r, m, d = p.robot, p.model, p.data
    frames = frame_map(r, m)
    for q, qd, *_ in states(p, rng, count):
        qp, vp = p.to_pin(q), p.to_pin(qd)
        pin.framesForwardKinematics(m, d, qp)
        for k, fid in frames:
            close(r.frame_placement(q, k), d.oMf[fid].homogeneous, f"placement of {m.frames[fid].name}")
        pin.computeJointJacobians(m, d, qp)
        for name, rf in REFERENCES.items():
            for k, fid in frames:
                ref = np.asarray(pin.getFrameJacobian(m, d, fid, rf))[:, p.order]
                close(r.frame_jacobian(q, k, name), ref, f"{name} Jacobian of {m.frames[fid].name}")
        pin.forwardKinematics(m, d, qp, vp, 0 * vp)
        for name, rf in REFERENCES.items():
            for k, fid in frames:
                ref = pin.getFrameClassicalAcceleration(m, d, fid, rf).vector
                close(r.frame_bias_acceleration(q, qd, k, name), ref, f"{name} bias acceleration of {m.frames[fid].name}")


def test_placements_jacobians_and_bias_accelerations_agree_with_pinocchio(pair, rng):
    compare_frames(pair, rng)


def test_frames_of_the_panda_with_locked_fingers_agree_with_pinocchios_reduced_model(robot_files, rng):
    """A scenario's plant locks the fingers (Model::locked): its frames against
    ``buildReducedModel``, where the finger joints become fixed-joint frames on the hand's body."""
    from sim_cases import PANDA_FINGERS, panda_scenario

    urdf = robot_files["panda"]
    scenario = adaptarm.Scenario.from_dict(panda_scenario(urdf, "slotine_li"))
    robot = scenario.robot()
    full = pin.buildModelFromUrdf(str(urdf))
    model = pin.buildReducedModel(full, [full.getJointId(n) for n in PANDA_FINGERS], pin.neutral(full))
    assert robot.dof == model.nv == 7
    assert robot.frame_names == [f.name for f in model.frames][1:]
    assert model.frames[model.getFrameId("panda_finger_joint1")].type == pin.FrameType.FIXED_JOINT
    assert robot.frame_id("panda_finger_joint1", kind="fixed_joint") == robot.frame_id("panda_finger_joint1")
    ids = [model.getJointId(n) for n in robot.joint_names]
    reduced = Pair(robot, model, model.createData(), np.array([model.joints[i].idx_v for i in ids]), np.array([i - 1 for i in ids]))
    compare_frames(reduced, rng)
    # the controller's model (base parameters, 30 % off) has the same frames
    controller_model = scenario.model()
    q = np.full(7, 0.3)
    np.testing.assert_array_equal(controller_model.frame_jacobian(q, "panda_hand"), robot.frame_jacobian(q, "panda_hand"))


def random_placement(rng: np.random.Generator) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3))
    t[:3, 3] = rng.uniform(-0.3, 0.3, 3)
    return t


def test_added_frames_agree_with_pinocchios_add_frame(robot_files, rng):
    p = make_pair(robot_files["panda"])
    robot, model = p.robot, p.model
    for parent in ("panda_hand", "panda_link4", "panda_joint2", "panda_link0"):
        t = random_placement(rng)
        robot = robot.add_frame(f"grasp_{parent}", parent, t)
        pf = model.frames[model.getFrameId(parent)]
        model.addFrame(pin.Frame(f"grasp_{parent}", pf.parentJoint, model.getFrameId(parent), pf.placement * pin.SE3(t), pin.FrameType.OP_FRAME))
    # a frame on an added frame, given by index
    t = random_placement(rng)
    robot = robot.add_frame("tip", len(robot.frame_names) - 1, t)
    pf = model.frames[model.nframes - 1]
    model.addFrame(pin.Frame("tip", pf.parentJoint, model.nframes - 1, pf.placement * pin.SE3(t), pin.FrameType.OP_FRAME))
    assert p.robot.frame_names == robot.frame_names[:-5], "the robot added to is unchanged"
    added = Pair(robot, model, model.createData(), p.order, p.blocks)
    assert robot.frame_names == [f.name for f in model.frames][1:]
    compare_frames(added, rng, 3)


def test_frame_origin_acceleration_is_j_qdd_plus_bias(robot_files, rng):
    """``J qdd + J' qd`` is the frame origin's classical acceleration: Pinocchio's, at qdd != 0."""
    p = make_pair(robot_files["ur5"])
    m, d = p.model, p.data
    for q, qd, qdd, *_ in states(p, rng, 3):
        pin.forwardKinematics(m, d, p.to_pin(q), p.to_pin(qd), p.to_pin(qdd))
        for name in ("tool0", "wrist_2_link"):
            acc = p.robot.frame_jacobian(q, name, "local_world_aligned") @ qdd + p.robot.frame_bias_acceleration(q, qd, name)
            ref = pin.getFrameClassicalAcceleration(m, d, m.getFrameId(name), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).vector
            close(acc, ref, f"classical acceleration of {name}")


def test_a_base_parameter_form_keeps_the_frames(robot_files):
    robot = adaptarm.Robot.from_urdf(robot_files["ur5"])
    robot = robot.add_frame("grasp", "tool0", random_placement(np.random.default_rng(3)))
    base = robot.base_form()
    assert base.frame_names == robot.frame_names
    q, qd = np.linspace(-1, 1, 6), np.linspace(0.5, -0.5, 6)
    np.testing.assert_array_equal(base.frame_jacobian(q, "grasp", "local"), robot.frame_jacobian(q, "grasp", "local"))
    np.testing.assert_array_equal(base.frame_bias_acceleration(q, qd, "grasp"), robot.frame_bias_acceleration(q, qd, "grasp"))
    # frames are added to the robot a base form is made from
    with pytest.raises(adaptarm.OptionError, match="before base_form"):
        base.add_frame("other", "tool0", np.eye(4))


def test_frame_errors(robot_files):
    robot = adaptarm.Robot.from_urdf(robot_files["panda"])
    q = np.zeros(robot.dof)
    with pytest.raises(adaptarm.FrameError) as info:
        robot.frame_jacobian(q, "panda_hnd")
    assert isinstance(info.value, adaptarm.OptionError)
    assert info.value.frame == "'panda_hnd'" and info.value.name == "frame"
    assert "'panda_hand' (link)" in str(info.value), "the closest names are listed"
    with pytest.raises(adaptarm.FrameError, match="0 to 24"):
        robot.frame_placement(q, len(robot.frame_names))
    with pytest.raises(adaptarm.FrameError):
        robot.frame_placement(q, -1)
    with pytest.raises(TypeError):
        robot.frame_placement(q, 2.5)
    with pytest.raises(adaptarm.FrameError, match="kind fixed_joint"):
        robot.frame_id("panda_hand", kind="fixed_joint")
    with pytest.raises(adaptarm.OptionError, match="kind"):
        robot.frame_id("panda_hand", kind="body")
    with pytest.raises(adaptarm.OptionError) as info:
        robot.frame_jacobian(q, "panda_hand", "WORLD")
    assert info.value.name == "reference" and not isinstance(info.value, adaptarm.FrameError)
    with pytest.raises(adaptarm.ShapeError):
        robot.frame_jacobian(q[1:], "panda_hand")
    with pytest.raises(adaptarm.NonFiniteError) as info:
        robot.frame_bias_acceleration(q, np.full(robot.dof, np.nan), "panda_hand")
    assert info.value.argument == "qd"
    # add_frame: a used name, a bad placement
    with pytest.raises(adaptarm.FrameError, match="already exists"):
        robot.add_frame("panda_link3", "panda_hand", np.eye(4))
    with pytest.raises(adaptarm.ShapeError):
        robot.add_frame("tool", "panda_hand", np.eye(3))
    bad = np.eye(4)
    bad[3, 0] = 1.0
    with pytest.raises(adaptarm.OptionError, match="last row"):
        robot.add_frame("tool", "panda_hand", bad)
    with pytest.raises(adaptarm.OptionError, match="rotation"):
        robot.add_frame("tool", "panda_hand", 2 * np.eye(4) - np.diag([0, 0, 0, 1]))
    with pytest.raises(adaptarm.NonFiniteError):
        robot.add_frame("tool", "panda_hand", np.full((4, 4), np.nan))
    # closed-form arms have no frames
    arm = adaptarm.robots.kco89_arm()
    assert arm.frame_names == []
    for call in (lambda: arm.frame_jacobian([0, 0], "tip"), lambda: arm.frame_id("x"), lambda: arm.add_frame("x", 0, np.eye(4))):
        with pytest.raises(adaptarm.FrameError, match="kinematic tree") as info:
            call()
        assert info.value.frame == "kco89_arm"


def test_a_name_shared_by_a_link_and_a_joint_needs_its_kind():
    text = """<robot name="clash"><link name="base"/>
      <link name="arm"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
      <link name="tip"/>
      <joint name="arm_joint" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="arm" type="fixed"><origin xyz="0.5 0 0"/><parent link="arm"/><child link="tip"/></joint></robot>"""
    robot = adaptarm.Robot.from_urdf_string(text)
    assert robot.frame_names == ["base", "arm_joint", "arm", "arm", "tip"]
    with pytest.raises(adaptarm.FrameError, match="link, fixed_joint") as info:
        robot.frame_jacobian([0.3], "arm")
    assert info.value.frame == "arm"
    link, joint = robot.frame_id("arm", kind="link"), robot.frame_id("arm", kind="fixed_joint")
    assert (link, joint) == (2, 3)
    np.testing.assert_allclose(robot.frame_placement([0.0], joint)[:3, 3], [0.5, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(robot.frame_placement([0.0], link)[:3, 3], [0.0, 0.0, 0.0], atol=1e-15)


FRAME_METHODS = {
    "frame_placement": ["q"],
    "frame_jacobian": ["q"],
    "frame_bias_acceleration": ["q", "qd"],
}


@pytest.mark.parametrize(("method", "argument"), [(m, a) for m, args in FRAME_METHODS.items() for a in args])
def test_every_array_argument_is_checked(method, argument):
    arm = adaptarm.robots.demo_arm()
    n = arm.dof
    good = {a: np.full(n, 0.2) for a in FRAME_METHODS[method]}
    fn = getattr(arm, method)
    ref = fn(**good, frame="tool")
    np.testing.assert_array_equal(fn(**{k: list(v) for k, v in good.items()}, frame=arm.frame_id("tool")), ref)
    for value, actual in ((np.zeros(n + 1), f"({n + 1},)"), (np.zeros((n, 1)), f"({n}, 1)"), (0.5, "()")):
        with pytest.raises(adaptarm.ShapeError) as info:
            fn(**{**good, argument: value}, frame="tool")
        assert (info.value.argument, info.value.expected, info.value.actual) == (argument, f"({n},)", actual)
    for bad in (np.nan, np.inf):
        x = good[argument].copy()
        x[1] = bad
        with pytest.raises(adaptarm.NonFiniteError) as info:
            fn(**{**good, argument: x}, frame="tool")
        assert (info.value.argument, info.value.index) == (argument, 1)
