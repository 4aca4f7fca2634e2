"""A commented starting scenario file for any URDF (``adaptarm scenario --template URDF``).

The file runs as it is: the URDF's moving joints (the gripper's mimic joints locked), their
limits as comments, a Slotine-Li controller with gradient adaptation on the base parameters whose
gains are sized from the arm's inertias at the motion's middle, a sinusoid inside every joint's
position and velocity limits, sampled at 1 kHz. Everything it writes is read back by the scenario
reader before it is returned (`scenario_template` raises where it is not valid).

Examples
--------
>>> from adaptarm import robots, templates, Scenario
>>> text = templates.scenario_template(robots.demo_urdf_path())
>>> print(text.splitlines()[0])
# A starting scenario for adaptarm_demo (4 moving joints), written by adaptarm scenario --template.
>>> Scenario.from_toml(text).get("controller.kind")
'slotine_li'
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._core import ModelError, Robot, Scenario

__all__ = ["UrdfJoint", "scenario_template", "urdf_joints"]

#: Error bandwidth of the template's controller (1/s): lambda, and K_D = BANDWIDTH * H_ii.
BANDWIDTH = 10.0
#: Largest swing of a revolute or continuous joint (rad) and of a prismatic one (fraction of its range).
MAX_AMPLITUDE = 0.3
PRISMATIC_FRACTION = 0.2
#: The motion's frequency (Hz), lowered where a joint's velocity limit asks for it.
FREQUENCY = 0.4
#: The gradient law's gain, relative to each parameter's size (``gain_scale = "relative"``).
GAMMA = 20.0


@dataclass(frozen=True)
class UrdfJoint:
    """A joint of a URDF as its file gives it.

    Attributes
    ----------
    name, type : str
    lower, upper, effort, velocity : float or None
        Its ``<limit>`` (None where absent).
    mimic : str or None
        The joint it mimics.
    """

    name: str
    type: str
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None
    mimic: str | None

    def limits_text(self) -> str:
        """The limits in words, for a comment."""
        unit = "m" if self.type == "prismatic" else "rad"
        parts = []
        if self.type == "continuous":
            parts.append("continuous")
        elif self.lower is not None and self.upper is not None:
            parts.append(f"[{self.lower:.4g}, {self.upper:.4g}] {unit}")
        if self.velocity:
            parts.append(f"velocity {self.velocity:.4g} {unit}/s")
        if self.effort:
            parts.append(f"effort {self.effort:.4g} {'N' if self.type == 'prismatic' else 'N m'}")
        if self.mimic:
            parts.append(f"mimics {self.mimic}")
        return ", ".join(parts) or "no limits"


def _float(x: str | None) -> float | None:
    try:
        return float(x) if x is not None else None
    except ValueError:
        return None


def urdf_joints(urdf: str | os.PathLike[str]) -> dict[str, UrdfJoint]:
    """The joints of a URDF file with their limits and mimic relations, by name.

    Parameters
    ----------
    urdf : str or os.PathLike

    Returns
    -------
    dict of str to UrdfJoint
    """
    root = ET.parse(urdf).getroot()
    out = {}
    for j in root.iter("joint"):
        lim, mimic = j.find("limit"), j.find("mimic")
        name = j.get("name", "")
        out[name] = UrdfJoint(
            name=name,
            type=j.get("type", ""),
            lower=_float(lim.get("lower")) if lim is not None else None,
            upper=_float(lim.get("upper")) if lim is not None else None,
            effort=_float(lim.get("effort")) if lim is not None else None,
            velocity=_float(lim.get("velocity")) if lim is not None else None,
            mimic=mimic.get("joint") if mimic is not None else None,
        )
    return out


def _motion(j: UrdfJoint | None) -> tuple[float, float]:
    """Offset and amplitude of a joint's sinusoid: the middle of its range, a swing well inside."""
    if j is None or j.type == "continuous" or j.lower is None or j.upper is None or not j.upper > j.lower:
        return 0.0, MAX_AMPLITUDE
    middle, half = 0.5 * (j.lower + j.upper), 0.5 * (j.upper - j.lower)
    if j.type == "prismatic":
        return middle, PRISMATIC_FRACTION * half
    if half > math.pi:  # a joint turning more than a whole turn: stay near 0
        middle = 0.0
    return middle, min(MAX_AMPLITUDE, 0.5 * half)


