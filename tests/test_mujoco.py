"""MuJoCo as an independent plant (`adaptarm.mujoco_plant`, ``plant.engine = "mujoco"``).

The MJCF models keep the arms' dynamics exactly: MuJoCo's ``mj_inverse`` and ``mj_fullM`` equal
`Robot.rnea` and `Robot.mass_matrix` to 1e-10 at random states on the Panda, the UR5 and the
papers' KCO89 (absolute angles) and PT01 arms. With MuJoCo's RK4 at the same step the joint
trajectories of a 2-s Slotine-Li adaptive run agree with adaptarm's plant to 1e-6 rad (friction,
a payload change and a disturbance carried over too); MuJoCo's semi-implicit Euler differs by a
first-order error that halves with the step. A MuJoCo run is the same `Run` (arrays, metrics,
certificate), works with `compare` and the plots, and a failed MuJoCo step stops the run with its
partial run. What MuJoCo cannot express is refused by scenario validation.
"""

from __future__ import annotations

import faulthandler
import math
import runpy
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import adaptarm
from adaptarm import mujoco_plant
from adaptarm.mujoco_plant import MujocoArm, MujocoError
from sim_cases import panda_scenario

mujoco = pytest.importorskip("mujoco")

REPO = Path(__file__).resolve().parents[1]

UR5_KD = [20.0, 20.0, 10.0, 2.0, 2.0, 0.5]


def _sampled(d: dict[str, Any], **extra: Any) -> dict[str, Any]:
    d = dict(d)
    d["sampling"] = {"mode": "sampled", "period": 0.001, "substeps": 1, **extra}
    return d


def _panda(robot_files: dict[str, Path], **sections: Any) -> adaptarm.Scenario:
    return adaptarm.Scenario.from_dict(_sampled(panda_scenario(robot_files["panda"], "slotine_li", **sections)))


def _ur5(robot_files: dict[str, Path], **sections: Any) -> adaptarm.Scenario:
    d: dict[str, Any] = {
        "name": "ur5_slotine_li",
        "duration": 2.0,
        "robot": {"kind": "urdf", "urdf": str(robot_files["ur5"])},
        "model": {"parameterisation": "base", "parameter_scale": 1.3},
        "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": UR5_KD},
        "adaptation": {"kind": "gradient", "gamma": 0.5},
        "trajectory": {"kind": "sinusoid", "offset": [0.0, -1.2, 1.2, -1.5, -1.5, 0.0], "amplitude": 0.3, "frequency": 0.5, "phase": math.pi / 2},
        "output": {"decimation": 10, "metrics_after": 1.0},
    }
    for key, value in sections.items():
        d[key] = {**d.get(key, {}), **value}
    return adaptarm.Scenario.from_dict(_sampled(d))


def _kco89() -> adaptarm.Scenario:
    """KCO89's arm and reference under a Slotine-Li adaptive controller, sampled at 1 kHz."""
    return adaptarm.scenarios.load("kco89").with_values(
        {
            "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": [2.0, 1.0]},
            "sampling": {"mode": "sampled", "period": 0.001, "substeps": 1, "integrator": "rk4"},
        }
    )


def _pt01() -> adaptarm.Scenario:
    """PT01's arm and circle under a Slotine-Li adaptive controller with measured velocity, 2 s."""
    return adaptarm.scenarios.load("pt01").with_values(
        {
            "duration": 2.0,
            "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": [20.0, 3.0]},
            "observer": {"kind": "none"},
            "sensor": None,
            "sampling": {"mode": "sampled", "period": 0.001, "substeps": 1, "integrator": "rk4"},
            "output.metrics_after": 1.0,
        }
    )


@pytest.fixture(scope="module")
def cases(robot_files: dict[str, Path]) -> dict[str, adaptarm.Scenario]:
    return {"panda": _panda(robot_files), "ur5": _ur5(robot_files), "kco89": _kco89(), "pt01": _pt01()}


def _mujoco(s: adaptarm.Scenario, **changes: Any) -> adaptarm.Scenario:
    return s.with_values({"plant.engine": "mujoco", **{f"plant.{k}": v for k, v in changes.items()}})


def _max_q_difference(a: adaptarm.Run, b: adaptarm.Run) -> float:
    assert a.t.shape == b.t.shape
    np.testing.assert_array_equal(a.t, b.t)
    return float(np.max(np.abs(a.q - b.q)))


