"""The examples in examples/ run, with small sizes, and compute what they say: the controller in a
plain numpy loop (the engine's run to rounding), the gain sweep (its plot and its best run), the
scenario for a URDF arm written from scratch. The MuJoCo loop is run by tests/test_mujoco.py."""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import adaptarm

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"

# every example and the test that runs it (a new example without a test fails here)
RUN_BY = {
    "numpy_loop.py": "tests/test_examples.py::test_the_numpy_loop_tracks_and_is_the_engines_run",
    "gain_sweep.py": "tests/test_examples.py::test_the_gain_sweep_writes_its_plot_and_finds_the_best_run",
    "mujoco_loop.py": "tests/test_mujoco.py::test_the_mujoco_loop_example_runs_and_reproduces_the_engines_mujoco_run",
    "arm_from_scratch.toml": "tests/test_examples.py::test_the_arm_written_from_scratch_runs_and_adapts_to_its_payload",
    "arm_from_scratch.urdf": "tests/test_examples.py::test_the_arm_written_from_scratch_runs_and_adapts_to_its_payload",
}


def test_every_example_is_run_by_a_test() -> None:
    found = {p.name for p in EXAMPLES.iterdir() if p.is_file()}
    assert found == set(RUN_BY), f"examples without a test (or tests of removed examples): {found ^ set(RUN_BY)}"
    for target in RUN_BY.values():
        file, _, name = target.partition("::")
        assert f"def {name}(" in (REPO / file).read_text(), target


def test_the_numpy_loop_tracks_and_is_the_engines_run(robot_files: dict[str, Path]) -> None:
    ns = runpy.run_path(str(EXAMPLES / "numpy_loop.py"))
    out = ns["main"](["--urdf", str(robot_files["panda"]), "--duration", "1.5", "--check"])
    assert out["joints"] == 7 and out["parameters"] == 43  # fingers locked, the Panda's base parameters
    assert out["max_error_after"] < 0.03  # the Panda Slotine-Li case's bound (tests/sim_cases.py)
    assert out["max_error"] < 0.2
    assert out["parameter_error_start"] == pytest.approx(0.3, rel=1e-9)  # the model 30 % off
    assert out["parameter_error_end"] < out["parameter_error_start"]
    # the loop is the engine's sampled mode (zero-order hold, one RK4 step per period)
    assert out["difference_from_the_engine"] < 1e-9


def test_the_numpy_loop_as_a_script(robot_files: dict[str, Path]) -> None:
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / "numpy_loop.py"), "--urdf", str(robot_files["panda"]), "--fixed-joints", "panda_finger_joint1,panda_finger_joint2", "--duration", "0.3"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "tracking error after" in r.stdout and "43 base parameters" in r.stdout
    missing = subprocess.run([sys.executable, str(EXAMPLES / "numpy_loop.py"), "--urdf", "/no/such.urdf"], capture_output=True, text=True, timeout=300)
    assert missing.returncode != 0


def test_the_gain_sweep_writes_its_plot_and_finds_the_best_run(tmp_path: Path) -> None:
    pytest.importorskip("pandas")
    pytest.importorskip("matplotlib")
    ns = runpy.run_path(str(EXAMPLES / "gain_sweep.py"))
    folder = tmp_path / "sweep"
    out = ns["main"](["--points", "3", "--gammas", "0.05,0.8", "--duration", "1.0", "--out", str(tmp_path), "--folder", str(folder)])
    table = out["table"]
    assert out["runs"] == 6 == len(table) and out["completed"] == 6
    assert sorted(set(np.round(table["controller.lambda"], 9))) == pytest.approx([3.0, np.sqrt(300.0), 100.0])
    png = out["png"]
    assert png == tmp_path / "gain_sweep.png"
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    # the best is the smallest error of the table, and its gains run alone give it again
    assert out["best_error"] == table["rms_error_after"].min() < out["worst_error"]
    alone = adaptarm.simulate(adaptarm.scenarios.load("kco89").with_values({"duration": 1.0, "controller.lambda": out["best_lambda"], "adaptation.gamma": out["best_gamma"]}))
    assert max(alone.metrics["rms_error_after"]) == out["best_error"]
    assert (folder / "results.csv").exists() and (folder / "best.toml").exists()
    # kept: the same call again runs nothing new and gives the same table
    again = ns["main"](["--points", "3", "--gammas", "0.05,0.8", "--duration", "1.0", "--out", str(tmp_path), "--folder", str(folder)])
    assert again["best_error"] == out["best_error"]


def test_the_arm_written_from_scratch_runs_and_adapts_to_its_payload(tmp_path: Path) -> None:
    toml = EXAMPLES / "arm_from_scratch.toml"
    r = subprocess.run([sys.executable, "-m", "adaptarm", "run", str(toml), "--out", str(tmp_path), "--no-plots", "-q"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "arm_from_scratch.npz").exists()
    assert "warning" not in r.stderr
    s = adaptarm.load_scenario(toml)
    assert s.robot().dof == 3 and s.model().num_parameters == 15
    assert s.warnings() == []
    run = adaptarm.load_run(tmp_path / "arm_from_scratch.npz")
    t, e = run.t, np.abs(run.q - run.q_ref).max(axis=1)
    before, hit, settled = e[(t >= 1.0) & (t < 3.0)].max(), e[(t >= 3.0) & (t < 4.0)].max(), e[t >= 5.0].max()
    assert before < 0.03 and settled < 0.015
    assert hit > settled  # the payload knocks the arm off, the estimates bring it back
    theta_after = run.theta_hat[-1]
    assert np.isfinite(theta_after).all()
    assert run.metrics["parameter_error_relative"] < 0.3  # nearer the arm with its payload than the model's start
