"""The simulator's Python API: scenarios (reading, validation with every mistake, changes, round
trips), runs (arrays with time first, metrics, certificate), runs that stop early keeping what was
logged, saving and loading, determinism by seed, batches (order, progress, errors, the GIL)."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import adaptarm

REPO = Path(__file__).resolve().parent.parent
KCO89_FILE = REPO / "scenarios" / "kco89.toml"


@pytest.fixture(scope="module")
def kco89() -> adaptarm.Scenario:
    return adaptarm.scenarios.load("kco89")


@pytest.fixture(scope="module")
def run(kco89) -> adaptarm.Run:
    return adaptarm.simulate(kco89)


def noisy(scenario: adaptarm.Scenario, seed: int) -> adaptarm.Scenario:
    """The KCO89 case sampled at 1 kHz with seeded encoder noise and quantisation."""
    return scenario.with_values(
        {"seed": seed, "sampling.mode": "sampled", "sensor.noise_std": 1e-4, "sensor.quantisation": 1e-5, "output.monitors": False}
    )


# ---------------------------------------------------------------------------------------------
# scenarios


def test_the_packaged_scenario_is_the_repository_file(kco89):
    assert adaptarm.scenarios.text("kco89") == KCO89_FILE.read_text()
    from_file = adaptarm.load_scenario(KCO89_FILE)
    assert from_file == adaptarm.Scenario.from_toml(KCO89_FILE.read_text(), base_dir=KCO89_FILE.parent)
    assert from_file.to_dict() == kco89.to_dict()
    assert adaptarm.scenarios.load("kelly1989") == kco89
    assert "kco89" in adaptarm.scenarios.names()
    with pytest.raises(KeyError, match="no built-in scenario 'nope'"):
        adaptarm.scenarios.load("nope")


def test_load_scenario_resolves_against_the_file(tmp_path):
    s = adaptarm.load_scenario(KCO89_FILE)
    assert Path(s.base_dir) == KCO89_FILE.parent
    assert s.name == "kco89" and s.duration == 2.0 and s.seed == 0
    assert "KCO89" in s.description
    assert repr(s) == "Scenario(name='kco89', robot='kco89', controller='kco89', adaptation='gradient', duration=2.0)"


def test_dict_and_toml_round_trips(kco89):
    d = kco89.to_dict()
    assert d["controller"]["kp"] == [400.0, 900.0] and d["sampling"]["integrator"] == "rk4"
    assert adaptarm.Scenario.from_dict(d, base_dir=kco89.base_dir) == kco89
    assert adaptarm.Scenario.from_toml(kco89.to_toml(), base_dir=kco89.base_dir) == kco89
    # numpy values are accepted
    d["controller"]["kp"] = np.array([400.0, 900.0])
    d["seed"] = np.int64(0)
    assert adaptarm.Scenario.from_dict(d, base_dir=kco89.base_dir) == kco89


def test_with_values_sets_removes_and_revalidates(kco89):
    s = kco89.with_values({"controller.lambda": 20, "adaptation.gamma": [0.1, 0.2, 0.3, 0.4], "initial.theta_hat": None})
    assert s.get("controller.lambda") == 20.0
    assert s.get("adaptation.gamma") == [0.1, 0.2, 0.3, 0.4]
    assert s.get("initial.theta_hat") is None and s.get("initial.qd") == [0.0, 0.0]
    assert kco89.get("controller.lambda") == 30.0  # unchanged
    assert s.get("no.such.field", "default") == "default"
    with pytest.raises(adaptarm.ScenarioError) as info:
        kco89.with_values({"controller.lambda": -1.0})
    assert [m.path for m in info.value.mistakes] == ["controller.lambda"]
    with pytest.raises(adaptarm.ScenarioError, match="a table"):
        kco89.with_values({"duration.x": 1.0})
    sweep = kco89.sweep("adaptation.gamma", [0.1, 0.4])
    assert [x.get("adaptation.gamma") for x in sweep] == [0.1, 0.4]


def test_every_mistake_is_reported_at_once():
    bad = {
        "duration": -2.0,
        "colour": "blue",
        "robot": {"kind": "kco89"},
        "controller": {"kind": "kco89", "kv": [40.0, 60.0, 1.0], "kp": [400.0, "900"], "lambda": 30.0},
        "adaptation": {"kind": "gradiant", "gamma": 0.2},
        "trajectory": {"kind": "quintic", "start": [0.0, 1.745]},
        "sampling": {"period": 0.0, "integrator": "rk4", "rtol": 1e-9},
    }
    with pytest.raises(adaptarm.ScenarioError) as info:
        adaptarm.Scenario.from_dict(bad)
    err = info.value
    assert isinstance(err, ValueError) and isinstance(err, adaptarm.AdaptarmError)
    paths = [m.path for m in err.mistakes]
    expected = {
        "duration",
        "colour",
        "controller.kp[1]",
        "adaptation.kind",
        "trajectory.goal",
        "trajectory.t1",
        "sampling.period",
        "sampling.rtol",
    }
    assert expected <= set(paths), paths
    message = str(err)
    assert f"the scenario has {len(paths)} mistakes" in message
    for m in err.mistakes:
        assert isinstance(m, adaptarm.Mistake)
        assert str(m) in message
        assert m.given and m.allowed
    kind = next(m for m in err.mistakes if m.path == "adaptation.kind")
    assert kind.given == '"gradiant"' and "gradient" in kind.allowed


def test_lengths_are_checked_against_the_robot(kco89):
    with pytest.raises(adaptarm.ScenarioError) as info:
        kco89.with_values({"controller.kv": [40.0, 60.0, 1.0], "initial.theta_hat": [0.0, 0.0]})
    assert sorted(m.path for m in info.value.mistakes) == ["controller.kv", "initial.theta_hat"]


def test_text_that_is_not_toml_and_files_that_do_not_exist(tmp_path):
    with pytest.raises(adaptarm.ScenarioError, match="not valid TOML") as info:
        adaptarm.Scenario.from_toml("duration = = 2")
    assert info.value.mistakes[0].allowed == "a valid TOML document"
    f = tmp_path / "broken.toml"
    f.write_text("[robot\nkind = 1")
    with pytest.raises(adaptarm.ScenarioError, match="broken.toml"):
        adaptarm.load_scenario(f)
    with pytest.raises(FileNotFoundError):
        adaptarm.load_scenario(tmp_path / "missing.toml")
    with pytest.raises(adaptarm.ScenarioError, match="a TOML value"):
        adaptarm.Scenario.from_dict({"duration": object()})
    with pytest.raises(TypeError):
        adaptarm.simulate(3.0)  # type: ignore[arg-type]
    looped: list = [1.0]
    looped.append(looped)
    with pytest.raises(adaptarm.ScenarioError, match="nested too deeply"):
        adaptarm.Scenario.from_dict({"duration": 1.0, "controller": {"kp": looped}})


# ---------------------------------------------------------------------------------------------
# runs


def test_arrays_have_time_along_the_first_axis(run):
    n, p, rows = 2, 4, 2001
    shapes = {
        "t": (rows,),
        "q": (rows, n),
        "qd": (rows, n),
        "q_ref": (rows, n),
        "qd_ref": (rows, n),
        "qdd_ref": (rows, n),
        "q_meas": (rows, n),
        "qd_hat": (rows, n),
        "tau": (rows, n),
        "tau_cmd": (rows, n),
        "v": (rows, n),
        "theta_hat": (rows, p),
        "controller_state": (rows, n),
        "h1_supply": (rows,),
        "h2_supply": (rows,),
        "v_norm2": (rows,),
        "storage": (rows,),
        "h_min_eig": (rows,),
        "lyapunov": (rows,),
    }
    for name, shape in shapes.items():
        a = getattr(run, name)
        assert a.shape == shape, name
        assert a.dtype == np.float64
        assert a is run[name]  # cached: one array per name
        assert not a.flags.writeable
        assert name in run
    assert run.adaptation_state.shape[0] == rows
    assert run.observer_state is None
    assert len(run) == rows and run.names[0] == "t" and set(shapes) <= set(run.names)
    assert set(run.arrays()) == set(run.names)
    np.testing.assert_allclose(np.diff(run.t), 1e-3, rtol=1e-9)
    with pytest.raises(KeyError, match="no array 'nope'"):
        run["nope"]
    assert run.joint_names == ["q1", "q2"] or len(run.joint_names) == 2
    assert len(run.parameter_names) == 4
    assert run.status == "completed" and run.stop_reason is None and run.stop_time is None
    assert run.info["control_steps"] == 2000 and run.info["plant_steps"] == 2000
    assert "kco89" in repr(run)


def test_metrics_and_certificate(run):
    m = run.metrics
    for key in ("rms_error", "peak_error", "rms_error_after", "peak_error_after", "settling_time", "torque_rms", "torque_peak"):
        assert len(m[key]) == 2, key
    e = run.q - run.q_ref
    np.testing.assert_allclose(m["peak_error"], np.abs(e).max(axis=0), rtol=1e-12)
    tau_rms = np.sqrt(np.trapezoid(run.tau**2, run.t, axis=0) / 2.0)
    np.testing.assert_allclose(m["torque_rms"], tau_rms, rtol=1e-9)
    np.testing.assert_allclose(m["parameter_error"], np.linalg.norm(run.theta_hat[-1] - run.theta_true), rtol=1e-12)
    c = run.certificate
    assert {"beta1", "beta2", "alpha", "mu2", "h1_passive", "h2_output_strictly_passive", "v_l2_bound", "lyapunov_nonincreasing", "text"} <= set(c)
    assert c["h1_passive"]["held"] and isinstance(c["text"], str)


def test_simulate_accepts_a_dict_or_a_path(kco89, run):
    a = adaptarm.simulate(KCO89_FILE)
    b = adaptarm.simulate(kco89.to_dict())
    np.testing.assert_array_equal(a.q, run.q)
    np.testing.assert_array_equal(b.q, run.q)


def test_divergence_raises_and_keeps_the_partial_run(kco89):
    with pytest.raises(adaptarm.SimulationError) as info:
        adaptarm.simulate(kco89.with_values({"adaptation.gamma": 1000.0}))
    err = info.value
    assert isinstance(err, ValueError)
    assert err.kind == "diverged" and err.index is None
    r = err.run
    assert r.status == "stopped" and r.stop_reason == "diverged"
    assert 0.0 < err.t < 2.0 and r.stop_time == err.t
    assert len(r) > 10 and r.t[-1] < err.t
    # everything logged up to the stop, with all arrays of the same length, and its metrics
    assert all(r[name].shape[0] == len(r) for name in r.names)
    assert np.isfinite(r.q).all()
    assert r.metrics is not None and r.certificate is not None
    assert f"{len(r)} rows logged" in str(err)


def test_nan_raises_and_keeps_the_partial_run(kco89, tmp_path):
    with pytest.raises(adaptarm.SimulationError) as info:
        adaptarm.simulate(kco89.with_values({"adaptation.gamma": 1000.0, "output.divergence_bound": 1e308}))
    err = info.value
    assert err.kind == "non_finite"
    assert err.run.status == "stopped" and len(err.run) > 10
    # a partial run saves and loads like any run
    err.run.save(tmp_path / "partial.npz")
    back = adaptarm.load_run(tmp_path / "partial.npz")
    assert back.status == "stopped" and len(back) == len(err.run)
    np.testing.assert_array_equal(back.q, err.run.q)


def test_save_and_load_round_trip(run, tmp_path):
    path = tmp_path / "sub" / "kco89.npz"
    run.save(path)
    back = adaptarm.load_run(path)
    assert back.names == run.names
    for name in run.names:
        a, b = run[name], back[name]
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), name  # bit for bit
    assert back.metrics == run.metrics
    assert back.certificate == run.certificate
    assert back.info == run.info
    assert back.scenario_toml == run.scenario_toml
    assert adaptarm.Scenario.from_toml(back.scenario_toml) == adaptarm.Scenario.from_toml(run.scenario_toml)
    # numpy reads it without adaptarm
    with np.load(path) as z:
        np.testing.assert_array_equal(z["theta_hat"], run.theta_hat)
        meta = json.loads(z["metadata"].tobytes())
        assert meta["format"] == "adaptarm-run" and meta["metrics"] == run.metrics
        assert "[controller]" in z["scenario"].tobytes().decode()


def test_load_run_rejects_other_files(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.arange(3.0))
    with pytest.raises(ValueError):
        adaptarm.load_run(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError):
        adaptarm.load_run(tmp_path / "junk.npz")
    with pytest.raises(FileNotFoundError):
        adaptarm.load_run(tmp_path / "missing.npz")


# ---------------------------------------------------------------------------------------------
# determinism and batches


def test_the_same_seed_gives_the_same_run_bit_for_bit(kco89):
    a = adaptarm.simulate(noisy(kco89, 7))
    b = adaptarm.simulate(noisy(kco89, 7))
    batch = adaptarm.simulate_batch([noisy(kco89, 7), noisy(kco89, 8), noisy(kco89, 7)])
    for other in (b, batch[0], batch[2]):
        for name in a.names:
            assert a[name].tobytes() == other[name].tobytes(), name
        assert a.metrics == other.metrics
    # the noise is real: another seed gives another run
    assert not np.array_equal(a.q_meas, batch[1].q_meas)
    assert np.abs(a.q_meas - a.q).max() > 1e-5


def test_batch_runs_in_input_order_and_equal_single_runs(kco89, tmp_path):
    gammas = [0.05, 0.1, 0.2, 0.4]
    scenarios = kco89.sweep("adaptation.gamma", gammas)
    runs = adaptarm.simulate_batch(scenarios)
    assert len(runs) == len(gammas)
    for i, (s, r) in enumerate(zip(scenarios, runs)):
        single = adaptarm.simulate(s)
        assert r.theta_hat.tobytes() == single.theta_hat.tobytes()
        # a batch run's metadata and scenario text are made when asked for: the same as the
        # run alone's, and saved and read back as they are
        assert r.scenario_toml == single.scenario_toml == s.to_toml()
        assert r.metrics == single.metrics and r.certificate == single.certificate
        info, alone = dict(r.info), dict(single.info)
        assert info.pop("lanes") >= 1 and alone.pop("lanes") == 1
        assert info == alone
        r.save(tmp_path / f"{i}.npz")
        back = adaptarm.load_run(tmp_path / f"{i}.npz")
        assert back.scenario_toml == r.scenario_toml and back.info == r.info and back.metrics == r.metrics
    assert len({r.theta_hat.tobytes() for r in runs}) == len(gammas)
    assert adaptarm.simulate_batch([]) == []


def _cpu_has_simd_lanes() -> bool:
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return " avx2" in flags or " avx512f" in flags


def test_a_batch_of_one_structure_runs_in_simd_lanes_and_equals_single_runs(kco89):
    """Varied gains, estimates and true parameters share SIMD lanes; every array is the single
    run's bit for bit; a run of another structure (sampled) runs alone in the same batch."""
    base = kco89.with_values({"duration": 0.5})
    scenarios = [
        base.with_values(
            {
                "controller.kv": [40.0 + i, 60.0 - i],
                "controller.kp": [400.0 + 9 * i, 900.0 - 5 * i],
                "adaptation.gamma": 0.1 + 0.03 * i,
                "initial.theta_hat": [0.01 * i, 0.0, 0.002 * i, 0.03],
                "robot.parameters": [0.15 * (1 + 0.01 * i), 0.04, 0.03, 0.025],
            }
        )
        for i in range(11)
    ]
    scenarios.append(base.with_values({"sampling.mode": "sampled"}))
    runs = adaptarm.simulate_batch(scenarios)
    for s, r in zip(scenarios, runs):
        single = adaptarm.simulate(s)
        assert single.info["lanes"] == 1
        for name in single.names:
            assert r[name].tobytes() == single[name].tobytes(), name
        assert r.metrics == single.metrics
    assert runs[-1].info["lanes"] == 1
    if _cpu_has_simd_lanes():
        assert all(r.info["lanes"] in (4, 8) for r in runs[:-1])
    assert len({r.theta_hat.tobytes() for r in runs}) == len(runs)