# ---------------------------------------------------------------------------------------------
# the model: MuJoCo's dynamics are the arm's


@pytest.mark.parametrize("case", ["panda", "ur5", "kco89", "pt01"])
def test_mj_inverse_and_mj_fullm_equal_rnea_and_the_mass_matrix(cases, case, rng):
    s = cases[case]
    robot = s.robot()
    arm = MujocoArm.from_scenario(_mujoco(s))
    assert arm.joint_names == robot.joint_names
    n = robot.dof
    for _ in range(20):
        q, qd, qdd = rng.uniform(-math.pi, math.pi, n), rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        tau = robot.rnea(q, qd, qdd)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=1e-10 * max(1.0, np.abs(tau).max()))
        h = robot.mass_matrix(q)
        np.testing.assert_allclose(arm.mass_matrix(q), h, rtol=0, atol=1e-10 * max(1.0, np.abs(h).max()))
        qdd_mj = arm.forward_dynamics(q, qd, tau)
        np.testing.assert_allclose(qdd_mj, qdd, rtol=0, atol=1e-8)


def test_the_mjcf_has_no_geometry_damping_armature_or_limits(cases):
    for case in ("panda", "ur5"):
        m = MujocoArm.from_scenario(_mujoco(cases[case])).model
        assert m.ngeom == 0 and m.ntendon == 0 and m.nu == 0
        assert not np.any(m.dof_damping) and not np.any(m.dof_armature) and not np.any(m.dof_frictionloss)
        assert not np.any(m.jnt_limited)
        np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -9.81])
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # the Panda's fingers are locked: 7 joints, and the URDF's own damping (0.003) is not used
    assert MujocoArm.from_scenario(_mujoco(cases["panda"])).model.nv == 7


def test_the_viewers_shapes_change_no_dynamics(cases, rng):
    plain = MujocoArm.from_scenario(_mujoco(cases["ur5"]))
    shown = MujocoArm.from_scenario(_mujoco(cases["ur5"]), visual=True)
    assert shown.model.ngeom > 0 and plain.model.ngeom == 0
    assert not np.any(shown.model.geom_contype) and not np.any(shown.model.geom_conaffinity)
    q, qd, qdd = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6)
    np.testing.assert_array_equal(shown.inverse_dynamics(q, qd, qdd), plain.inverse_dynamics(q, qd, qdd))


def test_a_locked_joint_away_from_zero_and_a_gravity_override_are_carried_over(robot_files, rng):
    d = panda_scenario(robot_files["panda"], "slotine_li")
    d["robot"].update(fixed_joints=["panda_finger_joint1", "panda_finger_joint2", "panda_joint7"], fixed_positions=[0.02, 0.03, 0.7], gravity=[0.5, -1.0, -9.0])
    d["controller"]["kd"] = 5.0
    d["trajectory"].update(offset=0.0, amplitude=0.1)
    s = adaptarm.Scenario.from_dict(_sampled(d))
    robot, arm = s.robot(), MujocoArm.from_scenario(_mujoco(s))
    assert robot.dof == 6 == arm.model.nv
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6)
        tau = robot.rnea(q, qd, qdd)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=1e-10 * max(1.0, np.abs(tau).max()))


def test_the_closed_form_bodies_reproduce_any_feasible_parameters_and_refuse_the_others(rng):
    for theta in ([0.15, 0.04, 0.03, 0.025], [1.0, 0.5, -0.3, 0.4], [0.2, 0.1, 0.0, 0.0]):
        arm = MujocoArm.two_link("kco89", theta)
        ref = adaptarm.Scenario.from_dict(
            {"duration": 1.0, "robot": {"kind": "kco89", "parameters": theta}, "controller": {"kind": "pd_gravity", "kp": 1.0, "kd": 1.0}, "trajectory": {"kind": "kco89"}}
        ).robot()
        for _ in range(5):
            q, qd, qdd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
            np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), ref.rnea(q, qd, qdd), rtol=0, atol=1e-12)
    arm = MujocoArm.two_link("pt01", [4.0, 0.5, 0.6])
    ref = adaptarm.Scenario.from_dict(
        {"duration": 1.0, "robot": {"kind": "pt01", "parameters": [4.0, 0.5, 0.6]}, "controller": {"kind": "pd_gravity", "kp": 1.0, "kd": 1.0}, "trajectory": {"kind": "kco89"}}
    ).robot()
    q, qd, qdd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), ref.rnea(q, qd, qdd), rtol=0, atol=1e-12)
    with pytest.raises(MujocoError, match="positive definite"):
        mujoco_plant.mjcf_two_link("kco89", [0.1, 0.1, 0.1, 0.1])  # theta3^2 + theta4^2 > theta1 theta2
    with pytest.raises(MujocoError, match="4 parameters"):
        mujoco_plant.mjcf_two_link("kco89", [0.1, 0.1, 0.1])


