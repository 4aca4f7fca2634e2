"""The simulation commands: `adaptarm reproduce kelly1989`, `adaptarm run FILE`, `adaptarm compare`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import adaptarm
from adaptarm.cli import CONTROLLERS, derive_controller, main

REPO = Path(__file__).resolve().parent.parent
KCO89_FILE = REPO / "scenarios" / "kco89.toml"
FIGURES = [
    "fig5_desired_trajectory.png",
    "fig6_position_errors.png",
    "fig7_velocity_errors.png",
    "fig8_torques.png",
    "fig9_parameter_estimates.png",
]


def assert_png(path: Path) -> None:
    """A PNG with something drawn on it."""
    import matplotlib.image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = matplotlib.image.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 400
    assert img[..., :3].std() > 0.05, f"{path} looks blank"


def test_reproduce_kelly1989(tmp_path, capsys):
    out = tmp_path / "k"
    assert main(["reproduce", "kelly1989", "--out", str(out), "--quiet"]) == 0
    stdout = capsys.readouterr().out
    assert "the paper's facts and the certificate hold" in stdout
    assert "| q1_absolute |" in stdout and "did NOT hold" not in stdout
    for name in FIGURES + ["certificate.png"]:
        assert_png(out / name)
    assert "held" in (out / "certificate.txt").read_text()
    assert "RMS error" in (out / "metrics.md").read_text()
    report = (out / "report.md").read_text()
    assert report.count("* ok") == 4 and "FAIL" not in report
    assert (out / "scenario.toml").read_text() == KCO89_FILE.read_text()
    saved = adaptarm.load_run(out / "kelly1989.npz")
    fresh = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
    assert saved.q.tobytes() == fresh.q.tobytes()
    assert json.loads((out / "metrics.json").read_text()) == fresh.metrics


def test_reproduce_from_the_installed_package_in_an_empty_directory(tmp_path):
    """The scenario file ships with the package: no repository needed next to it."""
    out = subprocess.run(
        [sys.executable, "-m", "adaptarm", "reproduce", "kelly1989"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "out" / "kelly1989" / "fig9_parameter_estimates.png").is_file()


def test_run_a_scenario_file(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", str(KCO89_FILE), "--out", str(out), "--set", "controller.lambda=20", "-q"]) == 0
    stdout = capsys.readouterr().out
    assert "run 'kco89': completed" in stdout and "H1" in stdout
    run = adaptarm.load_run(out / "kco89.npz")
    assert adaptarm.Scenario.from_toml(run.scenario_toml).get("controller.lambda") == 20.0
    for name in ("positions", "position_errors", "velocity_errors", "torques", "parameter_estimates", "certificate"):
        assert_png(out / f"kco89_{name}.png")


def test_run_saves_where_the_scenario_says(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(KCO89_FILE), "--no-plots", "-q"]) == 0  # output.file = "out/kco89.npz"
    assert (tmp_path / "out" / "kco89.npz").is_file()
    assert not list((tmp_path / "out").glob("*.png"))


def test_run_that_diverges_saves_the_partial_run_and_exits_1(tmp_path, capsys):
    assert main(["run", str(KCO89_FILE), "--out", str(tmp_path), "--set", "adaptation.gamma=1000", "--no-plots", "-q"]) == 1
    assert "STOPPED EARLY" in capsys.readouterr().out
    run = adaptarm.load_run(tmp_path / "kco89.npz")
    assert run.status == "stopped" and run.stop_reason == "diverged" and len(run) > 10


def test_run_a_bad_scenario_exits_2_with_every_mistake(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(KCO89_FILE.read_text().replace("lambda = 30.0", "lambda = -30.0").replace("gamma = 0.2", "gamma = 'x'"))
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "controller.lambda" in err and "adaptation.gamma" in err and "2 mistakes" in err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2


def test_compare_controllers_on_the_kco89_case(tmp_path, capsys):
    kinds = ["slotine_li", "kco89", "computed_torque", "pd_gravity"]
    out = tmp_path / "c"
    rc = main(["compare", str(KCO89_FILE), "--controllers", ",".join(kinds), "--out", str(out), "--set", "slotine_li:controller.kd=[2.0, 1.0]", "-q"])
    assert rc == 0
    stdout = capsys.readouterr().out
    for k in kinds:
        assert f"| {k} | completed |" in stdout
    assert "kd=[2.0, 1.0]" in stdout
    for name in ("position_errors", "velocity_errors", "torques", "error_norm"):
        assert_png(out / f"compare_{name}.png")
    runs = {k: adaptarm.load_run(out / f"{k}.npz") for k in kinds}
    assert adaptarm.Scenario.from_toml(runs["slotine_li"].scenario_toml).get("controller.kd") == [2.0, 1.0]
    assert runs["pd_gravity"].info["adaptation"] == "none"
    # the same case: one trajectory for all
    for r in runs.values():
        np.testing.assert_array_equal(r.q_ref, runs["kco89"].q_ref)
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == set(kinds)
    assert "| controller |" in (out / "compare.md").read_text()


def test_compare_rejects_unknown_controllers(tmp_path, capsys):
    assert main(["compare", str(KCO89_FILE), "--controllers", "slotine_li,lqr", "--out", str(tmp_path)]) == 2
    assert "lqr" in capsys.readouterr().err


@pytest.mark.parametrize("kind", CONTROLLERS)
def test_derived_gains_make_valid_scenarios_that_track(kind):
    s = adaptarm.scenarios.load("kco89")
    h = np.diag(s.model().mass_matrix([0.0, 1.745]))
    ctrl = derive_controller(kind, s.get("controller"), h)
    assert ctrl["kind"] == kind
    changes = {"controller": ctrl}
    if kind not in ("slotine_li", "sadegh_horowitz", "kco89"):
        changes.update({"adaptation": {"kind": "none"}, "initial.theta_hat": None})
    run = adaptarm.simulate(s.with_values(changes))
    assert max(run.metrics["peak_error_after"]) < 0.05, (kind, ctrl)


def test_ctrl_c_during_adaptarm_run_saves_the_partial_run(tmp_path):
    import signal

    # the KCO89 case for 20,000 s (several seconds of work), every 1000th row logged
    text = adaptarm.scenarios.load("kco89").with_values({"duration": 20000.0, "output.monitors": False, "output.decimation": 1000}).to_toml()
    (tmp_path / "long.toml").write_text(text)
    proc = subprocess.Popen(
        [sys.executable, "-m", "adaptarm", "run", str(tmp_path / "long.toml"), "--out", str(tmp_path / "out"), "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # the first progress line (after a second of running) says the run is under way
    assert proc.stderr is not None
    seen = []
    while not seen or "of the run done" not in seen[-1]:
        seen.append(proc.stderr.readline())
        assert seen[-1] and len(seen) < 50, seen
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted at t =" in err
    run = adaptarm.load_run(tmp_path / "out" / "kco89.npz")
    assert run.status == "stopped" and 0 < run.t.size < 20001