def _num(x: float) -> str:
    """A number as TOML, short."""
    if x == 0:
        return "0.0"
    text = f"{x:.4g}"
    return text if any(c in text for c in ".en") else text + ".0"


def _nums(xs: Any) -> str:
    return "[" + ", ".join(_num(float(x)) for x in xs) + "]"


def _sig2(x: float) -> float:
    """`x` rounded to two significant digits."""
    return float(f"{x:.2g}")


def scenario_template(urdf: str | os.PathLike[str], *, duration: float = 5.0) -> str:
    """A commented scenario file (TOML text) for the arm of `urdf` that runs as it is.

    The robot section names the file (its absolute path) with every joint and its limits as
    comments, and locks the joints that mimic another (a gripper's fingers) together with the
    joints they mimic. The controller is Slotine-Li with ``lambda`` = `BANDWIDTH` and
    ``K_D,i = BANDWIDTH H_ii`` (the arm's mass matrix at the motion's middle), with the gradient
    law (``gamma`` = `GAMMA`, ``gain_scale = "relative"``) on the base parameters of a model 30 % off; the motion is a
    sinusoid about the middle of each joint's range, at most `MAX_AMPLITUDE` rad (a fifth of a
    prismatic joint's half range) and slow enough for its velocity limit; the loop is sampled at
    1 kHz with one RK4 plant step per period.

    Parameters
    ----------
    urdf : str or os.PathLike
        The arm.
    duration : float, optional
        Seconds (default 5).

    Returns
    -------
    str
        The file's text; ``Scenario.from_toml(text)`` reads it.

    Raises
    ------
    UrdfError
        A URDF that cannot be read.
    ScenarioError
        Should the template not validate (a bug: it is checked before it is returned).
    """
    path = Path(urdf).resolve()
    check = "physical"
    try:
        full = Robot.from_urdf(path)
    except ModelError as e:
        if "triangle" not in str(e):
            raise
        check, full = "semidefinite", Robot.from_urdf(path, inertia_check="semidefinite")
    joints = urdf_joints(path)
    moving = list(full.joint_names)
    mimics = {j.name for j in joints.values() if j.mimic} & set(moving)
    locked = [n for n in moving if n in mimics or any(joints[m].mimic == n for m in mimics)]
    free = [n for n in moving if n not in locked]
    if not free:  # every joint mimics: control them all
        locked, free = [], moving

    motion = [_motion(joints.get(n)) for n in free]
    offset = [o for o, _ in motion]
    amplitude = [a for _, a in motion]
    frequency = FREQUENCY
    for n, a in zip(free, amplitude):
        v = joints[n].velocity if n in joints else None
        if v and a > 0:
            frequency = min(frequency, 0.5 * v / (2 * math.pi * a))  # peak speed at most half the limit
    frequency = _sig2(frequency)

    robot: dict[str, Any] = {"kind": "urdf", "urdf": str(path)}
    if locked:
        robot["fixed_joints"] = locked
    if check != "physical":
        robot["inertia_check"] = check
    base = {"name": path.stem, "duration": duration, "robot": robot, "controller": {"kind": "pd_gravity", "kp": 1.0, "kd": 1.0},
            "trajectory": {"kind": "sinusoid", "offset": offset, "amplitude": amplitude, "frequency": frequency}}
    arm = Scenario.from_dict(base).robot()
    # the largest diagonal of H over the motion's corners and middle, so a light wrist gets a light gain
    corners = [np.array(offset)] + [np.array(offset) + s * np.array(amplitude) for s in (-1.0, 1.0)]
    h = np.max([np.diag(arm.mass_matrix(q)) for q in corners], axis=0)
    kd = [_sig2(BANDWIDTH * x) for x in h]
    efforts = [joints[n].effort if n in joints else None for n in free]

    lines = [
        f"# A starting scenario for {full.name or path.stem} ({len(free)} moving joints), written by adaptarm scenario --template.",
        "#",
        f"#     adaptarm run {path.stem}.toml            # metrics, certificate, the run (.npz) and plots",
        f"#     adaptarm run {path.stem}.toml --set controller.lambda=20 --set duration=10",
        "#",
        "# Every field, its default and allowed values: docs/scenario-format.md (python -m adaptarm.docs).",
        "",
        f'name = "{path.stem}"',
        f"duration = {_num(duration)}                      # s",
        "",
        "[robot]",
        'kind = "urdf"',
        f'urdf = "{path.as_posix()}"' + "  # absolute; a path relative to this file works too",
    ]
    if check != "physical":
        lines.append('inertia_check = "semidefinite"      # some link inertias break the triangle inequality')
    if locked:
        lines.append("fixed_joints = [" + ", ".join(f'"{n}"' for n in locked) + "]  # a gripper's mimic joints, locked at 0; remove to control them")
    lines.append("# the URDF's moving joints (type, limits):")
    for n in moving:
        j = joints.get(n)
        note = " (locked)" if n in locked else ""
        lines.append(f"#   {n}: {j.type if j else '?'}, {j.limits_text() if j else 'no limits'}{note}")
    lines += [
        "",
        "[plant]                             # effects on the simulated arm the controller's model does not know",
        "# viscous = 0.1                     # N m s per joint",
        '# engine = "mujoco"                 # MuJoCo integrates the arm (pip install "adaptarm[mujoco]")',
        "",
        "[model]                             # the controller's model of the arm",
        'parameterisation = "base"           # adapt the identifiable combinations of the parameters',
        "parameter_scale = 1.3               # the model starts 30 % off the URDF's values (1.0: exact)",
        "",
        "[controller]",
        'kind = "slotine_li"                 # s = e\' + lambda e,  tau = Y(q, q\', q\'_r, q\'\'_r) theta^ - kd s',
        f"lambda = {_num(BANDWIDTH)}                       # 1/s: the error bandwidth",
        f"kd = {_nums(kd)}",
        f"#    N m s (N s): {BANDWIDTH:g} x each joint's largest H_ii over the motion, {_nums([_sig2(x) for x in h])}",
        "",
        "[adaptation]",
        'kind = "gradient"                   # theta^\' = -gamma Y^T s',
        f"gamma = {_num(GAMMA)}                        # tried on the Panda, UR5, xArm7, Z1 and SO-101: 5 s runs track to 0.03 rad",
        'gain_scale = "relative"             # each parameter\'s gain times its size squared (they span orders of magnitude)',
        "",
        "[actuator]",
    ]
    if all(e and e > 0 for e in efforts):
        lines.append('# saturation = "urdf"              # clip the torques at the URDF\'s efforts: ' + _nums(efforts))
    else:
        lines.append("# saturation = 100.0               # N m per joint (the URDF gives no effort for every joint)")
    lines += [
        "",
        "[trajectory]                        # inside every joint's position and velocity limits",
        'kind = "sinusoid"                   # offset + amplitude sin(2 pi frequency t + phase)',
        f"offset = {_nums(offset)}",
        f"amplitude = {_nums(amplitude)}",
        f"frequency = {_num(frequency)}                    # Hz",
        f"phase = {_num(math.pi / 2)}                       # start at rest at the top of each swing",
        "",
        "[sampling]",
        'mode = "sampled"                    # the controller every period, its torque held (zero-order hold)',
        "period = 0.001                      # s: 1 kHz",
        "substeps = 1                        # RK4 steps of the plant per period",
        "",
        "[output]",
        "decimation = 10                     # log every 10th period",
        "# metrics_after = 1.0               # s: where the \"after\" metrics start (default min(0.5, duration / 4))",
        "",
    ]
    text = "\n".join(lines)
    Scenario.from_toml(text)  # the template is valid as written (ScenarioError otherwise)
    return text