def test_a_moving_link_without_mass_is_refused_with_the_link_named():
    urdf = """<robot name="r"><link name="base"/><link name="a"/>
      <link name="b"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="j1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
      <joint name="j2" type="continuous"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint></robot>"""
    with pytest.raises(MujocoError, match="mass") as err:
        MujocoArm.from_urdf(urdf)
    assert isinstance(err.value, adaptarm.AdaptarmError)


# ---------------------------------------------------------------------------------------------
# agreement of whole runs


@pytest.fixture(scope="module")
def agreement(cases) -> dict[str, tuple[adaptarm.Run, adaptarm.Run]]:
    return {case: (adaptarm.simulate(s), adaptarm.simulate(_mujoco(s))) for case, s in cases.items()}


@pytest.mark.parametrize("case", ["panda", "ur5", "kco89", "pt01"])
def test_rk4_trajectories_agree_with_adaptarms_plant_to_1e_6_rad_over_2_s(agreement, case):
    ours, theirs = agreement[case]
    assert ours.status == theirs.status == "completed"
    assert ours.t[-1] == pytest.approx(2.0)
    assert _max_q_difference(ours, theirs) < 1e-6
    # the run is a real adaptive run: the estimates moved and the arm followed its reference
    assert np.abs(theirs.theta_hat[-1] - theirs.theta_hat[0]).max() > 1e-3
    assert np.abs(theirs.q - theirs.q_ref).max() < 0.5


def test_a_mujoco_run_is_the_same_run(agreement):
    ours, theirs = agreement["panda"]
    assert ours.names == theirs.names
    assert set(ours.metrics) == set(theirs.metrics)
    assert ours.certificate is not None and theirs.certificate is not None
    assert set(ours.certificate) == set(theirs.certificate)
    assert ours.info["plant"] == "arm" and theirs.info["plant"] == "mujoco/rk4"
    assert theirs.theta_true is not None
    np.testing.assert_array_equal(ours.theta_true, theirs.theta_true)
    # the monitors use the true arm's mass matrix at MuJoCo's states
    np.testing.assert_allclose(theirs.storage, ours.storage, rtol=1e-5, atol=1e-9)
    for key in ("rms_error", "peak_error_after"):
        np.testing.assert_allclose(theirs.metrics[key], ours.metrics[key], rtol=1e-4, atol=1e-9)


def test_semi_implicit_euler_differs_by_a_first_order_error(cases, agreement):
    """MuJoCo's default integrator: the difference from adaptarm's RK4 (whose own error is ~1e-12
    here) is Euler's truncation error, about proportional to the step."""
    s = cases["panda"]
    ours = agreement["panda"][0]
    d1 = _max_q_difference(ours, adaptarm.simulate(_mujoco(s, mujoco_integrator="euler")))
    d2 = _max_q_difference(ours, adaptarm.simulate(_mujoco(s.with_values({"sampling.substeps": 2}), mujoco_integrator="euler")))
    assert 1e-5 < d1 < 1e-2
    assert 1.6 < d1 / d2 < 2.4


@pytest.mark.parametrize("case", ["panda", "kco89"])
def test_viscous_friction_is_joint_damping_and_agrees(cases, case):
    viscous = [0.5, 0.5, 0.3, 0.3, 0.1, 0.1, 0.05] if case == "panda" else [0.02, 0.01]
    s = cases[case].with_values({"plant.viscous": viscous})
    m = MujocoArm.from_scenario(_mujoco(s)).model
    if case == "panda":
        np.testing.assert_array_equal(m.dof_damping, viscous)
    else:  # absolute angles: one damped tendon per absolute angle
        assert m.ntendon == 2 and not np.any(m.dof_damping)
    ours, theirs = adaptarm.simulate(s), adaptarm.simulate(_mujoco(s))
    assert np.abs(ours.q - adaptarm.simulate(cases[case]).q).max() > 1e-5  # the friction acts
    assert _max_q_difference(ours, theirs) < 1e-6