def test_batch_progress_reaches_the_total(kco89):
    calls: list[tuple[int, int]] = []
    runs = adaptarm.simulate_batch([kco89] * 40, progress=lambda done, total: calls.append((done, total)))
    assert len(runs) == 40
    assert calls and calls[-1] == (40, 40)
    assert all(total == 40 for _, total in calls)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)


def test_an_exception_from_the_final_batch_report_carries_every_run(kco89):
    bad = kco89.with_values({"adaptation.gamma": 1000.0})

    def boom(done: int, total: int) -> None:
        if done == total:
            raise RuntimeError("at the end")

    with pytest.raises(RuntimeError, match="at the end") as info:
        adaptarm.simulate_batch([kco89, bad, kco89], progress=boom)
    runs = info.value.runs
    expected = adaptarm.simulate_batch([kco89, bad, kco89], errors="return")
    assert len(runs) == 3 and isinstance(runs[0], adaptarm.Run) and isinstance(runs[2], adaptarm.Run)
    assert isinstance(runs[1], adaptarm.SimulationError) and runs[1].kind == "diverged" and runs[1].index == 1
    for got, want in [(runs[0], expected[0]), (runs[2], expected[2]), (runs[1].run, expected[1].run)]:
        assert got.q.tobytes() == want.q.tobytes() and got.theta_hat.tobytes() == want.theta_hat.tobytes()


