"""What a new user meets in the first hour (issue "The first hour of a new user"): certificates
that say what a sampled controller is and is not promised, a settling band relative to the motion,
defaults that adapt instead of contradicting, one number for every per-joint field, scenario files
that state every default, the URDF's effort limits as saturation, and advice before a run."""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm


def test_a_sampled_run_is_told_what_the_theory_promises_instead_of_failing() -> None:
    s = adaptarm.scenarios.load("kco89").with_values({"sampling.mode": "sampled"})
    c = adaptarm.simulate(s).certificate
    assert "did NOT hold" not in c["text"]
    assert not c["h1_passive"]["applicable"]
    assert any("sampled controller (T = 1 ms" in gap for gap in c["assumptions_not_met"])
    assert "Not promised for this run" in c["text"]
    # the continuous run is promised its inequalities and they hold
    c = adaptarm.simulate(adaptarm.scenarios.load("kco89")).certificate
    assert c["assumptions_not_met"] == [] and c["h1_passive"]["applicable"] and c["h1_passive"]["held"]


def test_the_settling_band_is_relative_to_the_motion_by_default_and_settable() -> None:
    s = adaptarm.scenarios.load("kco89").with_values({"output.settling_band": None})
    run = adaptarm.simulate(s)
    m = run.metrics
    # joint 1 moves 1 rad: the band is 2 % of it
    assert m["motion_size"] == pytest.approx(1.0, abs=1e-12)
    assert m["settling_band"] == pytest.approx(0.02)
    assert m["options"]["band"] == {"relative": 0.02}
    e = np.abs(run.q - run.q_ref)
    for i, ts in enumerate(m["settling_time"]):
        after = run.t >= ts
        assert np.all(e[after, i] <= 0.02)
    tight = adaptarm.simulate(s.with_values({"output.settling_fraction": 1e-4})).metrics
    assert tight["settling_band"] == pytest.approx(1e-4) and tight["settling_time"][0] >= m["settling_time"][0]
    given = adaptarm.simulate(s.with_values({"output.settling_band": 5e-3})).metrics
    assert given["settling_band"] == 5e-3 and given["options"]["band"] == {"absolute": 5e-3}
    with pytest.raises(adaptarm.ScenarioError) as e_:
        s.with_values({"output.settling_band": 1e-3, "output.settling_fraction": 0.1})
    assert e_.value.mistakes[0].path == "output.settling_fraction"


def test_a_default_adapts_to_a_short_run() -> None:
    d = adaptarm.scenarios.load("kco89").to_dict()
    d["duration"] = 0.05
    del d["output"]["metrics_after"]
    s = adaptarm.Scenario.from_dict(d)
    assert s.get("output.metrics_after") == pytest.approx(0.0125)
    # a value the user gives is still checked
    with pytest.raises(adaptarm.ScenarioError):
        s.with_values({"output.metrics_after": 0.5})


def test_every_per_joint_field_takes_one_number() -> None:
    base = adaptarm.scenarios.load("kco89")
    s = base.with_values(
        {
            "trajectory": {"kind": "quintic", "start": 0.1, "goal": 0.5, "t1": 0.5},
            "initial.q": 0.1,
            "initial.qd": 0.0,
            "initial.theta_hat": 0.01,
        }
    )
    run = adaptarm.simulate(s)
    assert np.allclose(run.q_ref[0], [0.1, 0.1]) and np.allclose(run.q_ref[-1], [0.5, 0.5])
    assert np.allclose(run.q[0], [0.1, 0.1]) and np.allclose(run.theta_hat[0], [0.01] * 4)
    # the sinusoid's offset defaults to 0
    s = base.with_values({"trajectory": {"kind": "sinusoid", "amplitude": 0.1, "frequency": 1.0}})
    assert np.allclose(s.trajectory()(0.0)[0], [0.0, 0.0])
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"trajectory": {"kind": "quintic", "start": [0.0, 1.0, 2.0], "goal": 1.0, "t1": 1.0}})
    assert e.value.mistakes[0].path == "trajectory.start"