@pytest.mark.parametrize("time", [1.0, 1.0004])
def test_a_payload_change_switches_mujocos_inertias_and_agrees(robot_files, time, rng, tmp_path):
    payload = {"time": time, "mass": 1.5, "com": [0.01, -0.02, 0.1], "inertia": [0.003, 0.0001, 0.003, 0.0, 0.0002, 0.002]}
    s = _panda(robot_files, plant={"payload": payload})
    arm = MujocoArm.from_scenario(_mujoco(s))
    q = rng.uniform(-2, 2, 7)
    h0 = arm.mass_matrix(q)
    np.testing.assert_allclose(h0, s.robot().mass_matrix(q), rtol=0, atol=1e-10)
    arm.set_segment(1)
    h1 = arm.mass_matrix(q)
    assert np.abs(h1 - h0).max() > 1e-2
    # the arm after the change: the payload as a point mass and inertia on the last body, in adaptarm
    (tmp_path / "panda_payload.urdf").write_text(_urdf_with_payload(robot_files["panda"], payload))
    after = _panda({"panda": tmp_path / "panda_payload.urdf"}).robot()
    np.testing.assert_allclose(h1, after.mass_matrix(q), rtol=0, atol=1e-10)
    arm.set_segment(0)
    np.testing.assert_array_equal(arm.mass_matrix(q), h0)
    ours, theirs = adaptarm.simulate(s), adaptarm.simulate(_mujoco(s))
    assert np.abs(ours.q - adaptarm.simulate(_panda(robot_files)).q).max() > 1e-3  # the payload acts
    assert _max_q_difference(ours, theirs) < 1e-6


def _urdf_with_payload(path: Path, payload: dict[str, Any]) -> str:
    """The Panda's URDF with the payload as a link fixed to panda_link7 (the last moving body)."""
    ixx, ixy, iyy, ixz, iyz, izz = payload["inertia"]
    x, y, z = payload["com"]
    extra = (
        f'<link name="payload"><inertial><origin xyz="{x} {y} {z}"/><mass value="{payload["mass"]}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial></link>'
        '<joint name="payload_joint" type="fixed"><parent link="panda_link7"/><child link="payload"/></joint>'
    )
    return path.read_text().replace("</robot>", extra + "</robot>")


def test_a_closed_form_payload_change_agrees(cases):
    s = cases["kco89"].with_values({"plant.payload": {"time": 1.0, "parameters": [0.2, 0.06, 0.04, 0.03]}})
    ours, theirs = adaptarm.simulate(s), adaptarm.simulate(_mujoco(s))
    assert _max_q_difference(ours, theirs) < 1e-6


def test_a_disturbance_goes_into_qfrc_applied_at_each_steps_middle(cases):
    """The disturbance is evaluated at the middle of each MuJoCo step and held over it: exact in
    the impulse to third order, in the position to second order, so the difference from adaptarm's
    RK4 (which evaluates it at every stage) falls 4 times with half the step."""
    dist = {"constant": 0.2, "amplitude": 1.0, "frequency": 2.0, "phase": 0.3}
    diffs = []
    for substeps in (1, 2):
        s = cases["panda"].with_values({"plant.disturbance": dist, "sampling.substeps": substeps})
        ours, theirs = adaptarm.simulate(s), adaptarm.simulate(_mujoco(s))
        assert np.abs(ours.q - adaptarm.simulate(cases["panda"]).q).max() > 1e-2  # the disturbance acts
        diffs.append(_max_q_difference(ours, theirs))
    assert diffs[0] < 1e-4
    assert 3.5 < diffs[0] / diffs[1] < 4.5


def test_substeps_set_mujocos_step(cases):
    s = cases["kco89"].with_values({"sampling.period": 0.004, "sampling.substeps": 4})
    arm = MujocoArm.from_scenario(_mujoco(s))
    assert arm.model.opt.timestep == pytest.approx(1e-3) and arm.substeps == 4
    assert _max_q_difference(adaptarm.simulate(s), adaptarm.simulate(_mujoco(s))) < 1e-6


