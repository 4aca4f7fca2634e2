"""The controller stack from Python: `adaptarm.Controller` in a loop of one's own.

A plain numpy loop (RK4 on `Robot.forward_dynamics`) driving the controller reproduces the
engine's sampled run; the controller made directly equals the one made from a scenario; bad
input raises the documented errors; a saved state resumes bit for bit; the trajectory is callable
on its own; the registry of kinds is what validation accepts.
"""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm
from sim_cases import panda_scenario


def _rk4_plant(robot: adaptarm.Robot, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, t0: float, t1: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """The engine's RK4 over one held period, written in numpy in the engine's order of operations."""
    n = len(q)
    x = np.concatenate([q, qd])

    def f(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], robot.forward_dynamics(x[:n], x[n:], tau)])

    h = (t1 - t0) / substeps
    for _ in range(substeps):
        h2 = 0.5 * h
        k1 = f(x)
        k2 = f(x + h2 * k1)
        k3 = f(x + h2 * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return x[:n], x[n:]


def _numpy_loop(scenario: adaptarm.Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Runs the scenario's controller against its plant in a plain Python loop."""
    ctrl = adaptarm.Controller.from_scenario(scenario)
    plant = scenario.robot()
    period = scenario.get("sampling.period")
    substeps = scenario.get("sampling.substeps", 1)
    steps = int(round(scenario.duration / period))
    q_d, qd_d, _ = scenario.trajectory()(0.0)
    q, qd = np.array(scenario.get("initial.q", q_d)), np.array(scenario.get("initial.qd", qd_d))
    qs, taus, thetas = [], [], []
    for k in range(steps + 1):
        t = k * period
        tau = ctrl.step(t, q, qd if ctrl.needs_velocity else None)
        qs.append(q)
        taus.append(tau)
        thetas.append(ctrl.theta_hat)
        if k < steps:
            q, qd = _rk4_plant(plant, q, qd, tau, t, (k + 1) * period, substeps)
    return np.array(qs), np.array(taus), np.array(thetas)


def _kco89_sampled() -> adaptarm.Scenario:
    return adaptarm.scenarios.load("kco89").with_values(
        {"sampling.mode": "sampled", "sampling.substeps": 2, "duration": 0.6, "output.metrics_after": 0.3}
    )


@pytest.mark.parametrize(
    "case",
    ["kco89", "pt01_observer", "pt01_passivity_finite_difference", "panda_slotine_li"],
)
def test_a_numpy_loop_driving_the_controller_reproduces_the_engine(case: str, robot_files: dict) -> None:
    if case == "kco89":
        s = _kco89_sampled()
    elif case == "pt01_observer":
        # no encoder quantisation: the numpy loop measures the exact q
        s = adaptarm.scenarios.load("pt01").with_values({"duration": 1.0, "sensor.quantisation": None, "output.metrics_after": 0.5})
    elif case == "pt01_passivity_finite_difference":
        s = adaptarm.scenarios.load("pt01_passivity").with_values({"duration": 1.0, "sensor.quantisation": None, "output.metrics_after": 0.5})
    else:
        s = adaptarm.Scenario.from_dict(
            panda_scenario(robot_files["panda"], "slotine_li", duration=0.3, sampling={"mode": "sampled"}, output={"decimation": 1, "metrics_after": 0.1}, adaptation={"gamma": 0.05})
        )
    run = adaptarm.simulate(s)
    q, tau, theta = _numpy_loop(s)
    assert q.shape == run.q.shape
    assert np.max(np.abs(q - run.q)) <= 1e-12, case
    assert np.max(np.abs(tau - run.tau)) <= 1e-12 * max(1.0, np.max(np.abs(run.tau))), case
    assert np.max(np.abs(theta - run.theta_hat)) <= 1e-12 * max(1.0, np.max(np.abs(run.theta_hat))), case


def test_the_direct_constructor_equals_the_scenario_one() -> None:
    s = _kco89_sampled().with_values({"controller": {"kind": "slotine_li", "lambda": [10.0, 10.0], "kd": [2.0, 1.0]}})
    a = adaptarm.Controller.from_scenario(s)
    d = s.to_dict()
    b = adaptarm.Controller(
        s.model(),
        controller=d["controller"],
        adaptation=d["adaptation"],
        trajectory=d["trajectory"],
        theta0=d["initial"]["theta_hat"],
    )
    assert a.parameter_names == b.parameter_names and a.dof == b.dof == 2
    rng = np.random.default_rng(3)
    for k in range(50):
        q, qd = rng.normal(size=2), rng.normal(size=2)
        ta, tb = a.step(k * 1e-3, q, qd), b.step(k * 1e-3, q, qd)
        assert ta.tobytes() == tb.tobytes()
    assert a.theta_hat.tobytes() == b.theta_hat.tobytes()
    assert "slotine_li" in repr(a) and "gradient" in repr(a)


def test_bad_input_raises_the_documented_errors() -> None:
    ctrl = adaptarm.Controller.from_scenario(_kco89_sampled())
    q, qd = np.array([0.0, 1.745]), np.zeros(2)
    ctrl.step(0.0, q, qd)
    with pytest.raises(adaptarm.ShapeError) as e:
        ctrl.step(1e-3, np.zeros(3), qd)
    assert e.value.argument == "q"
    with pytest.raises(adaptarm.NonFiniteError) as e2:
        ctrl.step(1e-3, np.array([np.nan, 0.0]), qd)
    assert e2.value.argument == "q" and e2.value.index == 0
    with pytest.raises(adaptarm.ControllerError) as e3:
        ctrl.step(0.0, q, qd)
    assert e3.value.t == 0.0 and e3.value.previous == 0.0
    with pytest.raises(adaptarm.ControllerError, match="qd is missing"):
        ctrl.step(1e-3, q)
    with pytest.raises(adaptarm.NonFiniteError):
        ctrl.step(float("inf"), q, qd)
    # lists work as well as arrays
    assert ctrl.step(1e-3, [0.0, 1.745], [0.0, 0.0]).shape == (2,)
    # every mistake of the tables at once, named as in a scenario file
    with pytest.raises(adaptarm.ScenarioError) as e4:
        adaptarm.Controller(
            adaptarm.robots.kco89_arm(),
            controller={"kind": "slotine", "lambda": 1.0},
            adaptation={"kind": "gradient", "gamma": -1.0},
            trajectory={"kind": "quintic", "start": 0.0, "goal": [1.0, 2.0, 3.0], "t1": 1.0},
        )
    paths = sorted(m.path for m in e4.value.mistakes)
    assert paths == ["adaptation.gamma", "controller.kind", "trajectory.goal"], paths
    kinds_msg = next(m for m in e4.value.mistakes if m.path == "controller.kind").allowed
    for k in adaptarm.kinds.registry()["controller.kind"]:
        assert f'"{k["name"]}"' in kinds_msg
    with pytest.raises(adaptarm.ShapeError):
        adaptarm.Controller(adaptarm.robots.kco89_arm(), controller={"kind": "slotine_li", "lambda": 1.0, "kd": 1.0}, trajectory={"kind": "kco89"}, theta0=[0.0])


def test_a_saved_state_resumes_bit_for_bit() -> None:
    s = adaptarm.scenarios.load("pt01").with_values({"duration": 1.0, "output.metrics_after": 0.5})
    a = adaptarm.Controller.from_scenario(s)
    rng = np.random.default_rng(0)
    qs = [np.array([0.1, 1.2]) + 0.01 * rng.normal(size=2) for _ in range(60)]
    out_a = []
    saved = None
    for k, q in enumerate(qs):
        out_a.append(a.step(k * 0.004, q))
        if k == 29:
            saved = a.state
    assert saved is not None and len(saved) == len(a.state_names)
    b = adaptarm.Controller.from_scenario(s)
    b.set_state(saved)
    for k in range(30, 60):
        assert b.step(k * 0.004, qs[k]).tobytes() == out_a[k].tobytes()
    assert a.state.tobytes() == b.state.tobytes()
    with pytest.raises(adaptarm.ShapeError):
        b.set_state(saved[:-1])
    # reset starts again from theta0
    b.reset(0.0, qs[0])
    assert b.theta_hat.tolist() == [1.5, 0.01, 0.3]
    assert b.last_time == 0.0


def test_the_trajectory_is_callable_on_its_own() -> None:
    s = adaptarm.scenarios.load("pt01").with_values({"duration": 0.5, "output.metrics_after": 0.1, "sensor.quantisation": None})
    run = adaptarm.simulate(s)
    traj = s.trajectory()
    assert traj.dof == 2
    q_d, qd_d, qdd_d = traj(run.t)
    assert q_d.shape == run.q_ref.shape
    assert np.array_equal(q_d, run.q_ref) and np.array_equal(qd_d, run.qd_ref) and np.array_equal(qdd_d, run.qdd_ref)
    one = traj(float(run.t[7]))
    assert np.array_equal(one[0], run.q_ref[7])
    ctrl = adaptarm.Controller.from_scenario(s)
    assert np.array_equal(ctrl.trajectory(0.25)[0], traj(0.25)[0])


def test_the_registry_is_what_validation_accepts() -> None:
    registry = adaptarm.kinds.registry()
    assert {"controller.kind", "adaptation.kind", "adaptation.robust.leakage", "observer.kind", "trajectory.kind", "robot.kind"} <= set(registry)
    controllers = {k["name"]: k for k in registry["controller.kind"]}
    assert controllers["pt01"]["adaptive"] and not controllers["computed_torque"]["adaptive"]
    assert controllers["slotine_li"]["gain_roles"] == {"lambda": "Lambda", "kd": "K_D"}
    # every controller kind validates with its required gains, and its theory reaches the certificate
    base = _kco89_sampled()
    for name, k in controllers.items():
        ctrl = {"kind": name} | {g: 1.0 for g in k["required"]}
        changes = {"controller": ctrl, "adaptation": {"kind": "gradient", "gamma": 0.1} if k["adaptive"] else {"kind": "none"}, "sampling.mode": "continuous", "duration": 0.05, "output.metrics_after": 0.0}
        s = base.with_values(changes)
        assert s.get("controller.kind") == name
    for k in registry["adaptation.kind"]:
        law = {"kind": k["name"]} | {g: 0.5 for g in k["required"]}
        s = base.with_values({"adaptation": law})
        assert s.get("adaptation.kind") == k["name"]
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"adaptation": {"kind": "rls"}})
    allowed = e.value.mistakes[0].allowed
    assert all(f'"{k["name"]}"' in allowed for k in registry["adaptation.kind"]), allowed
    run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
    assert run.certificate["theory"] == controllers["kco89"]["theory"]
    assert run.certificate["text"].startswith("Theory: KCO89 Theorem 3 with Proposition 5")


def test_the_readme_example_runs() -> None:
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme.split("### Use a controller in your own loop", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    ctrl = scope["ctrl"]
    # the KCO89 case with the arm as its own plant: theta1^ approaches 0.15 within the 2 s
    assert abs(ctrl.theta_hat[0] - 0.15) < 0.01, ctrl.theta_hat
    assert np.max(np.abs(scope["q"] - ctrl.trajectory(2.0)[0])) < 1e-3