def test_batch_errors_raise_or_return(kco89):
    good, bad = kco89, kco89.with_values({"adaptation.gamma": 1000.0})
    with pytest.raises(adaptarm.SimulationError) as info:
        adaptarm.simulate_batch([good, bad, good])
    assert info.value.index == 1 and info.value.kind == "diverged"
    out = adaptarm.simulate_batch([good, bad, good], errors="return")
    assert isinstance(out[0], adaptarm.Run) and isinstance(out[2], adaptarm.Run)
    assert isinstance(out[1], adaptarm.SimulationError) and out[1].index == 1 and out[1].run.status == "stopped"
    with pytest.raises(adaptarm.OptionError):
        adaptarm.simulate_batch([good], errors="ignore")  # type: ignore[call-overload]
    with pytest.raises(adaptarm.ScenarioError):
        adaptarm.simulate_batch([good, {"duration": 1.0}])


def test_the_gil_is_released_during_a_batch(kco89):
    """While a batch runs in another thread, this thread keeps running Python code."""
    scenarios = [kco89.with_values({"output.decimation": 100})] * 400
    t0 = time.perf_counter()
    adaptarm.simulate_batch(scenarios[:40])
    expected = (time.perf_counter() - t0) * 10  # about how long 400 runs take
    done = threading.Event()
    worker = threading.Thread(target=lambda: (adaptarm.simulate_batch(scenarios), done.set()))
    ticks, gaps, last = 0, [], time.perf_counter()
    worker.start()
    while not done.is_set():
        now = time.perf_counter()
        gaps.append(now - last)
        last = now
        ticks += 1
    worker.join()
    assert ticks > 100, ticks
    if expected > 0.2:  # a meaningful comparison only when the batch takes a while
        assert max(gaps) < 0.5 * expected, (max(gaps), expected)