def test_a_batch_of_mujoco_runs_gives_the_single_runs_bit_for_bit(cases):
    s = _mujoco(cases["kco89"])
    runs = adaptarm.simulate_batch(s.sweep("adaptation.gamma", [0.1, 0.3]))
    for run, gamma in zip(runs, [0.1, 0.3]):
        np.testing.assert_array_equal(run.q, adaptarm.simulate(s.with_values({"adaptation.gamma": gamma})).q)
    # a progress callback (a watched run on a worker thread) gives the same run too
    seen: list[float] = []
    np.testing.assert_array_equal(adaptarm.simulate(s, progress=seen.append).q, adaptarm.simulate(s).q)
    assert seen[-1] == 1.0


def test_a_progress_callback_may_run_a_batch_while_a_mujoco_batch_steps(cases):
    # the MuJoCo runs step on the pool's threads and take the interpreter's lock every step; a
    # callback (run with the lock held) that starts another batch must not wait on those threads
    # while holding it (the inner batch copies its scenarios with the lock released)
    s = _mujoco(cases["kco89"]).with_values({"duration": 2.0})
    inner = cases["kco89"].with_values({"duration": 0.05, "output.metrics_after": 0.0})
    made: list[adaptarm.Run] = []

    def progress(done: int, total: int) -> None:
        if not made:
            made.extend(adaptarm.simulate_batch([inner, inner]))

    # a deadlock ends the test process with every thread's traceback instead of hanging the suite
    faulthandler.dump_traceback_later(120, exit=True)
    try:
        runs = adaptarm.simulate_batch(s.sweep("adaptation.gamma", [0.1, 0.2, 0.3, 0.4]), progress=progress)
    finally:
        faulthandler.cancel_dump_traceback_later()
    assert [r.status for r in runs] == ["completed"] * 4
    assert [r.status for r in made] == ["completed"] * 2


# ---------------------------------------------------------------------------------------------
# everything that takes a run takes a MuJoCo run


def test_compare_and_the_plots_work_on_mujoco_runs(cases, tmp_path):
    pytest.importorskip("matplotlib")
    from adaptarm import compare, plots, report

    runs = compare.run(_mujoco(cases["kco89"]), ["slotine_li", "passivity_based"])
    assert all(r.info["plant"] == "mujoco/rk4" and r.status == "completed" for r in runs.values())
    assert "slotine_li" in report.comparison_table(runs, {k: "" for k in runs})
    fig = plots.plot_run(runs["slotine_li"])
    assert fig.axes
    written = plots.run_figures(runs["slotine_li"], tmp_path)
    assert written and all(p.exists() for p in written)


# ---------------------------------------------------------------------------------------------
# errors


def test_a_failed_mujoco_step_stops_the_run_with_its_partial_run(cases, monkeypatch):
    step = MujocoArm.step

    def failing(self: MujocoArm, t0: float, t1: float, substeps: int | None = None) -> None:
        if t0 >= 0.5:
            raise MujocoError("MuJoCo flagged a huge value in the acceleration (test)")
        step(self, t0, t1, substeps)

    monkeypatch.setattr(MujocoArm, "step", failing)
    with pytest.raises(adaptarm.SimulationError, match="the plant failed at t = 0.5") as err:
        adaptarm.simulate(_mujoco(cases["kco89"]))
    assert err.value.kind == "plant_failed"
    assert "MujocoError" in str(err.value) and "test" in str(err.value)
    run = err.value.run
    assert run.status == "stopped" and run.t[-1] == pytest.approx(0.5)
    assert run.metrics is not None


