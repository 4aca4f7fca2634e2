"""adaptarm against its peers, side by side in one process, printing ratios (issue 3, part 7).

(a) The KCO89 2-s case (SPEC.md section 2) with RK4 at 1 kHz: adaptarm (`adaptarm.simulate` of
    the scenario file, everything logged, monitors and metrics on) against the same closed loop
    as a plain numpy RK4 loop (``tests/kco89_reference.simulate_rk4``), and against scipy's
    ``solve_ivp`` (default RK45, output on the same 1 ms grid) with its ``rtol`` tuned so that its
    final-state error against the DOP853 reference (rtol = atol = 1e-12) matches adaptarm RK4's.
(b) A Panda (example-robot-data, fingers locked) Slotine-Li closed loop at 1 kHz with one RK4
    plant step per control step (controller sampled with a zero-order hold): adaptarm's time per
    control step, against a loop written here with Pinocchio and numpy: the Slotine-Li torque
    ``H^ qdd_r + C^ qd_r + G^ - K_D s`` from ``pin.crba``, ``pin.computeCoriolisMatrix`` and
    ``pin.computeGeneralizedGravity`` on the 30 %-off model, the plant by ``pin.aba`` under RK4.
    The peer does not adapt (Pinocchio has no Slotine-Li regressor); adaptarm is timed both
    adapting (gradient law on the base parameters) and with the same fixed-parameter law
    (``passivity_based``), and the latter's trajectory is checked against the peer's.
(s) One step of the controller alone for the Panda (`adaptarm.Controller.step`: Slotine-Li,
    gradient law on the base parameters, numpy arrays in), against the same law written in numpy
    on Pinocchio's ``computeJointTorqueRegressor`` (standard parameters; the loop a user would
    write without adaptarm).
(c) A batch of 10,000 KCO89 runs with varied gains over all cores (``simulate_batch``): plant
    steps per second, with the runs stepped together in SIMD lanes (issue 11; ``run.info["lanes"]``
    is the lane width, 8 with AVX-512), against the 4e7 target. One KCO89 run against the
    hand-fused floor is timed on the Rust side: ``cargo run --release -p adaptarm-sim --example
    lanes_timing``.
(d) Batched dynamics calls on the Panda (9 joints, fingers free): ``rnea``, ``forward_dynamics``,
    ``mass_matrix``, ``regressor`` and the base regressor on ``(N, 9)`` arrays, N = 1000, per row,
    against a Python loop calling them one row at a time (``out[k] = f(q[k], ...)``).

Frames (issue 8, part 5): the Panda's end-effector (``panda_hand``) Jacobian, ``Robot.frame_jacobian``
against ``pin.computeJointJacobians`` + ``pin.getFrameJacobian``, and its bias acceleration,
``Robot.frame_bias_acceleration`` against ``pin.forwardKinematics(q, v, 0)`` +
``pin.getFrameClassicalAcceleration``, per call from Python, numpy arrays in.

(m) The Panda case of (b) (adapting) with MuJoCo as the plant (``plant.engine = "mujoco"``, RK4 and
    semi-implicit Euler at the same 1 ms step), per control step beside adaptarm's own plant, with
    MuJoCo's own ``mj_step`` and a plain Python loop of `adaptarm.Controller` and
    `adaptarm.mujoco_plant.MujocoArm` (``examples/mujoco_loop.py``'s loop) beside them.
(p) The Panda, many runs at once (issue 11): Pinocchio's ``abaInParallel`` (forward dynamics of
    2,000 states over the cores) and MuJoCo's ``rollout`` (2,000 open-loop RK4 trajectories of 100
    steps), beside adaptarm's ``simulate_batch`` of 2,000 closed-loop Panda Slotine-Li runs of
    (b)'s case (adapting, 1 kHz, RK4, 0.1 s, gains, estimates and initial states varied), stepped
    in SIMD lanes: control steps per second (wall and per CPU second) against the 1e6 target.

Every figure is the best of ``--repeat`` repetitions (the machine is shared).

    python3 benches/compare_peers.py [--repeat 5] [--quick] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any, Callable

# every loop measured here is single-threaded on arrays of a few entries, where BLAS never
# threads; OpenBLAS's idle worker threads would still spin on the second core after each call,
# taking it from the loop being timed (`perf` showed blas_thread_server busy while adaptarm ran;
# the numpy peer itself is no slower with one thread)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import adaptarm  # noqa: E402
import kco89_reference as ref  # noqa: E402
from sim_cases import PANDA_AMPLITUDE, PANDA_FINGERS, PANDA_KD, PANDA_OFFSET, panda_scenario  # noqa: E402

TARGETS = {"numpy": 1000.0, "solve_ivp": 200.0, "panda_us": 5.0, "batch_steps_per_s": 4e7, "stack_step_us": 4.0, "batched_calls_ratio": 5.0, "panda_batch_control_steps_per_s": 1e6}


def best_of(f: Callable[[], Any], repeat: int, inner: int = 1) -> tuple[float, Any]:
    """The best wall time of `repeat` repetitions of `inner` calls (per call), and the last result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(inner):
            out = f()
        best = min(best, (time.perf_counter() - t) / inner)
    return best, out


def machine() -> dict[str, Any]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import scipy

    try:
        import pinocchio

        pin_version = pinocchio.__version__
    except ImportError:
        pin_version = "not installed"
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": os.getloadavg(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pinocchio": pin_version,
        "adaptarm": adaptarm.__version__,
        "platform": platform.platform(),
    }


# ---------------------------------------------------------------------------------------------
# (a) KCO89 case


