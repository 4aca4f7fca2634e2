"""Several arms carrying one object from Python (Zribi & Ahmad 1991): `adaptarm.simulate` of a
cooperative scenario (file or dict with ``[[arms]]``), its named arrays, its validation errors,
`adaptarm run` on the file, and the reproduction's Lyapunov balance on a short run."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import adaptarm

from adaptarm.reproduce import zribi1991


def test_a_cooperative_dict_runs_with_named_arrays() -> None:
    run = adaptarm.simulate(zribi1991.scenario(duration=0.3, output__decimation=1))
    n = run.t.size
    assert run.q.shape == (n, 6) and run.tau.shape == (n, 6)
    assert run.joint_names[:2] == ["arm1/joint1", "arm1/joint2"] and run.joint_names[-1] == "arm2/joint3"
    assert run.theta_hat.shape == (n, 64) and run.parameter_names[-1] == "object/I_zz"
    for name, width in [("object_pose", 3), ("object_pose_ref", 3), ("object_twist", 3), ("grasp_residual", 2), ("energy", 1)]:
        assert run[name].shape == (n, width), name
    for name in ("contact_wrench", "internal_wrench"):
        assert run[name].shape == (n, 2, 3), name
    assert run["grasp_residual"].max() < 1e-9
    # the bar starts where it should and tracks its reference
    assert np.allclose(run["object_pose"][0], [0.6, 0.45, 0.0], atol=1e-12)
    assert np.abs(run["object_pose"] - run["object_pose_ref"]).max() < 5e-3


def test_the_lyapunov_balance_of_the_reproduction_holds_on_a_short_run() -> None:
    s = zribi1991.scenario(duration=2.0, output__decimation=1)
    run = adaptarm.simulate(s)
    v = zribi1991.lyapunov(run, s)
    d = run["dissipation"][:, 0]
    assert np.abs(v + d - v[0]).max() < 1e-7 * v[0]
    assert np.diff(v).max() <= 0.0
    # a wrong true parameter breaks the balance (the check can fail)
    wrong = zribi1991.scenario(duration=2.0, output__decimation=1)
    wrong["arms"][0]["masses"] = [2.2, 1.5, 0.5]
    assert np.abs(zribi1991.lyapunov(run, wrong) + d - zribi1991.lyapunov(run, wrong)[0]).max() > 1e-4 * v[0]


def test_cooperative_mistakes_are_reported_together() -> None:
    s = zribi1991.scenario(duration=1.0)
    s["arms"][0]["kd"] = [1.0, 2.0]
    s["controller"]["reference"] = "nope"
    with pytest.raises(adaptarm.ScenarioError) as e:
        adaptarm.simulate(s)
    paths = [m.path for m in e.value.mistakes]
    assert "arms[0].kd" in paths and "controller.reference" in paths


def test_adaptarm_run_takes_a_cooperative_file(tmp_path) -> None:
    text = zribi1991.SCENARIO_FILE.read_text().replace("duration = 20.0", "duration = 0.2")
    f = tmp_path / "coop.toml"
    f.write_text(text)
    out = subprocess.run([sys.executable, "-m", "adaptarm", "run", str(f), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "arms" in out.stdout and "grasp residual" in out.stdout
    back = adaptarm.load_run(tmp_path / "o" / "coop.npz")
    assert back["contact_wrench"].shape[1:] == (2, 3)


def test_two_pandas_lift_and_turn_a_box() -> None:
    """Beyond the paper: the same controller in 3-D with redundant arms (9 joints each, null-space
    pull to the posture), a lift of 0.1 m and a turn of 0.3 rad about z in 2 s, estimates 20 % off."""
    from conftest import robots_dir
    from test_cooperative_pinocchio import two_pandas_scenario

    s = two_pandas_scenario(str(robots_dir() / "panda_description/urdf/panda.urdf"))
    start = [0.45, 0.0, 0.4, 0.0, 0.0, 0.0]
    s["duration"] = 3.0
    s["object"]["trajectory"] = {"kind": "waypoints", "start": start, "start_time": 0.3, "times": [2.3], "poses": [[0.45, 0.0, 0.5, 0.0, 0.0, 0.3]]}
    s["object"].update({"lambda": 15.0, "kd": [150.0, 150.0, 150.0, 15.0, 15.0, 15.0], "estimate_scale": 1.2, "gamma": 0.2})
    for arm in s["arms"]:
        arm.update({"kd": 30.0, "estimate_scale": 1.2, "gamma": 0.2, "null_space_gain": 2.0})
    s["controller"] = {"kind": "za91", "reference": "consistent"}
    s["load"] = {"squeeze": 10.0, "moment_scale": 0.15}
    # stiff gains on light wrist joints: RK4 at 1 ms leaves a grasp residual of 1e-7 in the first
    # 50 ms (the start transient); 4 sub-steps keep it below 1e-9
    s["sampling"] = {"period": 0.001, "substeps": 4}
    run = adaptarm.simulate(s)
    e = run["object_pose_error"]
    late = run.t >= 2.5
    print(f"two Pandas: pose error after 2.5 s {np.abs(e[late, :3]).max():.2e} m, {np.abs(e[late, 3:]).max():.2e} rad; largest {np.abs(e[:, :3]).max():.2e} m; residual {run['grasp_residual'].max():.1e}")
    assert run["grasp_residual"].max() < 1e-9
    assert np.abs(e[:, :3]).max() < 5e-3 and np.abs(e[late, :3]).max() < 1e-3 and np.abs(e[late, 3:]).max() < 2e-3
    # the box went up and turned
    pose = run["object_pose"]
    assert pose[-1, 2] > 0.49 and 2 * np.arctan2(pose[-1, 6], pose[-1, 3]) > 0.28


def test_adaptarm_reproduce_zribi1991_holds_the_papers_facts(tmp_path, capsys) -> None:
    from adaptarm.cli import main

    out = tmp_path / "za91"
    assert main(["reproduce", "zribi1991", "--out", str(out), "-q"]) == 0
    text = capsys.readouterr().out
    assert "the paper's facts hold" in text and "FAIL" not in text
    # the two-Panda case is part of the reproduction and of its exit status
    assert "two Pandas: the grasps hold" in text and "| two_pandas (spatial, 18 joints) |" in text
    for name in ("report.md", "table.md", "certificate.txt", "zribi1991_consistent.npz", "zribi1991_sigma_disturbed.npz", "zribi1991_two_pandas.npz", "scenario_two_pandas.toml"):
        assert (out / name).is_file(), name
    # only adaptarm's own closed-chain plant: MuJoCo's welds are not rigid grasps
    assert main(["reproduce", "zribi1991", "--plant", "mujoco", "--out", str(tmp_path / "m"), "-q"]) == 2
    assert "--plant mujoco is not available for zribi1991; allowed: adaptarm" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


# ---------------------------------------------------------------------------------------------
# beyond the paper: two Pandas carrying a box (python/adaptarm/data/two_panda_box.toml)


@pytest.fixture(scope="module")
def two_pandas() -> tuple[adaptarm.Run, dict]:
    """The reproduction's two-Panda run (3.5 s at 1 kHz, about 1 s of computing)."""
    runs, cases = zribi1991.run_all(cases=["two_pandas"])
    return runs["two_pandas"], cases["two_pandas"]


