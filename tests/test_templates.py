"""``adaptarm scenario --template URDF`` prints a commented starting file that runs as it is, for
the Panda, the UR5 and other arms of example-robot-data."""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import adaptarm
from adaptarm import templates
from adaptarm.cli import main

from conftest import robots_dir

ARMS = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
}


def urdf(name: str) -> Path:
    path = robots_dir() / ARMS[name]
    if not path.exists():
        pytest.skip(f"{ARMS[name]} is not in this example-robot-data")
    return path


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_the_printed_template_runs_as_it_is(name: str, tmp_path: Path) -> None:
    printed = subprocess.run([sys.executable, "-m", "adaptarm", "scenario", "--template", str(urdf(name))], capture_output=True, text=True, timeout=300)
    assert printed.returncode == 0, printed.stderr
    file = tmp_path / f"{name}.toml"
    file.write_text(printed.stdout)
    run = subprocess.run(
        [sys.executable, "-m", "adaptarm", "run", str(file), "--set", "duration=0.5", "--out", str(tmp_path / "out"), "--no-plots", "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr + run.stdout
    assert "warning" not in run.stderr
    assert "STOPPED EARLY" not in run.stdout
    saved = adaptarm.load_run(tmp_path / "out" / f"{urdf(name).stem}.npz")
    assert saved.t[-1] == pytest.approx(0.5)


def test_the_template_names_every_joint_and_its_limits() -> None:
    text = templates.scenario_template(urdf("panda"))
    joints = templates.urdf_joints(urdf("panda"))
    for n in adaptarm.Robot.from_urdf(urdf("panda")).joint_names:
        line = next(line for line in text.splitlines() if line.startswith(f"#   {n}:"))
        assert joints[n].limits_text() in line
    assert "[-3.072, -0.0698] rad" in text  # panda_joint4
    s = adaptarm.Scenario.from_toml(text)
    assert s.get("robot.fixed_joints") == ["panda_finger_joint1", "panda_finger_joint2"]  # the mimic pair
    assert s.robot().dof == 7 and s.model().num_parameters == 43
    assert tomllib.loads(text)["robot"]["urdf"] == str(urdf("panda").resolve())


@pytest.mark.parametrize("name", list(ARMS))
def test_the_motion_stays_inside_the_limits_and_the_gains_follow_the_inertias(name: str) -> None:
    s = adaptarm.Scenario.from_toml(templates.scenario_template(urdf(name)))
    joints = templates.urdf_joints(urdf(name))
    free = [n for n in s.robot().joint_names]
    t = np.linspace(0.0, s.duration, 2001)
    q, qd, _ = s.trajectory()(t)
    for i, n in enumerate(free):
        j = joints[n]
        if j.type != "continuous" and j.lower is not None and j.upper is not None:
            assert j.lower < q[:, i].min() and q[:, i].max() < j.upper, n
        if j.velocity:
            assert np.abs(qd[:, i]).max() <= 0.5 * j.velocity + 1e-12, n
    # K_D = 10 x the largest H_ii over the motion's middle and ends, to two digits
    arm = s.robot()
    off, amp = np.array(s.get("trajectory.offset")), np.array(s.get("trajectory.amplitude"))
    h = np.max([np.diag(arm.mass_matrix(x)) for x in (off, off - amp, off + amp)], axis=0)
    assert np.allclose(s.get("controller.kd"), 10.0 * h, rtol=0.05)
    assert s.warnings() == []


@pytest.mark.parametrize("name", list(ARMS))
def test_a_five_second_run_of_the_template_tracks_as_its_comment_says(name: str) -> None:
    text = templates.scenario_template(urdf(name))
    assert "5 s runs track to 0.03 rad" in text
    run = adaptarm.simulate(adaptarm.Scenario.from_toml(text))
    t, e = run.t, np.abs(run.q - run.q_ref)
    assert e[t >= 4.0].max() < 0.03
    assert run.metrics["parameter_error_relative"] < 0.3  # the estimates moved towards the arm's


def test_template_to_a_file_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "deep" / "ur5.toml"
    assert main(["scenario", "--template", str(urdf("ur5")), "--duration", "2", "--out", str(out)]) == 0
    s = adaptarm.load_scenario(out)
    assert s.duration == 2.0 and s.get("output.metrics_after") == 0.5
    assert out.read_text() == templates.scenario_template(urdf("ur5"), duration=2.0)
    capsys.readouterr()
    assert main(["scenario", "--template", str(tmp_path / "missing.urdf")]) == 2
    assert "missing.urdf" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        main(["scenario"])
    assert usage.value.code == 2


def test_the_template_of_the_demo_arm_controls_its_prismatic_joint() -> None:
    s = adaptarm.Scenario.from_toml(templates.scenario_template(adaptarm.robots.demo_urdf_path()))
    joints = templates.urdf_joints(adaptarm.robots.demo_urdf_path())
    assert joints["forearm_slide"].type == "prismatic"
    i = s.robot().joint_names.index("forearm_slide")
    j = joints["forearm_slide"]
    assert s.get("trajectory.amplitude")[i] == pytest.approx(templates.PRISMATIC_FRACTION * 0.5 * (j.upper - j.lower), rel=1e-3)
    assert math.isclose(s.get("trajectory.phase"), math.pi / 2, rel_tol=1e-3)
    run = adaptarm.simulate(s.with_values({"duration": 1.0}))
    assert run.t[-1] == pytest.approx(1.0) and np.abs(run.q - run.q_ref)[run.t >= 0.5].max() < 0.05
