"""Every link and joint of a URDF is checked, moving or not: the UR5 with a NaN or negative mass or
a NaN inertia on its fixed root link `base_link`, or a NaN origin on a fixed joint, is refused with
a `ModelError` naming the link or joint, and `adaptarm info` on such a file exits 2 with that
error instead of saying that every identity holds."""

from __future__ import annotations

import pytest

import adaptarm
from adaptarm.cli import main

# base_link's <inertial> in ur5_robot.urdf, and the fixed joint that hangs `base` on it
BASE_MASS = '<mass value="4.0"/>'
BASE_INERTIA = 'ixx="0.00443333156"'
FIXED_ORIGIN = '<origin rpy="0 0 -3.14159265359" xyz="0 0 0"/>'

# mutation -> (what the ModelError names: attribute, value)
MUTATIONS = {
    "nan mass": ((BASE_MASS, '<mass value="nan"/>'), ("name", "base_link")),
    "negative mass": ((BASE_MASS, '<mass value="-4.0"/>'), ("link", "base_link")),
    "nan inertia": ((BASE_INERTIA, 'ixx="nan"'), ("name", "base_link")),
    "infinite inertia": ((BASE_INERTIA, 'ixx="inf"'), ("name", "base_link")),
    "nan origin on a fixed joint": ((FIXED_ORIGIN, '<origin rpy="0 0 -3.14159265359" xyz="0 nan 0"/>'), ("name", "base_link-base_fixed_joint")),
}


@pytest.fixture(scope="module")
def ur5_text(robot_files) -> str:
    text = robot_files["ur5"].read_text()
    for (old, _), _ in MUTATIONS.values():
        assert text.count(old) >= 1, old
    # the mass and inertia edited are base_link's: the first of the file
    assert text.index(BASE_MASS) < text.index('<link name="shoulder_link">')
    return text


@pytest.mark.parametrize("mutation", sorted(MUTATIONS))
def test_a_bad_number_off_the_moving_bodies_is_a_model_error(mutation, ur5_text, tmp_path):
    (old, new), (attribute, name) = MUTATIONS[mutation]
    bad = ur5_text.replace(old, new, 1)
    path = tmp_path / "ur5_bad.urdf"
    path.write_text(bad)
    for load in (lambda: adaptarm.Robot.from_urdf(path), lambda: adaptarm.Robot.from_urdf_string(bad)):
        with pytest.raises(adaptarm.ModelError) as info:
            load()
        assert getattr(info.value, attribute) == name
        assert f"'{name}'" in str(info.value)
    # and a scenario on it names the file and the error
    with pytest.raises(adaptarm.ScenarioError, match=name):
        adaptarm.Scenario.from_dict({"duration": 1.0, "robot": {"kind": "urdf", "urdf": str(path)}, "controller": {"kind": "pd_gravity", "kp": 1.0, "kd": 1.0}, "trajectory": {"kind": "sinusoid", "offset": 0.0, "amplitude": 0.1, "frequency": 0.5}})


@pytest.mark.parametrize("mutation", ["nan mass", "negative mass", "nan origin on a fixed joint"])
def test_info_on_such_a_file_exits_2_with_the_error(mutation, ur5_text, tmp_path, capsys):
    (old, new), (_, name) = MUTATIONS[mutation]
    path = tmp_path / "ur5_bad.urdf"
    path.write_text(ur5_text.replace(old, new, 1))
    assert main(["info", str(path), "--samples", "2"]) == 2
    captured = capsys.readouterr()
    assert f"'{name}'" in captured.err
    assert "all identities hold" not in captured.out


def test_the_unchanged_ur5_still_loads(ur5_text):
    assert adaptarm.Robot.from_urdf_string(ur5_text).dof == 6