def test_to_toml_writes_every_default_and_a_new_kind_drops_the_old_ones() -> None:
    s = adaptarm.scenarios.load("kco89").with_values({"trajectory": {"kind": "sinusoid", "amplitude": 0.1, "frequency": 1.0}})
    text = s.to_toml()
    assert "substeps = 1" in text and "phase = 0.0" in text and "offset = 0.0" in text and 'filter_start = "zero_output"' in text
    back = adaptarm.Scenario.from_toml(text)
    assert back == s
    # changing the integrator alone works although substeps was written out
    dop = s.with_values({"sampling.integrator": "dop853"})
    assert dop.get("sampling.substeps") is None and dop.get("sampling.rtol") == 1e-10
    # a value the user sets for a field the new kind does not use is still a mistake
    with pytest.raises(adaptarm.ScenarioError):
        s.with_values({"sampling.integrator": "dop853", "sampling.substeps": 4})


def test_the_urdf_effort_limits_saturate_the_torque(robot_files: dict) -> None:
    from sim_cases import panda_scenario

    d = panda_scenario(robot_files["panda"], "slotine_li", duration=0.2, actuator={"saturation": "urdf"}, output={"metrics_after": 0.1})
    s = adaptarm.Scenario.from_dict(d)
    limits = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    run = adaptarm.simulate(s)
    assert np.all(np.abs(run.tau) <= np.array(limits) + 1e-12)
    assert s.get("actuator.saturation") == "urdf"
    # a closed-form arm has no URDF limits
    with pytest.raises(adaptarm.ScenarioError) as e:
        adaptarm.scenarios.load("kco89").with_values({"actuator.saturation": "urdf"})
    assert e.value.mistakes[0].path == "actuator.saturation" and "no URDF" in e.value.mistakes[0].allowed
    with pytest.raises(adaptarm.ScenarioError):
        adaptarm.scenarios.load("kco89").with_values({"actuator.saturation": "effort"})


def test_advice_before_the_run(robot_files: dict, tmp_path) -> None:
    import os
    import subprocess
    import sys

    assert adaptarm.scenarios.load("kco89").warnings() == []
    xarm = robot_files["panda"].parents[2] / "xarm_description" / "urdf" / "xarm7.urdf"
    s = adaptarm.Scenario.from_dict(
        {
            "duration": 0.05,
            "robot": {"kind": "urdf", "urdf": str(xarm)},
            "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": 1.0},
            "trajectory": {"kind": "sinusoid", "amplitude": 0.2, "frequency": 0.5},
            "sampling": {"mode": "sampled", "period": 0.001},
        }
    )
    w = s.warnings()
    kd = [a for a in w if a.path == "controller.kd"]
    assert kd and "joint7" in kd[0].message and "kd[6] <=" in kd[0].fix, w
    assert str(kd[0]).startswith("controller.kd: ")
    # the command line prints the advice before running
    f = tmp_path / "xarm.toml"
    f.write_text(s.to_toml())
    r = subprocess.run([sys.executable, "-m", "adaptarm.cli", "run", str(f), "--out", str(tmp_path / "o"), "--no-plots"], capture_output=True, text=True, env={**os.environ})
    assert "warning: controller.kd" in r.stderr, r.stderr


def test_a_long_run_is_refused_or_streamed_never_fatal(tmp_path) -> None:
    import subprocess
    import sys

    s = adaptarm.scenarios.load("kco89")
    with pytest.raises(adaptarm.ScenarioError) as e:
        adaptarm.simulate(s.with_values({"duration": 1e6}))
    m = e.value.mistakes[0]
    assert m.path == "output.decimation" and "GB of memory available" in m.allowed
    f = tmp_path / "soak.npz"
    streamed = s.with_values({"duration": 10.0, "output.stream": True, "output.file": str(f), "output.keep_rows": 200})
    run = adaptarm.simulate(streamed)
    assert run.info["streamed"]["rows"] == 10001 and len(run.t) <= 202
    back = adaptarm.load_run(f)
    whole = adaptarm.simulate(s.with_values({"duration": 10.0}))
    # the streamed run is the engine's; the run in memory takes the lane code, whose sin/cos are
    # not the libm's (the same run to 1e-12)
    assert back.q.shape == whole.q.shape
    np.testing.assert_allclose(back.q, whole.q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(back.theta_hat, whole.theta_hat, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.load(f)["tau"], whole.tau, rtol=1e-12, atol=1e-12)
    with pytest.raises(adaptarm.ScenarioError):
        s.with_values({"output.stream": True, "output.file": None})
    # the command line keeps the streamed file as the engine wrote it
    g = tmp_path / "cli.npz"
    case = tmp_path / "case.toml"
    case.write_text(streamed.with_values({"output.file": str(g)}).to_toml())
    r = subprocess.run([sys.executable, "-m", "adaptarm.cli", "run", str(case), "--no-plots"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert adaptarm.load_run(g).t.size == 10001
