"""PT01-exp over the Python package (the release-built extension): the shipped scenarios, the
issue-4 targets computed directly from the runs, the observer's transient bound, the noise
comparison, and ``adaptarm reproduce pagilla2001``."""

from __future__ import annotations

import doctest
import inspect
import math
from pathlib import Path

import numpy as np
import pytest

import adaptarm
from adaptarm.reproduce import pagilla2001
from adaptarm.cli import main

REPO = Path(__file__).resolve().parent.parent
TRUE = np.array([3.5, 0.3, 0.45])
QUANTUM = 2 * math.pi / 2**16


@pytest.fixture(scope="module")
def res() -> pagilla2001.Results:
    return pagilla2001.run_all(noise=True)


def test_the_pt01_scenarios_ship_with_the_package():
    for name in ("pt01", "pt01_passivity"):
        assert name in adaptarm.scenarios.names()
        assert adaptarm.scenarios.text(name) == (REPO / "scenarios" / f"{name}.toml").read_text()
    s = adaptarm.scenarios.load("pagilla2001")
    assert s == adaptarm.scenarios.load("pt01")
    assert (s.get("controller.kind"), s.get("observer.kind"), s.get("trajectory.kind")) == ("pt01", "pt01", "circle")
    assert s.get("sampling.period") == 0.004 and s.get("sampling.mode") == "sampled"
    assert s.get("sensor.quantisation") == pytest.approx(QUANTUM, rel=1e-15)
    assert s.get("controller.kv") == [60.0, 8.0] and s.get("controller.kp") == [200.0, 30.0] and s.get("controller.a") == 20.0
    assert s.get("adaptation.gamma") == [2.0, 0.2, 0.5]
    assert (s.get("observer.l1"), s.get("observer.l2")) == (150.0, 5625.0)
    p = adaptarm.scenarios.load("pt01_passivity")
    assert (p.get("controller.kind"), p.get("controller.lambda"), p.get("controller.kd")) == ("passivity_based", 20.0, [30.0, 5.0])
    assert p.get("observer.kind") == "finite_difference"


@pytest.mark.parametrize("label", ["A", "B"])
def test_pt01_targets_from_each_initial_estimate(res, label):
    run = res.runs[f"pt01_{label}"]
    assert np.allclose(run.theta_hat[0], pagilla2001.INITIAL_ESTIMATES[label])
    t = run.t
    e = np.abs(run.q - run.q_ref)
    late = e[t > 2.0].max(axis=0)
    assert late[0] <= 0.01 and late[1] <= 0.015, late
    v = np.abs(run.qd_hat - run.qd)[t > 0.5].max(axis=0)
    assert np.all(v <= 0.2), v
    rel = np.abs(run.theta_hat[-1] - TRUE) / TRUE
    assert np.all(rel <= 0.05), rel
    # qd_hat (the velocity the controller used) is the observer's x2^, beside the true qd
    assert run.qd_hat.shape == run.qd.shape == (4001, 2)
    assert np.array_equal(run.qd_hat, run.observer_state[:, 2:4])
    assert not np.allclose(run.qd_hat, run.qd, atol=1e-6)
    # the controller saw quantised positions
    k = run.q_meas / QUANTUM
    assert np.allclose(k, np.round(k), atol=1e-6)
    assert run.info["velocity_source"] == "pt01" and run.info["controller"] == "pt01"


def test_passivity_based_on_finite_differences_is_better_at_2_ms(res):
    e4 = np.abs(res.runs["passivity_4ms"].q - res.runs["passivity_4ms"].q_ref).max(axis=0)
    e2 = np.abs(res.runs["passivity_2ms"].q - res.runs["passivity_2ms"].q_ref).max(axis=0)
    assert np.all(e2 < e4), (e2, e4)
    r4 = res.runs["passivity_4ms"]
    fd = np.diff(r4.q_meas, axis=0) / 0.004
    assert np.allclose(r4.qd_hat[1:], fd, atol=1e-9) and np.all(r4.qd_hat[0] == 0.0)