def test_mujoco_flags_a_nan_and_the_step_raises(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    arm = MujocoArm.two_link("pt01", [3.5, 0.3, 0.45])
    arm.reset(np.zeros(2), np.zeros(2))
    arm.set_torque(np.array([1.0, np.nan]))
    with pytest.raises(MujocoError, match="acceleration"):
        arm.step(0.0, 1e-3)


def _mistakes(s: adaptarm.Scenario, changes: dict[str, Any]) -> dict[str, str]:
    with pytest.raises(adaptarm.ScenarioError) as err:
        s.with_values(changes)
    return {m.path: m.allowed for m in err.value.mistakes}


def test_what_mujoco_cannot_express_is_refused_by_validation(cases):
    kco = adaptarm.scenarios.load("kco89")  # continuous time
    m = _mistakes(kco, {"plant.engine": "mujoco"})
    assert "sampled" in m["sampling.mode"]
    m = _mistakes(cases["pt01"], {"plant.engine": "mujoco", "plant.coulomb": 0.1})
    assert "frictionloss" in m["plant.coulomb"]
    m = _mistakes(cases["pt01"], {"plant.engine": "mujoco", "sampling.integrator": "dop853"})
    assert "rk4" in m["sampling.integrator"]
    m = _mistakes(cases["pt01"], {"plant.mujoco_integrator": "euler"})
    assert "adaptarm" in m["plant.mujoco_integrator"]
    m = _mistakes(cases["pt01"], {"plant.engine": "bullet"})
    assert "\"mujoco\"" in m["plant.engine"]
    m = _mistakes(cases["pt01"], {"plant.engine": "mujoco", "plant.mujoco_integrator": "rk45"})
    assert "\"euler\"" in m["plant.mujoco_integrator"]
    # the default integrator is MuJoCo's RK4, written out
    assert _mujoco(cases["pt01"]).get("plant.mujoco_integrator") == "rk4"
    assert "plant.engine" in adaptarm.kinds.registry()


def test_scenario_with_plant_makes_a_continuous_case_sampled():
    s, notes = mujoco_plant.scenario_with_plant(adaptarm.scenarios.load("kco89"))
    assert s.get("plant.engine") == "mujoco" and s.get("sampling.mode") == "sampled"
    assert len(notes) == 1 and "zero-order hold" in notes[0]
    back, notes = mujoco_plant.scenario_with_plant(s, "adaptarm")
    assert back.get("plant.engine") == "adaptarm" and back.get("plant.mujoco_integrator") is None and not notes


# ---------------------------------------------------------------------------------------------
# the command line and the example


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "adaptarm", *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def test_adaptarm_run_with_plant_mujoco(tmp_path):
    r = _cli("run", str(REPO / "scenarios" / "kco89.toml"), "--plant", "mujoco", "--out", str(tmp_path), "--no-plots", "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "plant: MuJoCo" in r.stdout and "zero-order hold" in r.stdout
    run = adaptarm.load_run(tmp_path / "kco89.npz")
    assert run.info["plant"] == "mujoco/rk4"
    assert "engine = \"mujoco\"" in (run.scenario_toml or "")


def test_adaptarm_run_with_plant_mujoco_refuses_coulomb_friction(tmp_path):
    r = _cli("run", str(REPO / "scenarios" / "pt01.toml"), "--plant", "mujoco", "--set", "plant.coulomb=0.1", "--out", str(tmp_path), "--no-plots", "-q", cwd=tmp_path)
    assert r.returncode == 2
    assert "plant.coulomb" in r.stderr and "frictionloss" in r.stderr


@pytest.mark.parametrize("paper", ["kelly1989", "pagilla2001"])
def test_reproduce_with_plant_mujoco(paper, tmp_path):
    r = _cli("reproduce", paper, "--plant", "mujoco", "--out", str(tmp_path), "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Plant: MuJoCo" in r.stdout
    text = (tmp_path / "report.md").read_text()
    assert "Plant: MuJoCo" in text
    assert 'engine = "mujoco"' in (tmp_path / ("scenario.toml" if paper == "kelly1989" else "pt01.toml")).read_text()


def test_the_module_examples_and_the_readme_example_run():
    import doctest

    result = doctest.testmod(mujoco_plant, extraglobs={"np": np, "adaptarm": adaptarm}, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0
    readme = (REPO / "README.md").read_text()
    code = readme.split("### MuJoCo as the plant", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict[str, Any] = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert np.abs(scope["theirs"].q - scope["ours"].q).max() < 1e-6
    assert scope["theirs"].info["plant"] == "mujoco/rk4" and scope["arm"].model.nv == 2


def test_the_mujoco_loop_example_runs_and_reproduces_the_engines_mujoco_run():
    example = REPO / "examples" / "mujoco_loop.py"
    ns = runpy.run_path(str(example))
    out = ns["main"](["--duration", "1.0", "--check"])
    assert out["max_error_after_0.5s"] < 0.05
    # the loop is what the engine does with plant.engine = "mujoco", operation for operation
    assert out["difference_from_the_engine"] == 0.0


def test_the_mujoco_loop_example_as_a_script():
    r = subprocess.run([sys.executable, str(REPO / "examples" / "mujoco_loop.py"), "--duration", "0.5"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "tracking error" in r.stdout