def test_the_shipped_two_panda_scenario_validates_and_a_short_run_tracks() -> None:
    # the file as shipped (its URDF found beside it) validates and builds its plant
    plant = adaptarm._core.cooperative_plant(str(zribi1991.TWO_PANDA_FILE))
    assert plant.space == "spatial" and plant.dof == 18
    # its URDF is example-robot-data's, unchanged
    from conftest import robots_dir

    assert (zribi1991.TWO_PANDA_FILE.parent / "panda.urdf").read_bytes() == (robots_dir() / "panda_description/urdf/panda.urdf").read_bytes()
    s = zribi1991.two_panda_scenario(duration=0.4, output__decimation=1)
    run = adaptarm.simulate(s)
    n = run.t.size
    assert n == 401 and run.q.shape == (n, 18) and run.joint_names[0] == "panda1/panda_joint1" and run.joint_names[-1] == "panda2/panda_finger_joint2"
    assert run["object_pose"].shape == (n, 7) and run["object_pose_error"].shape == (n, 6)
    assert np.allclose(run["object_pose"][0], [0.45, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert run["grasp_residual"].max() < 1e-9
    # the start transient of 20 %-off estimates stays below 5 mm and 2 mrad and is decaying
    e = run["object_pose_error"]
    assert np.abs(e[:, :3]).max() < 5e-3 and np.abs(e[:, 3:]).max() < 2e-3
    norm = np.linalg.norm(e[:, :3], axis=1)
    assert np.argmax(norm) < n - 50 and norm[-1] < 0.9 * norm.max()
    # the box has started to rise with its reference (the lift begins at 0.3 s)
    assert run["object_pose_ref"][-1, 2] > 0.4 and abs(run["object_pose"][-1, 2] - run["object_pose_ref"][-1, 2]) < 5e-3


def test_adaptarm_run_takes_the_two_panda_file(tmp_path) -> None:
    text = zribi1991.TWO_PANDA_FILE.read_text().replace("duration = 3.5", "duration = 0.1")
    (tmp_path / "two_panda_box.toml").write_text(text)
    (tmp_path / "panda.urdf").write_bytes((zribi1991.TWO_PANDA_FILE.parent / "panda.urdf").read_bytes())
    out = subprocess.run([sys.executable, "-m", "adaptarm", "run", str(tmp_path / "two_panda_box.toml"), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "18 joints of 2 arms" in out.stdout
    assert adaptarm.load_run(tmp_path / "o" / "two_panda_box.npz").q.shape[1] == 18


def test_the_two_panda_checks_hold_and_can_fail(two_pandas) -> None:
    run, s = two_pandas
    checks = zribi1991.two_panda_checks(run, s)
    for line, ok in checks:
        print(ok, line)
    assert len(checks) == 4 and all(ok for _, ok in checks)
    assert run["grasp_residual"].max() <= 1e-9
    # a goal the box did not reach fails the goal check (and only it)
    wrong = zribi1991.two_panda_scenario()
    wrong["object"]["trajectory"]["poses"] = [[0.45, 0.0, 0.52, 0.0, 0.0, 0.3]]
    oks = [ok for _, ok in zribi1991.two_panda_checks(run, wrong)]
    assert oks == [True, False, True, True]
    # another squeeze setting than the run's fails the internal-wrench check
    wrong = zribi1991.two_panda_scenario(load__squeeze=9.0)
    assert [ok for _, ok in zribi1991.two_panda_checks(run, wrong)][3] is False
    # a run too short for the checks fails them instead of raising
    short = adaptarm.simulate(zribi1991.two_panda_scenario(duration=0.05))
    assert [ok for _, ok in zribi1991.two_panda_checks(short, s)] == [False]


def test_the_two_panda_case_has_its_row_and_figures(two_pandas, tmp_path) -> None:
    run, s = two_pandas
    row = zribi1991.two_panda_row("two_pandas", run)
    assert row.startswith("| two_pandas (spatial, 18 joints) | 3.5 |")
    pytest.importorskip("matplotlib")
    paths = zribi1991.two_panda_figures(run, s, tmp_path)
    assert [p.name for p in paths] == ["two_pandas_pose.png", "two_pandas_errors.png", "two_pandas_torques.png", "two_pandas_wrenches.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_the_wrench_helpers_take_either_layout() -> None:
    flat = np.arange(24.0).reshape(2, 12)
    assert np.array_equal(zribi1991._per_arm(flat, 2), zribi1991._per_arm(flat.reshape(2, 2, 6), 2))
    assert zribi1991._per_arm(flat, 2)[1, 1, 0] == 18.0
    # rotation vectors of quaternions: a turn of 0.3 rad about z, and its sign-flipped quaternion
    q = np.array([[np.cos(0.15), 0.0, 0.0, np.sin(0.15)], [-np.cos(0.15), 0.0, 0.0, -np.sin(0.15)], [1.0, 0.0, 0.0, 0.0]])
    assert np.allclose(zribi1991._rotation_vectors(q), [[0.0, 0.0, 0.3], [0.0, 0.0, 0.3], [0.0, 0.0, 0.0]], atol=1e-15)
