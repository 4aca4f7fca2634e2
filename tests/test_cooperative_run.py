"""A cooperative run is a first-class `adaptarm.Run`: its wrench arrays have the shape (N, arms, 3),
kept by save and load; `run.lyapunov` is the core's V (equal to the reproduction's numpy V);
`run.certificate` states the balance and names a broken assumption; `run.metrics` has the
cooperative metrics; `adaptarm run` prints them."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import adaptarm
from adaptarm import report
from adaptarm.reproduce import zribi1991

WRENCHES = ("contact_wrench", "internal_wrench", "wrench_desired", "internal_wrench_desired", "reference_mismatch")


@pytest.fixture(scope="module")
def short() -> tuple[adaptarm.Run, dict]:
    s = zribi1991.scenario(duration=1.0, output__decimation=1)
    return adaptarm.simulate(s), s


def test_the_wrench_arrays_are_n_by_arms_by_3_and_survive_save_and_load(short, tmp_path) -> None:
    run, _ = short
    n = run.t.size
    for name in WRENCHES:
        assert run[name].shape == (n, 2, 3), name
    assert run.info["array_shapes"]["contact_wrench"] == [2, 3]
    # arm 2's f_y is what the plant logged for it (row-major: arm after arm)
    assert run["contact_wrench"][5, 1, 1] == run.arrays()["contact_wrench"][5, 1, 1]
    path = tmp_path / "coop.npz"
    run.save(path)
    back = adaptarm.load_run(path)
    raw = np.load(path)
    for name in WRENCHES:
        assert raw[name].shape == (n, 2, 3), name
        assert back[name].shape == (n, 2, 3), name
        assert np.array_equal(back[name], run[name])
    assert back.metrics == run.metrics and back.certificate == run.certificate
    # saved again from the loaded run: the same file
    back.save(tmp_path / "again.npz")
    assert np.array_equal(np.load(tmp_path / "again.npz")["internal_wrench"], raw["internal_wrench"])


def test_the_core_lyapunov_is_the_reproductions_numpy_v(short) -> None:
    run, s = short
    v_numpy = zribi1991.lyapunov(run, s)
    assert run.lyapunov is not None and run.lyapunov.shape == v_numpy.shape
    assert np.abs(run.lyapunov - v_numpy).max() < 1e-10 * v_numpy[0]
    assert np.allclose(run.theta_true, zribi1991._true_parameters(s), rtol=1e-12, atol=1e-15)


def test_the_certificate_holds_on_za91_coop(short) -> None:
    run, _ = short
    c = run.certificate
    assert c is not None and c["assumptions_not_met"] == []
    for key in ("lyapunov_balance", "lyapunov_nonincreasing"):
        assert c[key]["applicable"] and c[key]["held"], c["text"]
    v, d = run.lyapunov, run["dissipation"][:, 0]
    assert -c["lyapunov_balance"]["worst_margin"] == pytest.approx(np.abs(v + d - v[0]).max(), rel=1e-6, abs=1e-12 * v[0])
    assert np.abs(v + d - v[0]).max() < 1e-6 * v[0]
    assert report.certificate_held(run)
    assert c["text"].startswith("Theory: Zribi & Ahmad 1991 Theorem 1")


def test_a_disturbed_runs_certificate_names_the_broken_assumption() -> None:
    s = zribi1991.scenario(duration=0.4, output__decimation=1, disturbance={"constant": 0.5})
    c = adaptarm.simulate(s).certificate
    assert c["assumptions_not_met"] == ["a torque disturbance"]
    assert not c["lyapunov_balance"]["applicable"] and not c["lyapunov_balance"]["held"]
    assert "Not promised for this run" in c["text"] and "a torque disturbance" in c["text"]


def test_the_joint_variant_reports_its_extra_term(short) -> None:
    s = zribi1991.scenario(duration=0.6, output__decimation=1, **{"controller.reference": "joint", "controller.clik_gain": 20.0})
    run = adaptarm.simulate(s)
    c = run.certificate
    x = zribi1991.extra_term_integral(run)
    assert c["extra_term_integral"] == pytest.approx(x[-1], rel=1e-9)
    assert c["lyapunov_balance"]["held"] and not c["lyapunov_nonincreasing"]["applicable"]
    assert "X(t)" in c["lyapunov_balance"]["statement"]


def test_the_cooperative_metrics(short) -> None:
    run, s = short
    m = run.metrics
    assert m["arms"] == ["arm1", "arm2"] and m["after"] == 0.5
    e = run["object_pose"] - run["object_pose_ref"]
    assert m["object_position_error_final"] == pytest.approx(np.hypot(e[-1, 0], e[-1, 1]), rel=1e-12)
    late = run.t >= 0.5
    assert m["object_orientation_error_max_after"] == pytest.approx(np.abs(e[late, 2]).max(), rel=1e-9, abs=1e-15)
    assert m["grasp_residual_max"] == run["grasp_residual"].max()
    assert m["arm_torque_peak"][0] == np.abs(run.tau[:, :3]).max()
    theta = zribi1991._true_parameters(s)
    last = run.theta_hat[-1]
    assert m["object_parameter_error_relative"] == pytest.approx(np.linalg.norm(last[60:] - theta[60:]) / np.linalg.norm(theta[60:]), rel=1e-9)
    assert len(m["estimate_norm_max"]) == 3 and m["energy_drift"] is None


def test_adaptarm_run_prints_the_metrics_and_the_certificate(tmp_path) -> None:
    text = zribi1991.SCENARIO_FILE.read_text().replace("duration = 20.0", "duration = 0.2")
    f = tmp_path / "coop.toml"
    f.write_text(text)
    out = subprocess.run([sys.executable, "-m", "adaptarm", "run", str(f), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "| position error (m) |" in out.stdout and "| arm1 |" in out.stdout
    assert "Balance: V(t) + int_0^t" in out.stdout and "held" in out.stdout
    back = adaptarm.load_run(tmp_path / "o" / "coop.npz")
    assert back["contact_wrench"].shape[1:] == (2, 3)
