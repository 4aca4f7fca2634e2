"""The KCO89 reference case (SPEC.md section 2) end to end through the Python API.

* adaptarm's run agrees with an independent implementation (``kco89_reference.py``: the arm, the
  controller with its acceleration-free filter, the gradient law and the trajectory written out
  again in numpy) integrated by scipy's DOP853 at tight tolerance, to 1e-6 in every state;
* the Lyapunov function ``V = v^T H v / 2 + |theta~|^2 / (2 gamma)`` does not increase, and its
  decrease is the one the theory gives (``V' = -lambda v^T H v``);
* the passivity inequalities of Theorem 3 / Proposition 5 hold, by the certificate and
  recomputed here from the logged arrays by two independent routes;
* the certificate says "did not hold" when the theory's assumptions are broken (a disturbance).
"""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm
import kco89_reference as ref

GAMMA = ref.GAMMA
LAMBDA = ref.LAMBDA


@pytest.fixture(scope="module")
def scenario() -> adaptarm.Scenario:
    return adaptarm.scenarios.load("kco89")


@pytest.fixture(scope="module")
def run(scenario) -> adaptarm.Run:
    return adaptarm.simulate(scenario)


def states(run: adaptarm.Run) -> np.ndarray:
    """(q, q', w, theta^) per logged row, the layout of kco89_reference's state."""
    return np.hstack([run.q, run.qd, run.controller_state, run.theta_hat])


def mass_matrix(q: np.ndarray) -> np.ndarray:
    """H(q) of the KCO89 arm for every row of q (N, 2) -> (N, 2, 2), from SPEC.md, not adaptarm."""
    t1, t2, t3, t4 = ref.THETA
    d = q[:, 1] - q[:, 0]
    m12 = t3 * np.cos(d) + t4 * np.sin(d)
    h = np.empty((q.shape[0], 2, 2))
    h[:, 0, 0], h[:, 0, 1], h[:, 1, 0], h[:, 1, 1] = t1, m12, m12, t2
    return h


