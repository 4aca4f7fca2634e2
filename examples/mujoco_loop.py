"""The controller in a MuJoCo loop: adaptarm's Slotine-Li controller with gradient adaptation
(`adaptarm.Controller`) drives an arm that MuJoCo simulates, in a plain Python loop of your own.

The arm is adaptarm's built-in 4-joint demonstration arm (a URDF in the package, with gravity),
written out as a MuJoCo model by `adaptarm.mujoco_plant.MujocoArm` (its inertias exactly the
URDF's); the controller's model has every parameter 30 % off and adapts its base parameters. Each
control period the loop reads the joints from MuJoCo, steps the controller, holds its torque in
``qfrc_applied`` and lets MuJoCo step (RK4 at 1 kHz). This is what a loop around a real robot
looks like: only the two lines marked "the robot" change.

    python examples/mujoco_loop.py                 # 2 s, prints the tracking and parameter errors
    python examples/mujoco_loop.py --viewer        # watch it (needs a display; MuJoCo's viewer)
    python examples/mujoco_loop.py --check         # also run the same case in adaptarm's engine
                                                   # with plant.engine = "mujoco": the same run,
                                                   # bit for bit

Needs ``pip install 'adaptarm[mujoco]'``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Sequence

import numpy as np

import adaptarm
from adaptarm.mujoco_plant import MujocoArm


def scenario(duration: float) -> adaptarm.Scenario:
    """The case: the demo arm, Slotine-Li + gradient adaptation on the base parameters, 1 kHz."""
    return adaptarm.Scenario.from_dict(
        {
            "name": "demo_mujoco_loop",
            "duration": duration,
            "robot": {"kind": "urdf", "urdf": str(adaptarm.robots.demo_urdf_path())},
            "plant": {"engine": "mujoco", "mujoco_integrator": "rk4"},
            "model": {"parameterisation": "base", "parameter_scale": 1.3},
            "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": [10.0, 10.0, 10.0, 1.0]},
            "adaptation": {"kind": "gradient", "gamma": 0.5},
            "trajectory": {"kind": "sinusoid", "offset": [0.0, 0.5, 0.1, 0.0], "amplitude": [0.4, 0.3, 0.05, 0.5], "frequency": 0.5},
            "sampling": {"mode": "sampled", "period": 0.001, "substeps": 1},
            "output": {"metrics_after": 0.5},
        }
    )


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Runs the loop; returns its numbers (and prints them)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=2.0, help="seconds (default 2)")
    p.add_argument("--viewer", action="store_true", help="show MuJoCo's viewer, in real time")
    p.add_argument("--check", action="store_true", help="compare with adaptarm.simulate of the same scenario")
    args = p.parse_args(argv)

    s = scenario(args.duration)
    ctrl = adaptarm.Controller.from_scenario(s)  # model, controller, law, trajectory: one object
    # MuJoCo's MjModel / MjData of the arm, in adaptarm's joint order (with massless shapes to look at
    # for the viewer: they take part in neither the inertias nor contacts)
    arm = MujocoArm.from_scenario(s, visual=args.viewer)
    period = s.get("sampling.period")
    steps = int(round(s.duration / period))

    q, qd, _ = s.trajectory()(0.0)
    arm.reset(q, qd)
    viewer = None
    if args.viewer:
        import mujoco.viewer  # type: ignore[import-untyped]

        viewer = mujoco.viewer.launch_passive(arm.model, arm.data)

    t_log, q_log, q_ref = [], [], []
    wall = time.perf_counter()
    for k in range(steps + 1):
        t = k * period
        q, qd = arm.state()  # the robot: read the joints
        tau = ctrl.step(t, q, qd)  # one controller sample (zero-order hold until the next)
        t_log.append(t)
        q_log.append(q)
        q_ref.append(s.trajectory()(t)[0])
        if k == steps:
            break
        arm.set_torque(tau)  # the robot: send the torque ...
        arm.step(t, (k + 1) * period)  # ... and let one period pass
        if viewer is not None:
            viewer.sync()
            time.sleep(max(0.0, wall + t + period - time.perf_counter()))
            if not viewer.is_running():
                break
    if viewer is not None:
        viewer.close()

    t_arr, q_arr, e = np.array(t_log), np.array(q_log), np.array(q_log) - np.array(q_ref)
    after = t_arr >= 0.5
    out: dict[str, Any] = {
        "max_error_after_0.5s": float(np.abs(e[after]).max()) if after.any() else float("nan"),
        "final_theta_hat": ctrl.theta_hat,
    }
    print(f"MuJoCo {arm._mujoco.__version__}, {arm.integrator} at {arm.model.opt.timestep:g} s; {len(t_arr) - 1} control steps")
    print(f"tracking error after 0.5 s: max |q - q_d| = {out['max_error_after_0.5s']:.3g} rad")
    if args.check:
        run = adaptarm.simulate(s)
        out["difference_from_the_engine"] = float(np.abs(run.q - q_arr).max())
        print(f"the same scenario in adaptarm's engine (plant.engine = \"mujoco\"): max |q_loop - q_engine| = {out['difference_from_the_engine']:.3g} rad")
    return out


if __name__ == "__main__":
    main()