def kco89_case(repeat: int) -> dict[str, Any]:
    from scipy.integrate import solve_ivp

    s = adaptarm.scenarios.load("kco89")
    t_ad, run = best_of(lambda: adaptarm.simulate(s), repeat, inner=20)
    s_lean = s.with_values({"output.monitors": False, "output.decimation": 2000})
    t_lean, _ = best_of(lambda: adaptarm.simulate(s_lean), repeat, inner=20)
    t_np, (_, x_np) = best_of(ref.simulate_rk4, max(2, repeat // 2))

    grid = run.t
    x_ref = ref.reference(grid)
    x_ad = np.hstack([run.q, run.qd, run.controller_state, run.theta_hat])
    err_ad = float(np.abs(x_ad[-1] - x_ref[-1]).max())
    err_ad_all = float(np.abs(x_ad - x_ref).max())
    err_np = float(np.abs(x_np[-1] - x_ref[-1]).max())

    def ivp(rtol: float) -> Any:
        return solve_ivp(ref.rhs, (0.0, ref.DURATION), ref.initial_state(), rtol=rtol, atol=rtol * 1e-3, t_eval=grid)

    # the largest rtol (on a 1/4-decade grid) whose final-state error is at most adaptarm's
    chosen, err_ivp = None, None
    for rtol in 10.0 ** -np.arange(3.0, 13.01, 0.25):
        sol = ivp(rtol)
        e = float(np.abs(sol.y[:, -1] - x_ref[-1]).max())
        if sol.success and e <= err_ad:
            chosen, err_ivp = float(rtol), e
            break
    if chosen is None:
        raise RuntimeError("solve_ivp did not reach adaptarm's accuracy")
    t_ivp, sol = best_of(lambda: ivp(chosen), max(2, repeat // 2))
    return {
        "adaptarm_s": t_ad,
        "adaptarm_lean_s": t_lean,
        "numpy_rk4_s": t_np,
        "solve_ivp_s": t_ivp,
        "solve_ivp_rtol": chosen,
        "solve_ivp_nfev": int(sol.nfev),
        "final_error_adaptarm": err_ad,
        "max_error_adaptarm": err_ad_all,
        "final_error_numpy": err_np,
        "final_error_solve_ivp": err_ivp,
        "ratio_numpy": t_np / t_ad,
        "ratio_solve_ivp": t_ivp / t_ad,
        "rk4_steps": int(run.info["plant_steps"]),
        "evaluations": int(run.info["evaluations"]),
    }


# ---------------------------------------------------------------------------------------------
# (b) Panda Slotine-Li at 1 kHz


def pinocchio_loop(urdf: Path, steps: int, dt: float = 1e-3, scale: float = 1.3) -> tuple[np.ndarray, np.ndarray]:
    """The Slotine-Li law with fixed (scaled) parameters on the Panda, plant by pin.aba under RK4,
    controller sampled every `dt` with a zero-order hold. Returns the logged q and tau."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(urdf))
    lock = [full.getJointId(name) for name in PANDA_FINGERS]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    model_hat = model.copy()
    for i in range(1, model_hat.njoints):
        y = model_hat.inertias[i]
        model_hat.inertias[i] = pin.Inertia(scale * y.mass, y.lever.copy(), scale * y.inertia)
    data, data_hat = model.createData(), model_hat.createData()
    n = model.nv
    lam = np.full(n, 10.0)
    kd = np.array(PANDA_KD)
    from sim_cases import PANDA_AMPLITUDE, PANDA_FREQUENCY, PANDA_OFFSET, PANDA_PHASE

    off, amp = np.array(PANDA_OFFSET), np.array(PANDA_AMPLITUDE)
    w = 2 * np.pi * PANDA_FREQUENCY

    def desired(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = w * t + PANDA_PHASE
        return off + amp * np.sin(a), amp * w * np.cos(a), -amp * w * w * np.sin(a)

    q, qd, _ = desired(0.0)
    q, qd = q.copy(), qd.copy()
    q_log = np.empty((steps + 1, n))
    tau_log = np.empty((steps + 1, n))
    for k in range(steps + 1):
        t = k * dt
        q_d, qd_d, qdd_d = desired(t)
        e, ed = q - q_d, qd - qd_d
        qd_r = qd_d - lam * e
        qdd_r = qdd_d - lam * ed
        s = qd - qd_r
        m = pin.crba(model_hat, data_hat, q)
        m = np.triu(m) + np.triu(m, 1).T
        c = pin.computeCoriolisMatrix(model_hat, data_hat, q, qd)
        g = pin.computeGeneralizedGravity(model_hat, data_hat, q)
        tau = m @ qdd_r + c @ qd_r + g - kd * s
        q_log[k], tau_log[k] = q, tau
        if k == steps:
            break
        k1q, k1v = qd, pin.aba(model, data, q, qd, tau)
        k2q, k2v = qd + 0.5 * dt * k1v, pin.aba(model, data, q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, tau)
        k3q, k3v = qd + 0.5 * dt * k2v, pin.aba(model, data, q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, tau)
        k4q, k4v = qd + dt * k3v, pin.aba(model, data, q + dt * k3q, qd + dt * k3v, tau)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q_log, tau_log


def panda_case(repeat: int, duration: float) -> dict[str, Any] | None:
    try:
        import pinocchio  # noqa: F401
        from conftest import robots_dir
    except ImportError:
        return None
    urdf = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
    steps = int(round(duration / 1e-3))
    lean = {"output": {"decimation": 1, "monitors": False, "metrics_after": 0.0}, "sampling": {"mode": "sampled"}}
    adaptive = adaptarm.Scenario.from_dict(panda_scenario(urdf, "slotine_li", duration=duration, **lean))
    fixed = adaptarm.Scenario.from_dict(panda_scenario(urdf, "passivity_based", duration=duration, **lean))
    continuous = adaptive.with_values({"sampling.mode": "continuous"})
    out: dict[str, Any] = {"steps": steps}
    for key, sc in (("adaptive", adaptive), ("fixed", fixed), ("adaptive_continuous", continuous)):
        # per control step: the cost of the steps alone (a run of 10 steps gives the set-up:
        # loading nothing, but building the controller's base-parameter model and the log)
        short = sc.with_values({"duration": 0.01})
        t_short, _ = best_of(lambda short=short: adaptarm.simulate(short), repeat)
        t, run = best_of(lambda sc=sc: adaptarm.simulate(sc), repeat)
        out[f"adaptarm_{key}_setup_ms"] = t_short * 1e3
        out[f"adaptarm_{key}_us_per_step"] = (t - t_short) / (run.info["control_steps"] - 10) * 1e6
        out[f"adaptarm_{key}_us_per_step_with_setup"] = t / run.info["control_steps"] * 1e6
        out[f"run_{key}"] = run
    t_pin, (q_pin, tau_pin) = best_of(lambda: pinocchio_loop(urdf, steps), max(2, repeat // 2))
    out["pinocchio_us_per_step"] = t_pin / steps * 1e6
    run = out.pop("run_fixed")
    out["agreement_q"] = float(np.abs(run.q - q_pin).max())
    out["agreement_tau"] = float(np.abs(run.tau - tau_pin).max())
    out.pop("run_adaptive")
    out.pop("run_adaptive_continuous")
    out["ratio_adaptive"] = out["pinocchio_us_per_step"] / out["adaptarm_adaptive_us_per_step"]
    out["ratio_fixed"] = out["pinocchio_us_per_step"] / out["adaptarm_fixed_us_per_step"]
    return out


# ---------------------------------------------------------------------------------------------
# (s) the controller stack alone


def stack_case(repeat: int, steps: int = 2000) -> dict[str, Any] | None:
    try:
        import pinocchio as pin
        from conftest import robots_dir
    except ImportError:
        return None
    urdf = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
    s = adaptarm.Scenario.from_dict(panda_scenario(urdf, "slotine_li", duration=1.0, sampling={"mode": "sampled"}))
    traj = s.trajectory()
    times = np.arange(steps) * 1e-3
    q_d, qd_d, qdd_d = traj(times)
    rng = np.random.default_rng(0)
    qs = q_d + 0.01 * rng.standard_normal(q_d.shape)
    qds = qd_d + 0.01 * rng.standard_normal(qd_d.shape)

    def adaptarm_steps() -> np.ndarray:
        ctrl = adaptarm.Controller.from_scenario(s)
        step = ctrl.step
        for k in range(steps):
            tau = step(times[k], qs[k], qds[k])
        return tau

    # the same law on Pinocchio: tau = Y(q, qd, qd_r, qdd_r) theta^ - K_D s, theta^' = -Gamma Y^T s
    full = pin.buildModelFromUrdf(str(urdf))
    ids = [full.getJointId(j) for j in PANDA_FINGERS]
    model = pin.buildReducedModel(full, ids, pin.neutral(full))
    data = model.createData()
    lam, kd, gamma = 10.0, np.array(PANDA_KD), 0.5
    theta0 = 1.3 * np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])

    def pinocchio_steps() -> np.ndarray:
        theta = theta0.copy()
        tau = np.zeros(7)
        for k in range(steps):
            # the desired motion precomputed (the peer is not charged for it)
            e, ed = qs[k] - q_d[k], qds[k] - qd_d[k]
            qd_r = qd_d[k] - lam * e
            qdd_r = qdd_d[k] - lam * ed
            s_ = qds[k] - qd_r
            y = pin.computeJointTorqueRegressor(model, data, qs[k], qds[k], qdd_r)
            tau = y @ theta - kd * s_
            theta -= 1e-3 * gamma * (y.T @ s_)
        return tau

    t_a, _ = best_of(adaptarm_steps, repeat)
    t_p, _ = best_of(pinocchio_steps, max(2, repeat // 2))
    return {"steps": steps, "adaptarm_us_per_step": t_a / steps * 1e6, "pinocchio_numpy_us_per_step": t_p / steps * 1e6, "ratio": t_p / t_a}


# ---------------------------------------------------------------------------------------------
# (c) batch


def batch_case(repeat: int, runs: int) -> dict[str, Any]:
    base = adaptarm.scenarios.load("kco89").with_values({"output.monitors": False, "output.decimation": 2000})
    side = int(np.ceil(np.sqrt(runs)))
    t0 = time.perf_counter()
    scenarios = []
    for i in range(runs):
        k1 = 15.0 + 10.0 * (i % side) / side
        k2 = 25.0 + 10.0 * (i // side) / side
        scenarios.append(base.with_values({"controller.kv": [2 * k1, 2 * k2], "controller.kp": [k1 * k1, k2 * k2]}))
    setup = time.perf_counter() - t0
    cpu = float("inf")
    best = float("inf")
    results = []
    for _ in range(max(1, repeat)):
        c0, w0 = time.process_time(), time.perf_counter()
        out = adaptarm.simulate_batch(scenarios)
        c1, w1 = time.process_time(), time.perf_counter()
        if w1 - w0 < best:
            best, cpu, results = w1 - w0, c1 - c0, out
    t = best
    steps = sum(r.info["plant_steps"] for r in results)
    finals = np.array([r.q[-1] for r in results])
    return {
        "runs": runs,
        "plant_steps": steps,
        "wall_s": t,
        "plant_steps_per_s": steps / t,
        "runs_per_s": runs / t,
        "scenario_setup_s": setup,
        "all_completed": all(r.status == "completed" for r in results),
        "final_q_spread": float(np.ptp(finals[:, 0])),
        "runs_in_lanes": sum(1 for r in results if r.info["lanes"] > 1),
        "lane_width": max(r.info["lanes"] for r in results),
        "cpu_s": cpu,
    }


# ---------------------------------------------------------------------------------------------
# (e) the Christoffel matrix alone


def coriolis_case(repeat: int, inner: int = 20000) -> dict[str, Any] | None:
    """`Robot.coriolis_matrix` against `pin.computeCoriolisMatrix` on the Panda, 9 joints (fingers
    free) and 7 (fingers fixed: in the URDF text for adaptarm, `buildReducedModel` for Pinocchio),
    numpy arrays in, a new array out on both sides, the two timed in alternation; the two matrices
    are checked to agree."""
    try:
        import pinocchio as pin
        from conftest import robots_dir
    except ImportError:
        return None
    urdf = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
    text = urdf.read_text()
    full = pin.buildModelFromUrdf(str(urdf))
    out: dict[str, Any] = {}
    for dof in (9, 7):
        if dof == 9:
            robot, model = adaptarm.Robot.from_urdf(urdf), full
        else:
            fixed = text
            for name in PANDA_FINGERS:
                fixed = fixed.replace(f'<joint name="{name}" type="prismatic">', f'<joint name="{name}" type="fixed">')
            robot = adaptarm.Robot.from_urdf_string(fixed)
            lock = [full.getJointId(name) for name in PANDA_FINGERS]
            model = pin.buildReducedModel(full, lock, pin.neutral(full))
        data = model.createData()
        assert robot.dof == model.nv == dof
        rng = np.random.default_rng(dof)
        q = rng.uniform(-1.0, 1.0, dof)
        qd = rng.uniform(-1.0, 1.0, dof)
        # the two interleaved, repetition by repetition, so that both see the same machine
        t_ad = t_pin = float("inf")
        for _ in range(repeat):
            t, c_ad = best_of(lambda robot=robot: robot.coriolis_matrix(q, qd), 1, inner)
            t_ad = min(t_ad, t)
            t, c_pin = best_of(lambda model=model, data=data: pin.computeCoriolisMatrix(model, data, q, qd), 1, inner)
            t_pin = min(t_pin, t)
        out[f"adaptarm_{dof}_us"] = t_ad * 1e6
        out[f"pinocchio_{dof}_us"] = t_pin * 1e6
        out[f"ratio_{dof}"] = t_pin / t_ad
        out[f"agreement_{dof}"] = float(np.abs(c_ad - c_pin).max())
    return out


# ---------------------------------------------------------------------------------------------
# frames


def frames_case(repeat: int) -> dict[str, Any] | None:
    """Times the Panda hand's frame Jacobian and bias acceleration against Pinocchio's, side by
    side, and prints the section. None (and a note) without pinocchio / example-robot-data."""
    try:
        import pinocchio as pin
        from conftest import robots_dir
    except ImportError:
        print("\nframes: skipped, pinocchio / example-robot-data not installed")
        return None
    urdf = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
    robot = adaptarm.Robot.from_urdf(urdf)
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    frame, fid = robot.frame_id("panda_hand"), model.getFrameId("panda_hand")
    order = np.array([model.joints[model.getJointId(n)].idx_v for n in robot.joint_names])
    rng = np.random.default_rng(5)
    q, qd = rng.uniform(-1, 1, robot.dof), rng.uniform(-1, 1, robot.dof)
    qp, vp = np.zeros(model.nq), np.zeros(model.nv)
    qp[order], vp[order] = q, qd
    zero = np.zeros(model.nv)
    world, lwa = pin.ReferenceFrame.WORLD, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def pin_jacobian() -> np.ndarray:
        pin.computeJointJacobians(model, data, qp)
        return pin.getFrameJacobian(model, data, fid, world)

    def pin_bias() -> np.ndarray:
        pin.forwardKinematics(model, data, qp, vp, zero)
        return pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector

    calls: dict[str, Callable[[], Any]] = {
        "adaptarm_jacobian_us": lambda: robot.frame_jacobian(q, frame, "world"),
        "adaptarm_jacobian_by_name_us": lambda: robot.frame_jacobian(q, "panda_hand", "world"),
        "pinocchio_jacobian_us": pin_jacobian,
        "adaptarm_bias_us": lambda: robot.frame_bias_acceleration(q, qd, frame),
        "pinocchio_bias_us": pin_bias,
    }
    # interleaved rounds, so that both sides of a ratio see the same load on a shared machine
    out: dict[str, Any] = {"dof": robot.dof, **{key: float("inf") for key in calls}}
    for _ in range(3 * repeat):
        for key, f in calls.items():
            t, _ = best_of(f, 1, 2000)
            out[key] = min(out[key], t * 1e6)
    out["agreement_jacobian"] = float(np.abs(robot.frame_jacobian(q, frame, "world") - np.asarray(pin_jacobian())[:, order]).max())
    out["agreement_bias"] = float(np.abs(robot.frame_bias_acceleration(q, qd, frame) - pin_bias()).max())
    out["ratio_jacobian"] = out["pinocchio_jacobian_us"] / out["adaptarm_jacobian_us"]
    out["ratio_bias"] = out["pinocchio_bias_us"] / out["adaptarm_bias_us"]
    print(f"\nframes: Panda ({robot.dof} joints) panda_hand, per call from Python, numpy arrays in")
    print(f"    Robot.frame_jacobian(q, index, 'world')        {out['adaptarm_jacobian_us']:6.2f} us  (by name {out['adaptarm_jacobian_by_name_us']:.2f} us)")
    print(f"    computeJointJacobians + getFrameJacobian(WORLD)  {out['pinocchio_jacobian_us']:6.2f} us   ratio {out['ratio_jacobian']:.2f} x, max |diff| {out['agreement_jacobian']:.1e}")
    print(f"    Robot.frame_bias_acceleration(q, qd, index)      {out['adaptarm_bias_us']:6.2f} us")
    print(f"    forwardKinematics(q, v, 0) + getFrameClassicalAcceleration(LWA)  {out['pinocchio_bias_us']:6.2f} us   ratio {out['ratio_bias']:.2f} x, max |diff| {out['agreement_bias']:.1e}")
    return out


# ---------------------------------------------------------------------------------------------
# (d) batched calls


def batched_calls_case(repeat: int, rows: int = 1000) -> dict[str, Any] | None:
    """Per-row time of each batched call on `rows` random Panda states, over the cores and (a
    batch of 128 rows, which runs on the calling thread) on one, against a Python loop of one
    call per row; and that the two give the same numbers."""
    try:
        sys.path.insert(0, str(HERE.parent / "tests"))
        from conftest import robots_dir

        arm = adaptarm.Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf")
    except (ImportError, FileNotFoundError):
        return None
    base = arm.base_parameters()
    rng = np.random.default_rng(0)
    q, qd, qdd, x = rng.uniform(-1.5, 1.5, (4, rows, arm.dof))
    tau = arm.rnea(q, qd, qdd)
    calls = {
        "rnea": (arm.rnea, (q, qd, qdd)),
        "forward_dynamics": (arm.forward_dynamics, (q, qd, tau)),
        "mass_matrix": (arm.mass_matrix, (q,)),
        "regressor": (arm.regressor, (q, qd, x, qdd)),
        "base_regressor": (lambda *a: base.regressor(arm, *a), (q, qd, x, qdd)),
    }
    out: dict[str, Any] = {"rows": rows, "dof": arm.dof, "base_count": base.count}
    for name, (f, args) in calls.items():
        t_batch, batched = best_of(lambda: f(*args), repeat, inner=5)
        t_one_thread, _ = best_of(lambda: f(*(a[:128] for a in args)), repeat, inner=20)

        def loop() -> np.ndarray:
            res = np.empty_like(batched)
            for k in range(rows):
                res[k] = f(*(a[k] for a in args))
            return res

        t_loop, looped = best_of(loop, repeat)
        out[name] = {
            "batched_us_per_row": t_batch / rows * 1e6,
            "batched_one_thread_us_per_row": t_one_thread / 128 * 1e6,
            "loop_us_per_row": t_loop / rows * 1e6,
            "ratio": t_loop / t_batch,
            "ratio_one_thread": (t_loop / rows) / (t_one_thread / 128),
            "max_difference": float(np.max(np.abs(batched - looped))),
        }
    return out


# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# (m) MuJoCo as the plant


def mujoco_case(repeat: int, duration: float) -> dict[str, Any] | None:
    """The Panda Slotine-Li case (adapting, sampled at 1 kHz, one plant step per control step),
    per control step: adaptarm's own plant (RK4) against MuJoCo's (RK4 and Euler) in the same
    engine, MuJoCo's bare ``mj_step`` (RK4, Euler) on the same model, and the same loop written in
    Python around `adaptarm.Controller` and `MujocoArm`; and how far the runs' ``q`` differ.

    Timed by the process's CPU time (best of `repeat`; a MuJoCo run's engine thread is the only
    busy one), which a shared machine distorts less than wall time."""
    try:
        import mujoco
        from conftest import robots_dir

        from adaptarm.mujoco_plant import MujocoArm
    except ImportError:
        return None

    def best_cpu(f: Callable[[], Any], n: int) -> tuple[float, Any]:
        best, out = float("inf"), None
        for _ in range(n):
            t = time.process_time()
            out = f()
            best = min(best, time.process_time() - t)
        return best, out

    urdf = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
    lean = {"output": {"decimation": 1, "monitors": False, "metrics_after": 0.0}, "sampling": {"mode": "sampled", "substeps": 1}}
    own = adaptarm.Scenario.from_dict(panda_scenario(urdf, "slotine_li", duration=duration, **lean))
    variants = {
        "adaptarm": own,
        "mujoco_rk4": own.with_values({"plant.engine": "mujoco", "plant.mujoco_integrator": "rk4"}),
        "mujoco_euler": own.with_values({"plant.engine": "mujoco", "plant.mujoco_integrator": "euler"}),
    }
    steps = int(round(duration / 1e-3))
    out: dict[str, Any] = {"steps": steps, "mujoco": mujoco.__version__}
    runs = {}
    for key, sc in variants.items():
        # per control step: the cost of the steps alone (a run of 10 steps gives the set-up)
        short = sc.with_values({"duration": 0.01})
        t_short, _ = best_cpu(lambda short=short: adaptarm.simulate(short), repeat)
        t, run = best_cpu(lambda sc=sc: adaptarm.simulate(sc), repeat)
        out[f"{key}_us_per_step"] = (t - t_short) / (run.info["control_steps"] - 10) * 1e6
        runs[key] = run
    out["rk4_max_q_difference"] = float(np.abs(runs["adaptarm"].q - runs["mujoco_rk4"].q).max())
    out["euler_max_q_difference"] = float(np.abs(runs["adaptarm"].q - runs["mujoco_euler"].q).max())

    arm = MujocoArm.from_scenario(variants["mujoco_rk4"])
    q0, qd0, _ = own.trajectory()(0.0)
    m, d = arm.model, arm.data
    for key, integrator in (("rk4", mujoco.mjtIntegrator.mjINT_RK4), ("euler", mujoco.mjtIntegrator.mjINT_EULER)):
        m.opt.integrator = integrator

        def bare() -> None:
            arm.reset(q0, qd0)
            for _ in range(steps):
                mujoco.mj_step(m, d)

        t_bare, _ = best_cpu(bare, repeat)
        out[f"bare_mj_step_{key}_us"] = t_bare / steps * 1e6
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4

    def python_loop() -> np.ndarray:
        ctrl = adaptarm.Controller.from_scenario(variants["mujoco_rk4"])
        arm.reset(q0, qd0)
        q = q0
        for k in range(steps):
            t = k * 1e-3
            q, qd = arm.state()
            arm.set_torque(ctrl.step(t, q, qd))
            arm.step(t, (k + 1) * 1e-3)
        return q

    t_loop, _ = best_cpu(python_loop, max(2, repeat // 2))
    out["python_loop_us_per_step"] = t_loop / steps * 1e6
    out["ratio_mujoco_rk4"] = out["mujoco_rk4_us_per_step"] / out["adaptarm_us_per_step"]
    return out


def peer_throughput_case(repeat: int, runs: int = 2000, steps: int = 100) -> dict[str, Any] | None:
    """Many Panda runs at once on this machine's cores, by the peers' own batch calls: Pinocchio's
    ``abaInParallel`` (forward dynamics of ``runs`` states over a ``ModelPool``, one thread per
    core), and MuJoCo's ``rollout`` open loop (``runs`` trajectories of ``steps`` RK4 steps of 1 ms,
    joint torques held from a table, one thread per core): evaluations and plant steps per second.
    Wall time, best of `repeat`; the figures to put beside adaptarm's lanes (README, "The Panda in
    SIMD lanes")."""
    try:
        import mujoco
        import pinocchio as pin
        from conftest import robots_dir
        from mujoco import rollout

        from adaptarm.mujoco_plant import MujocoArm
    except ImportError:
        return None
    cores = os.cpu_count() or 1
    urdf = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
    full = pin.buildModelFromUrdf(str(urdf))
    locked = [full.getJointId(j) for j in PANDA_FINGERS]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    rng = np.random.default_rng(5)
    q = rng.uniform(-1.0, 1.0, (model.nq, runs))
    v = rng.uniform(-1.0, 1.0, (model.nv, runs))
    tau = rng.uniform(-5.0, 5.0, (model.nv, runs))
    a = np.zeros((model.nv, runs))
    pool = pin.ModelPool(model, cores)
    t, _ = best_of(lambda: pin.abaInParallel(cores, pool, q, v, tau, a), repeat)
    out: dict[str, Any] = {"runs": runs, "cores": cores, "aba_in_parallel_per_s": runs / t}
    data = model.createData()
    t1, _ = best_of(lambda: [pin.aba(model, data, q[:, k], v[:, k], tau[:, k]) for k in range(runs)], repeat)
    out["aba_python_loop_per_s"] = runs / t1

    lean = {"output": {"decimation": 1, "monitors": False, "metrics_after": 0.0}, "sampling": {"mode": "sampled", "substeps": 1}}
    sc = adaptarm.Scenario.from_dict(panda_scenario(urdf, "slotine_li", duration=0.01, **lean)).with_values({"plant.engine": "mujoco", "plant.mujoco_integrator": "rk4"})
    arm = MujocoArm.from_scenario(sc)
    m = arm.model
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    d = mujoco.MjData(m)
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    initial = np.tile(state0, (runs, 1))
    control = rng.uniform(-1.0, 1.0, (runs, steps, m.nv))
    datas = [mujoco.MjData(m) for _ in range(cores)]
    qfrc = mujoco.mjtState.mjSTATE_QFRC_APPLIED
    with rollout.Rollout(nthread=cores) as r:
        t, _ = best_of(lambda: r.rollout(m, datas, initial, control, control_spec=qfrc), repeat)
    out["mujoco_rollout_steps_per_s"] = runs * steps / t
    out["mujoco"] = mujoco.__version__
    out["rollout_steps"] = steps

    # adaptarm: `runs` closed-loop Panda Slotine-Li runs (adapting on the base parameters, sampled
    # at 1 kHz, one RK4 plant step per control step, `steps` steps each, gains, estimates and
    # initial states varied) through simulate_batch: in SIMD lanes where the CPU has them
    base = adaptarm.Scenario.from_dict(
        panda_scenario(urdf, "slotine_li", duration=steps * 1e-3, output={"decimation": 10, "monitors": False, "metrics_after": 0.0}, sampling={"mode": "sampled"})
    )
    scenarios = []
    for i in range(runs):
        f = (i % 50) / 50.0
        q0 = [q + a + 0.01 * f * (j - 3) for j, (q, a) in enumerate(zip(PANDA_OFFSET, PANDA_AMPLITUDE))]
        scenarios.append(
            base.with_values(
                {
                    "controller.lambda": 8.0 + 4.0 * f,
                    "controller.kd": [k * (0.8 + 0.4 * f) for k in PANDA_KD],
                    "adaptation.gamma": 0.2 + (i % 7) * 0.1,
                    "model.parameter_scale": 1.1 + 0.4 * f,
                    "initial.q": q0,
                }
            )
        )
    best, cpu, results = float("inf"), float("inf"), []
    for _ in range(max(1, repeat)):
        c0, w0 = time.process_time(), time.perf_counter()
        res = adaptarm.simulate_batch(scenarios)
        c1, w1 = time.process_time(), time.perf_counter()
        if w1 - w0 < best:
            best, cpu, results = w1 - w0, c1 - c0, res
    control_steps = sum(r.info["control_steps"] for r in results)
    out["adaptarm_batch_control_steps_per_s"] = control_steps / best
    out["adaptarm_batch_control_steps_per_cpu_s"] = control_steps / cpu
    out["adaptarm_batch_runs_in_lanes"] = sum(1 for r in results if r.info["lanes"] > 1)
    out["adaptarm_batch_lane_width"] = max(r.info["lanes"] for r in results)
    out["adaptarm_batch_completed"] = all(r.status == "completed" for r in results)
    return out


def verdict(ok: bool) -> str:
    return "meets target" if ok else "MISSES target"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=5, help="repetitions of each timing (best taken)")
    p.add_argument("--quick", action="store_true", help="fewer repetitions, a 1,000-run batch, a 0.5-s Panda run")
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    args = p.parse_args(argv)
    repeat = 2 if args.quick else args.repeat
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, load average {info['load_average'][0]:.2f} at start; {info['platform']}")
    print(f"python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, pinocchio {info['pinocchio']}, adaptarm {info['adaptarm']}")
    print(f"every figure: best of {repeat} repetitions\n")

    a = kco89_case(repeat)
    print("(a) KCO89 2-s case, RK4 at 1 kHz (2000 steps, 8000 right-hand sides)")
    print(f"    adaptarm.simulate (scenario file: all rows, monitors, metrics)  {a['adaptarm_s'] * 1e3:9.3f} ms   final-state error {a['final_error_adaptarm']:.1e} (max over the run {a['max_error_adaptarm']:.1e})")
    print(f"    adaptarm.simulate (monitors off, final row only)                {a['adaptarm_lean_s'] * 1e3:9.3f} ms")
    print(f"    plain numpy RK4 loop                                            {a['numpy_rk4_s'] * 1e3:9.3f} ms   final-state error {a['final_error_numpy']:.1e}")
    print(f"    scipy solve_ivp RK45, rtol {a['solve_ivp_rtol']:.1e} ({a['solve_ivp_nfev']} evaluations)      {a['solve_ivp_s'] * 1e3:9.3f} ms   final-state error {a['final_error_solve_ivp']:.1e}")
    print(f"    ratio numpy / adaptarm      {a['ratio_numpy']:8.0f} x   (target >= {TARGETS['numpy']:.0f} x: {verdict(a['ratio_numpy'] >= TARGETS['numpy'])})")
    print(f"    ratio solve_ivp / adaptarm  {a['ratio_solve_ivp']:8.0f} x   (target >= {TARGETS['solve_ivp']:.0f} x: {verdict(a['ratio_solve_ivp'] >= TARGETS['solve_ivp'])})\n")

    b = panda_case(repeat, 0.5 if args.quick else 2.0)
    if b is None:
        print("(b) skipped: pinocchio / example-robot-data not installed\n")
    else:
        print(f"(b) Panda Slotine-Li at 1 kHz, one RK4 plant step per control step ({b['steps']} steps)")
        for key, what in (
            ("adaptive", "adapting (gradient, base parameters), sampled"),
            ("fixed", "fixed parameters (passivity_based), sampled"),
            ("adaptive_continuous", "adapting, controller inside RK4 (continuous)"),
        ):
            print(
                f"    adaptarm, {what:<46} {b[f'adaptarm_{key}_us_per_step']:8.2f} us per control step"
                f" ({b[f'adaptarm_{key}_us_per_step_with_setup']:.2f} with the {b[f'adaptarm_{key}_setup_ms']:.1f}-ms set-up spread over the run)"
            )
        print(f"    Pinocchio + numpy loop, fixed parameters                      {b['pinocchio_us_per_step']:8.2f} us per control step")
        print(f"    ratio Pinocchio loop / adaptarm: {b['ratio_adaptive']:.1f} x adapting, {b['ratio_fixed']:.1f} x fixed; same law, same trajectory: max |q diff| {b['agreement_q']:.1e}, max |tau diff| {b['agreement_tau']:.1e}")
        print(f"    target <= {TARGETS['panda_us']:.0f} us per step: {verdict(b['adaptarm_adaptive_us_per_step'] <= TARGETS['panda_us'])}\n")

    st = stack_case(repeat)
    if st is None:
        print("(s) skipped: pinocchio / example-robot-data not installed\n")
    else:
        print(f"(s) one controller step for the Panda (Slotine-Li, gradient law, base parameters), {st['steps']} steps from a Python loop")
        print(f"    adaptarm.Controller.step (numpy arrays in)                     {st['adaptarm_us_per_step']:8.2f} us per step")
        print(f"    the same law in numpy on pin.computeJointTorqueRegressor       {st['pinocchio_numpy_us_per_step']:8.2f} us per step   ({st['ratio']:.1f} x)")
        print(f"    target <= {TARGETS['stack_step_us']:.0f} us per step: {verdict(st['adaptarm_us_per_step'] <= TARGETS['stack_step_us'])}\n")

    mj = mujoco_case(repeat, 0.5 if args.quick else 2.0)
    if mj is None:
        print("(m) skipped: mujoco / example-robot-data not installed\n")
    else:
        print(f"(m) the Panda case of (b), adapting, with MuJoCo {mj['mujoco']} as the plant ({mj['steps']} control steps, one plant step of 1 ms each; CPU time)")
        print(f"    adaptarm.simulate, adaptarm's own plant (RK4)                  {mj['adaptarm_us_per_step']:8.2f} us per control step")
        print(f"    adaptarm.simulate, plant.engine = \"mujoco\" (MuJoCo RK4)        {mj['mujoco_rk4_us_per_step']:8.2f} us per control step   ({mj['ratio_mujoco_rk4']:.1f} x; max |q diff| {mj['rk4_max_q_difference']:.1e} rad)")
        print(f"    adaptarm.simulate, plant.engine = \"mujoco\" (MuJoCo Euler)      {mj['mujoco_euler_us_per_step']:8.2f} us per control step   (max |q diff| {mj['euler_max_q_difference']:.1e} rad)")
        print(f"    MuJoCo's bare mj_step on the same model, from Python: RK4       {mj['bare_mj_step_rk4_us']:8.2f} us, Euler {mj['bare_mj_step_euler_us']:.2f} us per step")
        print(f"    a Python loop: Controller.step + MujocoArm.set_torque/step/state {mj['python_loop_us_per_step']:7.2f} us per control step\n")

    pt = peer_throughput_case(repeat)
    if pt is None:
        print("(p) skipped: mujoco / pinocchio / example-robot-data not installed\n")
    else:
        print(f"(p) the Panda, many runs at once by the peers' batch calls ({pt['runs']} runs, {pt['cores']} threads)")
        print(f"    pin.abaInParallel                                              {pt['aba_in_parallel_per_s']:.3e} ABAs per second (a Python loop of pin.aba: {pt['aba_python_loop_per_s']:.3e})")
        print(f"    mujoco.rollout {pt['mujoco']}, open loop, RK4, {pt['rollout_steps']} steps of 1 ms      {pt['mujoco_rollout_steps_per_s']:.3e} plant steps per second")
        print(
            f"    adaptarm.simulate_batch, closed loop: Slotine-Li adapting, 1 kHz, RK4   {pt['adaptarm_batch_control_steps_per_s']:.3e} control steps per second "
            f"({pt['adaptarm_batch_control_steps_per_cpu_s']:.3e} per CPU second; {pt['adaptarm_batch_runs_in_lanes']} runs in lanes of {pt['adaptarm_batch_lane_width']}, all completed: {pt['adaptarm_batch_completed']})"
        )
        print(f"    target >= {TARGETS['panda_batch_control_steps_per_s']:.0e} control steps per second: {verdict(pt['adaptarm_batch_control_steps_per_s'] >= TARGETS['panda_batch_control_steps_per_s'])}\n")

    c = batch_case(repeat if not args.quick else 1, 1000 if args.quick else 10_000)
    print(f"(c) batch of {c['runs']} KCO89 runs with varied gains over {info['cores']} cores ({c['plant_steps']:.2e} plant steps)")
    print(f"    simulate_batch {c['wall_s']:.3f} s: {c['plant_steps_per_s']:.3e} plant steps per second, {c['runs_per_s']:.0f} runs per second (all completed: {c['all_completed']})")
    print(f"    {c['runs_in_lanes']} of {c['runs']} runs in SIMD lanes ({c['lane_width']} per group); {c['cpu_s']:.3f} CPU s: {c['plant_steps'] / c['cpu_s']:.3e} plant steps per CPU second")
    print(f"    target >= {TARGETS['batch_steps_per_s']:.0e} plant steps per second: {verdict(c['plant_steps_per_s'] >= TARGETS['batch_steps_per_s'])}")
    frames = frames_case(repeat)

    dd = batched_calls_case(repeat)
    if dd is None:
        print("\n(d) skipped: pinocchio / example-robot-data not installed")
    else:
        print(f"\n(d) batched calls on the Panda ({dd['dof']} joints), N = {dd['rows']} rows, per row (one thread: a 128-row batch)")
        for name in ("rnea", "forward_dynamics", "mass_matrix", "regressor", "base_regressor"):
            e = dd[name]
            print(
                f"    {name:<17} batched {e['batched_us_per_row']:6.2f} us (one thread {e['batched_one_thread_us_per_row']:6.2f} us)"
                f"   loop of single calls {e['loop_us_per_row']:6.2f} us   ratio {e['ratio']:5.1f} x (one thread {e['ratio_one_thread']:4.1f} x)"
                f"   {verdict(e['ratio'] >= TARGETS['batched_calls_ratio'])} (>= {TARGETS['batched_calls_ratio']:.0f} x); same numbers: {e['max_difference']:.0e}"
            )

    d = coriolis_case(repeat)
    if d is None:
        print("\n(e) skipped: pinocchio / example-robot-data not installed")
    else:
        print("\n(e) Christoffel matrix C(q, qd) from Python on the Panda, numpy arrays in, a new array out")
        for dof in (9, 7):
            print(
                f"    {dof} joints: Robot.coriolis_matrix {d[f'adaptarm_{dof}_us']:6.2f} us, pin.computeCoriolisMatrix {d[f'pinocchio_{dof}_us']:6.2f} us:"
                f" {d[f'ratio_{dof}']:.2f} x (max |C diff| {d[f'agreement_{dof}']:.1e}); target >= 1 x: {verdict(d[f'ratio_{dof}'] >= 1.0)}"
            )
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    if args.json is not None:
        args.json.write_text(json.dumps({"machine": info, "kco89": a, "panda": b, "stack": st, "mujoco": mj, "batch": c, "frames": frames, "coriolis": d, "batched_calls": dd, "targets": TARGETS}, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