def test_ctrl_c_stops_a_batch_early(kco89):
    import _thread

    # 20,000 runs of 20 s (4e8 plant steps: about 13 s in lanes on two cores, 2026-12-17), so
    # that the interrupt at 0.3 s comes well inside the batch however fast the lanes get (the
    # 2-s runs this test used before took 1.3 s by then)
    s = kco89.with_values({"duration": 20.0, "output.decimation": 20000, "output.monitors": False})
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt) as info:
        adaptarm.simulate_batch([s] * 20000)
    timer.join()
    assert time.perf_counter() - t0 < 3.0
    # what was done comes with the exception: completed runs, runs cut short as "cancelled" (with
    # their partial logs) and None for runs never started, in input order
    runs = info.value.runs
    assert len(runs) == 20000
    completed = [r for r in runs if isinstance(r, adaptarm.Run)]
    stopped = [r for r in runs if isinstance(r, adaptarm.SimulationError)]
    assert completed or stopped, "something had run by the interrupt"
    assert all(r.status == "completed" for r in completed)
    assert all(r.kind == "cancelled" and r.run.stop_reason == "cancelled" for r in stopped)
    assert sum(r is None for r in runs) > 0
    if completed:
        alone = adaptarm.simulate(s)
        assert completed[0].q.tobytes() == alone.q.tobytes()


