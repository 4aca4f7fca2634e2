"""Batched calls and identification: `rnea`, `forward_dynamics`, `mass_matrix`, `regressor` and
the base regressor take `(N, dof)` arrays and return the stacked results, row for row what one
call per row returns; shape and value errors name the argument (and the row); the GIL is
released; and `BaseParameters.identify` recovers the Panda's base parameters from a simulated
excitation run with noisy torques, within its reported deviations."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import adaptarm
from sim_cases import PANDA_FINGERS, PANDA_OFFSET
from urdf_text import Joint, Link, urdf


@pytest.fixture(scope="module", params=["panda", "demo", "kco89"])
def arm(request, robot_files) -> adaptarm.Robot:
    if request.param == "panda":
        return adaptarm.Robot.from_urdf(robot_files["panda"])
    return adaptarm.robots.demo_arm() if request.param == "demo" else adaptarm.robots.kco89_arm()


def states(arm: adaptarm.Robot, rows: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    return tuple(rng.uniform(-1.5, 1.5, (rows, arm.dof)) for _ in range(4))


@pytest.mark.parametrize("rows", [1, 5, 300])  # 300: split over the cores
def test_batched_calls_equal_one_call_per_row(arm, rows):
    q, qd, qdd, x = states(arm, rows)
    tau = arm.rnea(q, qd, qdd)
    assert tau.shape == (rows, arm.dof) and tau.dtype == np.float64 and tau.flags.c_contiguous
    np.testing.assert_array_equal(tau, [arm.rnea(*r) for r in zip(q, qd, qdd)])
    h = arm.mass_matrix(q)
    assert h.shape == (rows, arm.dof, arm.dof)
    np.testing.assert_array_equal(h, [arm.mass_matrix(r) for r in q])
    acc = arm.forward_dynamics(q, qd, tau)
    assert acc.shape == (rows, arm.dof)
    np.testing.assert_array_equal(acc, [arm.forward_dynamics(*r) for r in zip(q, qd, tau)])
    np.testing.assert_allclose(acc, qdd, rtol=0, atol=1e-9)
    y = arm.regressor(q, qd, x, qdd)
    assert y.shape == (rows, arm.dof, arm.num_parameters)
    np.testing.assert_array_equal(y, [arm.regressor(*r) for r in zip(q, qd, x, qdd)])
    # stacked for least squares: reshaped to (N dof, p), its rows are those of tau.reshape(N dof)
    w = arm.regressor(q, qd, qd, qdd).reshape(rows * arm.dof, arm.num_parameters)
    np.testing.assert_allclose(w @ arm.parameters(), tau.reshape(rows * arm.dof), rtol=1e-10, atol=1e-10)
    bp = arm.base_parameters()
    yb = bp.regressor(arm, q, qd, x, qdd)
    assert yb.shape == (rows, arm.dof, bp.count)
    one = np.array([bp.regressor(arm, *r) for r in zip(q, qd, x, qdd)])
    np.testing.assert_allclose(yb, one, rtol=1e-13, atol=1e-13 * max(1.0, np.abs(one).max()))
    np.testing.assert_allclose(np.einsum("kij,j->ki", bp.regressor(arm, q, qd, qd, qdd), bp.values), tau, rtol=1e-10, atol=1e-10)


def test_one_row_is_unchanged_and_no_rows_are_empty(arm):
    n = arm.dof
    z = np.zeros(n)
    assert arm.rnea(z, z, z).shape == (n,)
    assert arm.mass_matrix(z).shape == (n, n)
    assert arm.regressor(z, z, z, z).shape == (n, arm.num_parameters)
    assert arm.base_parameters().regressor(arm, z, z, z, z).shape == (n, arm.base_parameters().count)
    e = np.zeros((0, n))
    assert arm.rnea(e, e, e).shape == (0, n)
    assert arm.forward_dynamics(e, e, e).shape == (0, n)
    assert arm.mass_matrix(e).shape == (0, n, n)
    assert arm.regressor(e, e, e, e).shape == (0, n, arm.num_parameters)
    # lists of rows work as arrays do
    q = np.full((2, n), 0.3)
    np.testing.assert_array_equal(arm.rnea(q.tolist(), q.tolist(), q.tolist()), arm.rnea(q, q, q))


@pytest.mark.parametrize(
    ("call", "argument", "expected", "actual"),
    [
        (lambda a, n: a.rnea(np.zeros((4, n)), np.zeros((3, n)), np.zeros((4, n))), "qd", "(4, {n})", "(3, {n})"),
        (lambda a, n: a.rnea(np.zeros((4, n)), np.zeros(n), np.zeros((4, n))), "qd", "(4, {n})", "({n},)"),
        (lambda a, n: a.rnea(np.zeros(n), np.zeros((4, n)), np.zeros(n)), "qd", "({n},)", "(4, {n})"),
        (lambda a, n: a.rnea(np.zeros((4, n + 1)), np.zeros((4, n)), np.zeros((4, n))), "q", "(4, {n})", "(4, {m})"),
        (lambda a, n: a.mass_matrix(np.zeros((2, 4, n))), "q", "({n},)", "(2, 4, {n})"),
        (lambda a, n: a.forward_dynamics(np.zeros((4, n)), np.zeros((4, n)), np.zeros((5, n))), "tau", "(4, {n})", "(5, {n})"),
        (lambda a, n: a.regressor(np.zeros((4, n)), np.zeros((4, n)), np.zeros((4, n)), np.zeros((4, n - 1))), "qdd_r", "(4, {n})", "(4, {k})"),
    ],
)
def test_shape_errors_name_the_argument_and_both_shapes(arm, call, argument, expected, actual):
    n = arm.dof
    with pytest.raises(adaptarm.ShapeError) as info:
        call(arm, n)
    fill = {"n": n, "m": n + 1, "k": n - 1}
    assert (info.value.argument, info.value.expected, info.value.actual) == (argument, expected.format(**fill), actual.format(**fill))


def test_a_non_finite_entry_is_named_by_row_and_column(arm):
    q, qd, qdd, _ = states(arm, 6)
    qd[4, 1] = np.nan
    with pytest.raises(adaptarm.NonFiniteError) as info:
        arm.rnea(q, qd, qdd)
    assert (info.value.argument, info.value.index) == ("qd", (4, 1))
    assert "index (4, 1)" in str(info.value)


def test_a_row_that_fails_is_named():
    # a prismatic joint on a massless turntable: H = diag(m d^2, m) is singular where d = 0
    text = urdf(
        "turntable",
        [Link("base", inertia=None), Link("table", mass=0.0, inertia=(0, 0, 0, 0, 0, 0)), Link("slider", mass=1.0, inertia=(0, 0, 0, 0, 0, 0))],
        [Joint("spin", "base", "table"), Joint("slide", "table", "slider", kind="prismatic", axis=(1.0, 0.0, 0.0))],
    )
    arm = adaptarm.Robot.from_urdf_string(text)
    q = np.array([[0.0, 1.0], [0.0, 0.5], [0.0, 0.0], [0.0, 2.0]])
    z = np.zeros_like(q)
    with pytest.raises(adaptarm.DynamicsError) as info:
        arm.forward_dynamics(q, z, np.ones_like(q))
    assert info.value.row == 2
    assert "in row 2 of 4" in info.value.__notes__
    # the other rows alone are fine
    assert arm.forward_dynamics(q[[0, 1, 3]], z[:3], np.ones((3, 2))).shape == (3, 2)


def test_the_gil_is_released_during_a_batch(robot_files):
    """While a large batch runs in another thread, this thread keeps running Python code."""
    arm = adaptarm.Robot.from_urdf(robot_files["panda"])
    q, qd, tau, _ = states(arm, 100_000)
    t0 = time.perf_counter()
    arm.forward_dynamics(q, qd, tau)
    took = time.perf_counter() - t0
    done = threading.Event()
    worker = threading.Thread(target=lambda: (arm.forward_dynamics(q, qd, tau), done.set()))
    ticks, gaps, last = 0, [], time.perf_counter()
    worker.start()
    while not done.is_set():
        now = time.perf_counter()
        gaps.append(now - last)
        last = now
        ticks += 1
    worker.join()
    assert ticks > 100, ticks
    if took > 0.05:  # meaningful only when the batch takes a while
        assert max(gaps) < 0.5 * took, (max(gaps), took)


# identification ---------------------------------------------------------------------------------

NOISE = 0.05  # N m, on every joint torque


@pytest.fixture(scope="module")
def excitation(robot_files):
    """A Panda (fingers locked) excitation run: computed torque with the exact model tracking one
    sinusoid per joint at incommensurate frequencies for 8 s, every 4th millisecond logged."""
    s = adaptarm.Scenario.from_dict(
        {
            "name": "panda_excitation",
            "duration": 8.0,
            "robot": {"kind": "urdf", "urdf": str(robot_files["panda"]), "fixed_joints": PANDA_FINGERS},
            "controller": {"kind": "computed_torque", "kv": 40.0, "kp": 400.0},
            "adaptation": {"kind": "none"},
            "trajectory": {
                "kind": "sinusoid",
                "offset": PANDA_OFFSET,
                "amplitude": [0.8, 0.5, 0.8, 0.6, 1.0, 0.8, 1.2],
                "frequency": [0.31, 0.43, 0.37, 0.53, 0.61, 0.47, 0.71],
            },
            "sampling": {"period": 0.001},
            "output": {"decimation": 4, "metrics_after": 0.0},
        }
    )
    return s.robot(), adaptarm.simulate(s)


def test_identification_recovers_the_pandas_base_parameters_within_the_reported_deviations(excitation):
    arm, run = excitation
    base = arm.base_parameters()
    assert base.count == 43
    # the plant's acceleration at every logged instant, from the applied torque
    qdd = arm.forward_dynamics(run.q, run.qd, run.tau)
    tau = run.tau + np.random.default_rng(1).normal(0.0, NOISE, run.tau.shape)
    fit = base.identify(arm, run.q, run.qd, qdd, tau)
    assert isinstance(fit, adaptarm.Identification)
    assert fit.names == base.names and fit.rows == run.q.size
    assert fit.values.shape == fit.std.shape == (43,) and fit.covariance.shape == (43, 43)
    np.testing.assert_allclose(np.sqrt(np.diag(fit.covariance)), fit.std, rtol=1e-12)
    # every base parameter within 4 reported deviations of the truth
    z = (fit.values - base.values) / fit.std
    assert np.all(np.abs(z) < 4.0), dict(zip(base.names, np.round(z, 2)))
    # the residual is the noise, and the motion excites the set well
    assert abs(fit.residual_std / NOISE - 1.0) < 0.05, fit.residual_std
    assert 1.0 < fit.condition_number < 1e4, fit.condition_number
    rel = fit.std / np.abs(base.values)
    assert np.median(rel) < 0.05, np.median(rel)
    large = np.abs(base.values) > 0.5  # the gravity and proximal-inertia combinations
    assert large.sum() >= 4 and np.all(rel[large] < 0.05), rel[large]
    # without noise the fit is exact
    exact = base.identify(arm, run.q, run.qd, qdd, run.tau)
    np.testing.assert_allclose(exact.values, base.values, rtol=1e-7, atol=1e-9)


def test_identification_says_when_the_motion_excites_nothing(excitation):
    arm, run = excitation
    base = arm.base_parameters()
    # the arm held still: only gravity is seen, so most combinations are not determined
    q = np.repeat(run.q[:1], 100, axis=0)
    z = np.zeros_like(q)
    fit = base.identify(arm, q, z, z, arm.rnea(q, z, z))
    assert fit.condition_number == np.inf
    assert np.isinf(fit.std).any()


def test_identification_checks_its_arguments(excitation):
    arm, run = excitation
    base = arm.base_parameters()
    q = run.q[:50]
    with pytest.raises(adaptarm.ShapeError) as info:
        base.identify(arm, q, q, q, run.tau[:40])
    assert info.value.argument == "tau"
    with pytest.raises(adaptarm.ShapeError):
        base.identify(arm, q[:5], q[:5], q[:5], run.tau[:5])  # 35 rows for 43 parameters
    with pytest.raises(adaptarm.ShapeError, match="robot parameters"):
        base.identify(adaptarm.robots.kco89_arm(), q, q, q, q)
    assert "Identification(count=43" in repr(base.identify(arm, q, run.qd[:50], q, run.tau[:50]))
