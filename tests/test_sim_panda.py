"""Every controller tracks a Panda (URDF of example-robot-data, fingers locked) trajectory with the
controller's model 30 % off, adapting on the base parameters where the controller is adaptive.

Each controller has its own bound on the peak position error after 1 s (``sim_cases.py``): the
adaptive ones must reach a few centiradians or better, the fixed-parameter ones less."""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm
from sim_cases import PANDA_CONTROLLERS, PANDA_FINGERS, panda_scenario


@pytest.fixture(scope="module")
def panda_runs(robot_files) -> dict[str, adaptarm.Run]:
    urdf = robot_files["panda"]
    scenarios = [adaptarm.Scenario.from_dict(panda_scenario(urdf, name)) for name in PANDA_CONTROLLERS]
    return dict(zip(PANDA_CONTROLLERS, adaptarm.simulate_batch(scenarios)))


def test_the_fingers_are_locked_and_the_model_is_30_percent_off(robot_files):
    s = adaptarm.Scenario.from_dict(panda_scenario(robot_files["panda"], "slotine_li"))
    arm = s.robot()
    assert arm.dof == 7
    assert not set(PANDA_FINGERS) & set(arm.joint_names)
    model = s.model()
    run = adaptarm.simulate(s.with_values({"duration": 0.01, "output.metrics_after": 0.0}))
    # the model is the base parameterisation; its parameters are 1.3 x the true base parameters
    np.testing.assert_allclose(model.parameters(), 1.3 * run.theta_true, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(run.theta_hat[0], 1.3 * run.theta_true, rtol=1e-9, atol=1e-12)
    assert model.num_parameters < arm.num_parameters


@pytest.mark.parametrize("controller", list(PANDA_CONTROLLERS))
def test_each_controller_tracks_the_panda_with_30_percent_parameter_error(panda_runs, controller):
    run = panda_runs[controller]
    _, law, bound = PANDA_CONTROLLERS[controller]
    assert run.status == "completed"
    assert run.info["controller"] == controller
    assert run.q.shape == (201, 7) and run.theta_hat.shape[1] == len(run.parameter_names)
    e = run.q - run.q_ref
    late = run.t >= 1.0
    peak = np.abs(e[late]).max()
    assert peak < bound, f"{controller}: peak error after 1 s {peak:.3g} >= {bound}"
    np.testing.assert_allclose(max(run.metrics["peak_error_after"]), peak, rtol=1e-12)
    assert np.abs(run.tau).max() < 100.0  # the Panda's joints take at most 87 N m
    if law["kind"] == "none":
        np.testing.assert_array_equal(run.theta_hat, np.broadcast_to(run.theta_hat[0], run.theta_hat.shape))
    else:
        assert np.abs(run.theta_hat[-1] - run.theta_hat[0]).max() > 0


def test_adaptation_beats_the_same_law_with_the_wrong_parameters(panda_runs):
    adaptive = max(panda_runs["slotine_li"].metrics["peak_error_after"])
    fixed = max(panda_runs["passivity_based"].metrics["peak_error_after"])
    assert adaptive < 0.5 * fixed, (adaptive, fixed)