def test_simulate_reports_the_fraction_done_of_a_long_run():
    # 3,000 s of the KCO89 case at 1 kHz: long enough to be seen several times at ten reports a
    # second (about 0.6 s in the lane code on the AMD machine of 2026-12-17; 600 s, which this
    # test used before, ran in under the first report's 0.1 s once the lane code's sin/cos was fused)
    s = adaptarm.scenarios.load("kco89").with_values({"duration": 3000.0, "output.monitors": False, "output.decimation": 100000})
    seen: list[float] = []
    run = adaptarm.simulate(s, progress=seen.append)
    assert run.status == "completed"
    assert seen[-1] == 1.0
    assert all(0.0 <= f <= 1.0 for f in seen)
    assert all(a <= b for a, b in zip(seen, seen[1:])), "progress never goes back"
    assert len(seen) >= 2 and seen[0] < 1.0, seen
    # without a callback the run is the same, bit for bit
    plain = adaptarm.simulate(s)
    assert np.array_equal(plain.q, run.q) and np.array_equal(plain.theta_hat, run.theta_hat)


def test_an_exception_in_the_progress_callback_is_raised():
    # 6,000 s (about 1.5 s of work in the lane code on the AMD machine of 2026-12-17): the first
    # report (after about 100 ms) comes well inside it; a 600-s run finished before it on CI
    s = adaptarm.scenarios.load("kco89").with_values({"duration": 6000.0, "output.monitors": False, "output.decimation": 100000})

    def boom(fraction: float) -> None:
        raise RuntimeError("stop")

    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="stop") as info:
        adaptarm.simulate(s, progress=boom)
    # the run stopped at its first report (after about 100 ms), not after its 6,000 s, and what it
    # had logged comes with the exception
    assert time.perf_counter() - t0 < 2.0
    run = info.value.run
    assert run.status == "stopped" and run.stop_reason == "cancelled"
    assert 0.0 < run.stop_time < 6000.0