def running_integral(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The running integral of y over t from 0 (Simpson's rule: error O(dt^4) on smooth y)."""
    from scipy.integrate import cumulative_simpson

    return cumulative_simpson(y, x=t, initial=0.0)


@pytest.fixture(scope="module")
def reference_states(run) -> np.ndarray:
    return ref.reference(run.t)


def test_the_scenario_is_the_paper_case(scenario, run):
    assert scenario.get("controller") == {"kind": "kco89", "kv": [40.0, 60.0], "kp": [400.0, 900.0], "lambda": 30.0, "filter_start": "zero_output"}
    assert scenario.get("adaptation.gamma") == GAMMA
    assert run.info["integrator"] == "rk4" and run.info["period"] == 1e-3 and run.info["substeps"] == 1
    np.testing.assert_array_equal(run.theta_true, ref.THETA)
    assert run.t[0] == 0.0 and run.t[-1] == 2.0 and run.t.shape == (2001,)


@pytest.mark.parametrize(
    "changes",
    [
        {"sampling.integrator": "dop853", "sampling.substeps": None, "sampling.rtol": 1e-12, "sampling.atol": 1e-14},
        {"sampling.substeps": 10},
        {"sampling.substeps": 1},
    ],
    ids=["dop853", "rk4_10_substeps", "rk4_1khz"],
)
def test_agrees_with_the_independent_dop853_reference_in_every_state(scenario, reference_states, changes):
    run = adaptarm.simulate(scenario.with_values(changes))
    assert run.status == "completed"
    mine = states(run)
    assert mine.shape == reference_states.shape == (2001, 10)
    err = np.abs(mine - reference_states).max(axis=0)
    names = ["q1", "q2", "qd1", "qd2", "w1", "w2", "th1", "th2", "th3", "th4"]
    assert err.max() < 1e-6, dict(zip(names, err))
    # v = w + e' (the passivity output) agrees too
    _, qd_d, _ = zip(*(ref.desired(t) for t in run.t))
    v_ref = reference_states[:, 4:6] + reference_states[:, 2:4] - np.array(qd_d)
    assert np.abs(run.v - v_ref).max() < 1e-6


def test_rk4_error_shrinks_at_fourth_order(scenario, reference_states):
    errs = []
    for substeps in (1, 2, 4):
        run = adaptarm.simulate(scenario.with_values({"sampling.substeps": substeps}))
        errs.append(np.abs(states(run) - reference_states).max())
    for coarse, fine in zip(errs, errs[1:]):
        assert 10.0 < coarse / fine < 24.0, errs  # 2^4 = 16


def test_the_paper_figures_facts(run):
    """Errors converge to zero within the 2 s, torques stay within a few N m, theta1^ -> 0.15."""
    e = run.q - run.q_ref
    assert np.abs(e[run.t >= 1.5]).max() < 1e-3
    assert np.abs(e).max() < 0.05
    assert np.abs(run.tau).max() < 10.0
    assert abs(run.theta_hat[-1, 0] - 0.15) < 1e-3
    m = run.metrics
    assert max(m["peak_error_after"]) < 2e-3
    assert all(ts is not None and ts < 1.0 for ts in m["settling_time"])


def test_lyapunov_function_does_not_increase(run):
    t, V = run.t, run.lyapunov
    assert V is not None and V.shape == t.shape
    # recomputed from the logged state with SPEC.md's H, not adaptarm's
    h = mass_matrix(run.q)
    theta_tilde = run.theta_hat - ref.THETA
    v = run.v
    V_here = 0.5 * np.einsum("ki,kij,kj->k", v, h, v) + 0.5 * np.sum(theta_tilde**2, axis=1) / GAMMA
    np.testing.assert_allclose(V, V_here, rtol=1e-12, atol=1e-15)
    increase = np.diff(V).max()
    assert increase <= 1e-9 * V[0], increase
    assert V[-1] < 0.9 * V[0]
    # and it decreases as the theory says: V(T) - V(0) = -lambda int v^T H v dt
    decrease = -LAMBDA * running_integral(np.einsum("ki,kij,kj->k", v, h, v), t)
    np.testing.assert_allclose(V - V[0], decrease, atol=1e-6 * V[0])
    cert = run.certificate["lyapunov_nonincreasing"]
    assert cert["applicable"] and cert["held"]


def test_lyapunov_does_not_increase_for_slotine_li_with_the_gradient_law(scenario):
    run = adaptarm.simulate(
        scenario.with_values(
            {
                "controller": {"kind": "slotine_li", "lambda": [10.0, 15.0], "kd": [3.0, 1.2]},
            }
        )
    )
    V = run.lyapunov
    assert np.diff(V).max() <= 1e-9 * V[0]
    # V' = -s^T K_D s: the logged v is s
    kd = np.array([3.0, 1.2])
    decrease = -running_integral(np.sum(kd * run.v**2, axis=1), run.t)
    np.testing.assert_allclose(V - V[0], decrease, atol=1e-5 * V[0])
    assert run.certificate["lyapunov_nonincreasing"]["held"]


def test_passivity_inequalities_hold_by_the_certificate(run):
    c = run.certificate
    for key in ("h1_passive", "h2_output_strictly_passive", "v_l2_bound", "lyapunov_nonincreasing"):
        assert c[key]["applicable"], key
        assert c[key]["held"], (key, c[key])
    assert c["beta2"] == 0.0  # filter started at zero output: v(0) = 0
    np.testing.assert_allclose(c["beta1"], 0.5 * np.sum(ref.THETA**2) / GAMMA, rtol=1e-14)
    assert "did NOT hold" not in c["text"] and c["text"].count("held") == 4


def test_passivity_inequalities_recomputed_from_the_logged_arrays(run):
    t, v, q = run.t, run.v, run.q
    theta_tilde = run.theta_hat - ref.THETA
    h = mass_matrix(q)
    # H1 route: the gradient law theta^' = -Gamma Phi^T v makes <-v, Phi theta~>_T an exact
    # difference of |theta~|^2 / (2 gamma)
    h1 = 0.5 * (np.sum(theta_tilde**2, axis=1) - np.sum(theta_tilde[0] ** 2)) / GAMMA
    beta1 = 0.5 * np.sum(theta_tilde[0] ** 2) / GAMMA
    np.testing.assert_allclose(run.h1_supply, h1, atol=1e-9)
    assert (h1 >= -beta1).all()
    # H2 route, from v and q alone: H (v' + lambda v) + C v = Phi theta~ gives
    # <Phi theta~, v>_T = S(T) - S(0) + lambda int v^T H v dt, S = v^T H v / 2
    vhv = np.einsum("ki,kij,kj->k", v, h, v)
    h2 = 0.5 * (vhv - vhv[0]) + LAMBDA * running_integral(vhv, t)
    np.testing.assert_allclose(run.h2_supply, h2, atol=1e-6)
    # the two routes are the two sides of one energy balance
    np.testing.assert_allclose(h1, -h2, atol=1e-6)
    # Proposition 5: mu2 = lambda alpha, beta2 = v(0)^T H v(0) / 2
    alpha = np.linalg.eigvalsh(h).min()
    np.testing.assert_allclose(run.certificate["alpha"], alpha, rtol=1e-9)
    beta2 = 0.5 * vhv[0]
    v_norm2 = running_integral(np.sum(v**2, axis=1), t)
    np.testing.assert_allclose(run.v_norm2, v_norm2, rtol=0, atol=1e-6 * v_norm2[-1])
    mu2 = LAMBDA * alpha
    assert (h2 + beta2 - mu2 * v_norm2 >= -1e-6).all()
    # Theorem 3: ||v||^2_T <= (beta1 + beta2) / mu2
    assert v_norm2[-1] <= (beta1 + beta2) / mu2


def test_the_certificate_notices_broken_assumptions(scenario):
    """A constant disturbance is outside the theory: the certificate says so and reports failures."""
    run = adaptarm.simulate(scenario.with_values({"plant.disturbance.constant": [0.5, 0.2]}))
    c = run.certificate
    assert not any(c[k]["applicable"] for k in ("h1_passive", "h2_output_strictly_passive", "lyapunov_nonincreasing"))
    assert not c["lyapunov_nonincreasing"]["held"]
    assert not c["h2_output_strictly_passive"]["held"]
    # not a failure of the theory: the certificate says the inequality was not met and why
    # nothing was promised, never "did NOT hold"
    assert "was not met" in c["text"] and "did NOT hold" not in c["text"]
    assert c["assumptions_not_met"] == ["a torque disturbance"]
    assert "Not promised for this run" in c["text"] and "a torque disturbance" in c["text"]
    assert np.diff(run.lyapunov).max() > 0