def test_the_observer_transient_stays_within_its_bound(res):
    b = pagilla2001.observer_bound(res.runs["kick"])
    assert float(b["identity"]) < 1e-9, "the error system reproduces the run"
    assert np.all(b["error"] <= b["bound"] * (1 + 1e-9) + 1e-12)
    assert np.all(b["bound"] <= b["apriori"] * (1 + 1e-9))
    assert np.allclose(b["error"][0], 5.0)
    run = res.runs["kick"]
    assert np.all(np.abs(run.qd_hat - run.qd)[run.t > 0.5] <= 0.2)
    # an independent check of the kernel: T sum [M^k]_22 = L1 / L2 (positive kernel)
    m = np.array([[1 - 150 * 0.004, 0.004], [-5625 * 0.004, 1.0]])
    p, total = np.eye(2), 0.0
    for _ in range(2000):
        total += 0.004 * p[1, 1]
        assert p[1, 1] >= -1e-15
        p = m @ p
    assert total == pytest.approx(150 / 5625, rel=1e-9)


def test_the_bounded_error_buys_a_smaller_transient(res):
    b, p = res.runs["offset_bounded"], res.runs["offset_plain"]
    assert res.scenarios["offset_plain"].get("controller.bounded_error") is False
    fb = pagilla2001.position_feedback_peak(b, res.scenarios["offset_bounded"])
    fp = pagilla2001.position_feedback_peak(p, res.scenarios["offset_plain"])
    cap = np.array([200.0, 30.0]) + 20.0 * np.array([60.0, 8.0])
    assert np.all(fb < cap) and np.all(fp > 1.9 * cap)
    vb, vp = np.abs(b.qd_hat - b.qd).max(axis=0), np.abs(p.qd_hat - p.qd).max(axis=0)
    assert vb[1] < 0.5 * vp[1]
    assert np.abs(b.tau).max() < 0.5 * np.abs(p.tau).max()


def test_the_noise_table_has_every_observer_at_both_periods(res):
    rms = {key: pagilla2001.estimation_rms(run) for key, run in res.runs.items() if key.startswith(("noise_", "clean_"))}
    assert len(rms) == 12
    assert all(np.all(np.isfinite(v)) and np.all(v > 0) for v in rms.values())
    sigma = pagilla2001.NOISE_STD
    for ms in (4, 2):
        noisy, clean = rms[f"noise_finite_difference_{ms}ms"], rms[f"clean_finite_difference_{ms}ms"]
        part = np.sqrt(noisy**2 - clean**2)
        assert np.allclose(part, math.sqrt(2) * sigma / (ms * 1e-3), rtol=0.2), part
        assert np.all(rms[f"noise_pt01_{ms}ms"] < noisy)
    assert np.all(rms["noise_finite_difference_2ms"] > 1.5 * rms["noise_finite_difference_4ms"])
    table = pagilla2001.noise_table(res)
    for label in ("PT01 observer", "dirty derivative", "finite difference"):
        assert table.count(label) == 2
    assert "0.07071" in table and "0.03536" in table


def test_checks_and_tables(res):
    cks = pagilla2001.checks(res)
    assert len(cks) == 10 and all(ok for _, ok in cks), [t for t, ok in cks if not ok]
    table = pagilla2001.paper_table(res)
    assert "about 0.01" in table and "about 0.015" in table and "within 0.2" in table
    assert "T = 2 ms" in pagilla2001.paper_table(res)
    assert "bound" in pagilla2001.transient_text(res)


def test_reproduce_pagilla2001_writes_the_report_and_figures(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["reproduce", "pagilla2001", "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert "the targets hold" in stdout and "FAIL" not in stdout
    for name in ("report.md", "paper_table.md", "noise_table.md", "transient.md", "pt01_A.npz", "pt01_B.npz", "passivity_4ms.npz", "passivity_2ms.npz", "pt01.toml"):
        assert (out / name).is_file(), name
    run = adaptarm.load_run(out / "pt01_A.npz")
    assert "qd_hat" in run and "qd" in run
    pytest.importorskip("matplotlib")
    import matplotlib.image

    for name in (
        "fig2_desired_motion.png",
        "fig3_position_errors.png",
        "fig4_velocity_estimation_errors.png",
        "fig5_torques.png",
        "fig6_parameter_estimates.png",
        "fig7_12_passivity_based.png",
        "observer_transient.png",
        "bounded_error.png",
        "noise_velocity_estimation.png",
    ):
        img = matplotlib.image.imread(out / name)
        assert img.shape[0] > 200 and img[..., :3].std() > 0.05, name


def test_module_examples_run_and_public_items_are_documented():
    result = doctest.testmod(pagilla2001, extraglobs={"np": np, "adaptarm": adaptarm}, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0
    for name in pagilla2001.__all__:
        obj = getattr(pagilla2001, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert (obj.__doc__ or "").strip(), name