def test_an_exception_from_the_final_report_carries_the_completed_run(kco89):
    def boom(fraction: float) -> None:
        if fraction == 1.0:
            raise RuntimeError("at the end")

    with pytest.raises(RuntimeError, match="at the end") as info:
        adaptarm.simulate(kco89, progress=boom)
    run = info.value.run
    assert run.status == "completed"
    plain = adaptarm.simulate(kco89)
    assert run.q.tobytes() == plain.q.tobytes() and run.theta_hat.tobytes() == plain.theta_hat.tobytes()


def test_ctrl_c_stops_a_long_run_and_keeps_what_it_logged():
    import _thread

    # 50,000 s at 1 kHz, no progress callback: long enough (5e7 steps, about 14 s in the lane
    # code on the AMD machine of 2026-12-17) that the interrupt at 0.3 s comes well inside it
    s = adaptarm.scenarios.load("kco89").with_values({"duration": 50000.0, "output.monitors": False, "output.decimation": 1000})
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt) as info:
        adaptarm.simulate(s)
    timer.join()
    assert time.perf_counter() - t0 < 2.0
    run = info.value.run
    assert run.status == "stopped" and run.stop_reason == "cancelled"
    # every row up to the stop, on the decimated grid, and a state that is the same run's
    assert 0 < run.t.size < 50001 and np.allclose(np.diff(run.t), 1.0)
    assert np.isfinite(run.q).all() and abs(run.q[-1, 0] - 1.0) < 1e-3


def _forked_run(_: int) -> list[float]:
    r = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
    watched = adaptarm.simulate(adaptarm.scenarios.load("kco89"), progress=lambda f: None)
    assert watched.q.tobytes() == r.q.tobytes()
    return r.q[-1].tolist()


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_forked_processes_run_the_same_runs_after_a_batch(kco89):
    # the module allocates through mimalloc (crates/python/src/lib.rs): a process forked after a
    # batch (whose threads allocated) still runs, on its own thread and on a watched one, and
    # gives the same bits
    import multiprocessing

    runs = adaptarm.simulate_batch([kco89] * 8)
    with multiprocessing.get_context("fork").Pool(2) as pool:
        out = pool.map(_forked_run, range(4))
    assert all(o == runs[0].q[-1].tolist() for o in out)
    assert adaptarm.simulate_batch([kco89] * 8)[0].q.tobytes() == runs[0].q.tobytes()
