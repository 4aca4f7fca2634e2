"""One base-parameter set per arm, whatever the entry point: `Robot.base_parameters()`,
`Robot.base_form()`, a scenario's robot and the simulator's run (`Run.base_parameters`, saved with
the run) give the same independent columns, names and map, for every URDF of the test set and the
papers' arms. No seed chooses it: the set is the first independent regressor columns in
parameter order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import adaptarm
from conftest import ROBOT_FILES, robots_dir
from urdf_text import kco89_urdf

# the URDFs of the other tests: the Pinocchio pairs, the real robots loaded semidefinite, and the
# package's own and the KCO89 arm's
SEMIDEFINITE = {
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "romeo_small": "romeo_description/urdf/romeo_small.urdf",
    "pr2": "pr2_description/urdf/pr2.urdf",
}
URDFS = sorted(ROBOT_FILES) + sorted(SEMIDEFINITE) + ["demo", "kco89_urdf"]


@pytest.fixture(scope="module")
def urdf_files(tmp_path_factory) -> dict[str, tuple[Path, str]]:
    out = {name: (robots_dir() / rel, "physical") for name, rel in ROBOT_FILES.items()}
    out.update({name: (robots_dir() / rel, "semidefinite") for name, rel in SEMIDEFINITE.items()})
    out["demo"] = (adaptarm.robots.demo_urdf_path(), "physical")
    kco = tmp_path_factory.mktemp("urdf") / "kco89.urdf"
    kco.write_text(kco89_urdf())
    out["kco89_urdf"] = (kco, "physical")
    return out


def base_scenario(robot: dict, dof: int) -> adaptarm.Scenario:
    """A two-step Slotine-Li run adapting on the base parameters of `robot`, its model 20 % off
    (gains small enough for the Allegro hand's finger joints)."""
    return adaptarm.Scenario.from_dict(
        {
            "name": "base_everywhere",
            "duration": 0.002,
            "robot": robot,
            "model": {"parameterisation": "base", "parameter_scale": 1.2},
            "controller": {"kind": "slotine_li", "lambda": 1.0, "kd": [1e-3] * dof},
            "adaptation": {"kind": "gradient", "gamma": 1e-3},
            "trajectory": {"kind": "sinusoid", "offset": [0.0] * dof, "amplitude": [0.1] * dof, "frequency": [0.5] * dof},
            "sampling": {"period": 0.001},
            "output": {"metrics_after": 0.0},
        }
    )


def same_set(a: adaptarm.BaseParameters, b: adaptarm.BaseParameters, what: str) -> None:
    assert a.independent == b.independent, what
    assert a.names == b.names, what
    np.testing.assert_array_equal(a.map, b.map, err_msg=what)


@pytest.mark.parametrize("name", URDFS)
def test_every_entry_point_gives_the_same_set(name, urdf_files, tmp_path):
    path, check = urdf_files[name]
    arm = adaptarm.Robot.from_urdf(path, inertia_check=check)
    b0 = arm.base_parameters()
    # again, and from the text: the same set
    same_set(arm.base_parameters(), b0, f"{name}: computed again")
    same_set(adaptarm.Robot.from_urdf_string(path.read_text(), inertia_check=check).base_parameters(), b0, f"{name}: from text")
    # the base form is parameterised by it
    base = arm.base_form()
    assert base.parameter_names == b0.names
    np.testing.assert_allclose(base.parameters(), b0.values, rtol=1e-12, atol=1e-15)
    # the simulator: a scenario's robot and its run
    s = base_scenario({"kind": "urdf", "urdf": str(path), "inertia_check": check}, arm.dof)
    same_set(s.robot().base_parameters(), b0, f"{name}: scenario robot")
    run = adaptarm.simulate(s)
    rb = run.base_parameters
    assert rb is not None
    same_set(rb, b0, f"{name}: run")
    assert run.parameter_names == b0.names, f"{name}: the run's parameters are the base set's"
    # the run's true theta is the set's projection of the plant's parameters, and theta_hat(0)
    # the model's (20 % off)
    np.testing.assert_allclose(run.theta_true, b0.project(arm.parameters()), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rb.values, b0.project(1.2 * arm.parameters()), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(run.theta_hat[0], rb.values, rtol=1e-12, atol=1e-14)
    # and it survives saving
    run.save(tmp_path / "run.npz")
    loaded = adaptarm.load_run(tmp_path / "run.npz")
    same_set(loaded.base_parameters, b0, f"{name}: loaded run")
    # info carries the set too (made into JSON only when asked for), the same as saved and loaded
    info = run.info
    assert info["base_parameters"]["independent"] == list(b0.independent), name
    np.testing.assert_array_equal(np.array(info["base_parameters"]["map"]), b0.map, err_msg=name)
    assert loaded.info == info, f"{name}: info saved whole"


def test_the_ur5_run_reads_with_the_default_base_set(robot_files):
    """The issue's case: a UR5 run's base theta^ read with `Robot.base_parameters()`."""
    arm = adaptarm.Robot.from_urdf(robot_files["ur5"])
    b0 = arm.base_parameters()
    assert b0.count == 36
    run = adaptarm.simulate(base_scenario({"kind": "urdf", "urdf": str(robot_files["ur5"])}, 6))
    assert b0.names == run.parameter_names
    # theta_hat is in b0's coordinates: the torque model Y_b theta_hat is b0's regressor times it
    q, qd = run.q[0], run.qd[0]
    np.testing.assert_allclose(b0.regressor(arm, q, qd, qd, np.zeros(6)) @ run.theta_true, arm.rnea(q, qd, np.zeros(6)), rtol=1e-10, atol=1e-10)


def test_locked_joints_give_the_set_of_the_locked_arm(robot_files):
    from sim_cases import panda_scenario

    s = adaptarm.Scenario.from_dict(panda_scenario(robot_files["panda"], "slotine_li", duration=0.002, output={"metrics_after": 0.0}))
    arm = s.robot()
    assert arm.dof == 7
    run = adaptarm.simulate(s)
    same_set(run.base_parameters, arm.base_parameters(), "panda, fingers locked")
    assert run.base_parameters.count == 43


@pytest.mark.parametrize("kind", ["kco89", "pt01"])
def test_the_papers_arms_carry_their_set(kind):
    s = adaptarm.scenarios.load("kco89").with_values({"robot.kind": kind, "model.parameterisation": "base", "duration": 0.01, "output.metrics_after": 0.0, "initial.theta_hat": None})
    run = adaptarm.simulate(s)
    arm = {"kco89": adaptarm.robots.kco89_arm, "pt01": adaptarm.robots.pt01_arm}[kind]()
    same_set(run.base_parameters, arm.base_parameters(), kind)
    assert run.base_parameters.count == arm.num_parameters  # minimal already


def test_a_standard_parameter_run_has_no_base_set():
    run = adaptarm.simulate(adaptarm.scenarios.load("kco89").with_values({"duration": 0.01, "output.metrics_after": 0.0}))
    assert run.base_parameters is None


def test_there_is_no_seed_to_know():
    arm = adaptarm.robots.demo_arm()
    with pytest.raises(TypeError):
        arm.base_parameters(seed=1)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        arm.base_form(seed=1)  # type: ignore[call-arg]


def test_the_set_is_the_first_independent_columns(robot_files):
    """An independent computation: column j is kept iff it raises the numerical rank (SVD) of the
    regressor columns before it, the regressors stacked at states of numpy's own choosing."""
    arm = adaptarm.Robot.from_urdf(robot_files["ur5"])
    rng = np.random.default_rng(5)
    n, p = arm.dof, arm.num_parameters
    q, qd, qdd = rng.uniform(-3, 3, (3, 60, n))
    w = arm.regressor(q, qd, qd, qdd).reshape(60 * n, p)
    top = np.linalg.norm(w, 2)
    kept, rank = [], 0
    for j in range(p):
        r = int(np.sum(np.linalg.svd(w[:, : j + 1], compute_uv=False) > 1e-9 * top))
        if r > rank:
            kept.append(j)
        rank = r
    assert arm.base_parameters().independent == kept
