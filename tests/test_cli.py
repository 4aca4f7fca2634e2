"""The command line: `adaptarm info` on the built-in arm, a URDF file and the papers' arms."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest

from adaptarm.cli import main
from urdf_text import Joint, Link, urdf


def test_info_default_arm(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "dof: 4" in out
    assert "column_yaw, shoulder_pitch, forearm_slide, wrist_roll" in out
    assert "parameters: 40 standard," in out
    assert "all identities hold" in out


def test_info_json_on_a_urdf_file(robot_files, capsys):
    assert main(["info", str(robot_files["ur5"]), "--json", "--samples", "5"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["dof"] == 6
    assert report["num_parameters"] == 60
    assert 0 < report["base_parameter_count"] < 60
    assert report["passed"] is True
    assert {c["identity"].split()[1] for c in report["checks"]} >= {"|H", "|x^T"}
    for check in report["checks"]:
        assert check["max_residual"] <= check["tolerance"] * max(1.0, check["scale"])


@pytest.mark.parametrize(("builtin", "params", "base"), [("kco89", 4, 4), ("pt01", 3, 3)])
def test_info_papers_arms(builtin, params, base, capsys):
    assert main(["info", "--builtin", builtin, "-v"]) == 0
    out = capsys.readouterr().out
    assert f"parameters: {params} standard, {base} base" in out
    assert "base[0] = " in out


def test_info_bad_urdf_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text(urdf("bad", [Link("base", inertia=None), Link("a")], [Joint("j", "base", "a", axis=(0, 0, 0))]))
    assert main(["info", str(bad)]) == 2
    assert "joint 'j'" in capsys.readouterr().err


def test_console_script_and_module_entry_points():
    exe = shutil.which("adaptarm")
    commands = [[sys.executable, "-m", "adaptarm", "info", "--samples", "3"]]
    if exe is not None:
        commands.append([exe, "info", "--samples", "3"])
    for cmd in commands:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert "all identities hold" in out.stdout
