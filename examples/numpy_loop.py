"""The controller in a plain numpy loop: adaptarm's Slotine-Li controller with gradient adaptation
(`adaptarm.Controller`) tracks a motion on the Panda, whose "robot" here is its forward dynamics
(`adaptarm.Robot.forward_dynamics`) integrated by a few lines of numpy.

The Panda of example-robot-data has its two finger joints locked; the controller's model has every
parameter 30 % off and adapts its 43 base parameters. Each millisecond the loop hands the
measured joints to the controller, holds the torque it returns (zero-order hold) and lets the
arm move for one period (one classical RK4 step of ``q'' = forward_dynamics(q, q', tau)``).
Around a real robot only the two lines marked "the robot" change.

    python examples/numpy_loop.py                  # 2 s: the tracking error and the parameter error
    python examples/numpy_loop.py --urdf my.urdf --fixed-joints finger1,finger2
    python examples/numpy_loop.py --check          # also run the same scenario in adaptarm's engine
                                                   # (sampled mode, RK4): the same run to rounding

The Panda is found next to Pinocchio (``pip install pin example-robot-data``) or given with --urdf.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import adaptarm

PANDA = "panda_description/urdf/panda.urdf"
PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def example_robot_data(relative: str) -> Path:
    """A file of example-robot-data's ``robots`` folder (installed with Pinocchio from PyPI, in
    ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``)."""
    import importlib.util

    spec = importlib.util.find_spec("pinocchio")
    if spec is None or spec.origin is None:
        raise FileNotFoundError("example-robot-data not found (pip install pin example-robot-data), give --urdf")
    for parent in Path(spec.origin).resolve().parents:
        candidate = parent / "share" / "example-robot-data" / "robots" / relative
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{relative} of example-robot-data not found next to pinocchio, give --urdf")


def scenario(urdf: Path, fixed_joints: list[str], duration: float) -> adaptarm.Scenario:
    """The case: Slotine-Li + gradient adaptation on base parameters 30 % off, sampled at 1 kHz.

    The gains follow the joints' inertias: the Panda's wrist (H_77 about 0.007 kg m^2) gets a
    K_D 40 times smaller than its shoulder.
    """
    robot = adaptarm.Robot.from_urdf(urdf)
    n = robot.dof - len(fixed_joints)
    panda = n == 7 and fixed_joints == PANDA_FINGERS
    offset = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8] if panda else [0.0] * n
    kd = [20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5] if panda else [5.0] * n
    return adaptarm.Scenario.from_dict(
        {
            "name": "numpy_loop",
            "duration": duration,
            "robot": {"kind": "urdf", "urdf": str(urdf), "fixed_joints": fixed_joints},
            "model": {"parameterisation": "base", "parameter_scale": 1.3},
            "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": kd},
            "adaptation": {"kind": "gradient", "gamma": 0.5},
            "trajectory": {"kind": "sinusoid", "offset": offset, "amplitude": 0.3, "frequency": 0.5, "phase": math.pi / 2},
            "sampling": {"mode": "sampled", "period": 0.001, "substeps": 1},
            "output": {"metrics_after": min(1.0, duration / 2)},
        }
    )


def rk4_step(arm: adaptarm.Robot, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``q'' = forward_dynamics(q, q', tau)`` with `tau` held."""
    a1 = arm.forward_dynamics(q, qd, tau)
    q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
    a2 = arm.forward_dynamics(q2, v2, tau)
    q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
    a3 = arm.forward_dynamics(q3, v3, tau)
    q4, v4 = q + h * v3, qd + h * a3
    a4 = arm.forward_dynamics(q4, v4, tau)
    return q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4), qd + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Runs the loop; returns its numbers (and prints them)."""
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--duration", type=float, default=2.0, help="seconds (default 2)")
    p.add_argument("--urdf", default=None, help="the arm (default: the Panda of example-robot-data, fingers locked)")
    p.add_argument("--fixed-joints", default=None, help="comma-separated joints to lock (default: the Panda's fingers where the arm has them)")
    p.add_argument("--check", action="store_true", help="compare with adaptarm.simulate of the same scenario")
    args = p.parse_args(argv)

    urdf = Path(args.urdf) if args.urdf else example_robot_data(PANDA)
    if args.fixed_joints is not None:
        fixed = [j for j in args.fixed_joints.split(",") if j]
    else:  # the Panda's fingers where the arm has them
        fixed = PANDA_FINGERS if set(PANDA_FINGERS) <= set(adaptarm.Robot.from_urdf(urdf).joint_names) else []
    s = scenario(urdf, fixed, args.duration)

    arm = s.robot()  # the true arm (fingers locked): here the robot is its forward dynamics
    ctrl = adaptarm.Controller.from_scenario(s)  # the model 30 % off, Slotine-Li, gradient law, trajectory
    desired = s.trajectory()
    T = s.get("sampling.period")
    steps = int(round(s.duration / T))

    theta0 = s.model().parameters()  # where the estimates start: the model's (base) parameters
    q, qd, _ = desired(0.0)  # start on the motion
    t_log, q_log = np.empty(steps + 1), np.empty((steps + 1, arm.dof))
    for k in range(steps + 1):
        t = k * T
        tau = ctrl.step(t, q, qd)  # one controller sample: send tau, hold it one period
        t_log[k], q_log[k] = t, q
        if k < steps:
            q, qd = rk4_step(arm, q, qd, tau, T)  # the robot: one period passes

    e = q_log - desired(t_log)[0]
    after = t_log >= s.get("output.metrics_after")
    theta = arm.base_parameters().values  # the true base parameters, in the controller's set
    theta_error0 = np.linalg.norm(theta0 - theta) / np.linalg.norm(theta)
    theta_error = np.linalg.norm(ctrl.theta_hat - theta) / np.linalg.norm(theta)
    out: dict[str, Any] = {
        "joints": arm.dof,
        "parameters": len(ctrl.theta_hat),
        "rms_error_after": float(np.sqrt((e[after] ** 2).mean(axis=0)).max()),
        "max_error_after": float(np.abs(e[after]).max()),
        "max_error": float(np.abs(e).max()),
        "parameter_error_start": float(theta_error0),
        "parameter_error_end": float(theta_error),
    }
    print(f"{urdf.name}: {arm.dof} joints, {out['parameters']} base parameters adapted, {steps} control steps at {1 / T:g} Hz")
    print(f"tracking error after {s.get('output.metrics_after'):g} s: max |q - q_d| = {out['max_error_after']:.3g} rad, worst joint's RMS {out['rms_error_after']:.3g} rad")
    print(f"relative parameter error |theta^ - theta| / |theta|: {theta_error0:.3g} at the start, {theta_error:.3g} at the end")
    if args.check:
        run = adaptarm.simulate(s)
        out["difference_from_the_engine"] = float(np.abs(run.q - q_log).max())
        print(f"the same scenario in adaptarm's engine: max |q_loop - q_engine| = {out['difference_from_the_engine']:.3g} rad")
    return out


if __name__ == "__main__":
    try:
        main()
    except FileNotFoundError as e:
        print(f"numpy_loop.py: {e}", file=sys.stderr)
        sys.exit(2)
