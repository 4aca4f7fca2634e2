"""MuJoCo as an independent plant: a scenario's arm written out as an MJCF model and stepped by
MuJoCo (the PyPI package ``mujoco``, ``pip install 'adaptarm[mujoco]'``).

A scenario with ``plant.engine = "mujoco"`` (or ``adaptarm run FILE --plant mujoco``) runs its
controller stack in adaptarm's engine, sampled with a zero-order hold, against a `MujocoArm`
instead of adaptarm's own plant; the run that comes back is the same `adaptarm.Run` (arrays,
metrics, and the certificate computed with the true parameters).

What is built (`MujocoArm.from_scenario`):

* **URDF arms** (`mjcf_from_urdf`): one MJCF body per URDF link, its pose from the joint origin,
  one hinge (revolute, continuous) or slide (prismatic) joint per moving URDF joint with its axis;
  each link's ``<inertial>`` rotated into the link frame and given as ``fullinertia`` (MuJoCo only
  diagonalises it: no inertia from geometry, no fusing, no balancing, no bounds on mass or
  inertia). ``<visual>``, ``<collision>``, ``<limit>``, ``<dynamics>``, ``<mimic>`` and
  ``<transmission>`` are dropped (adaptarm's plant has no joint limits, no URDF damping, and
  treats a mimic joint as an independent joint), so there is no geometry, no contact, no
  armature and no damping unless ``plant.viscous`` asks for it. Locked joints
  (``robot.fixed_joints``) become fixed bodies at their ``fixed_positions``. Gravity is
  ``robot.gravity`` or ``(0, 0, -9.81)``, as adaptarm's.
* **The papers' closed-form arms** (`mjcf_two_link`): a planar two-link arm whose bodies reproduce
  the closed form (KCO89's ``theta``, PT01's ``p``) exactly; KCO89's absolute angles ``q`` are
  MuJoCo's relative hinges ``phi = A q``, ``A = [[1, 0], [-1, 1]]``, torques ``A^-T tau``.
* **Effects**: viscous friction as joint damping (as tendon damping along adaptarm's coordinate
  for KCO89's absolute angles): MuJoCo's passive force ``-b q'`` is the same model. The
  disturbance goes into ``qfrc_applied`` with the torque, evaluated at the middle of each MuJoCo
  step and held over it (MuJoCo holds ``qfrc_applied`` over a step). A payload change switches the
  model's inertias (a payload body on the last moving body, or the closed-form arm's new bodies)
  between two MuJoCo steps at the switch time. Coulomb friction is refused by scenario validation:
  MuJoCo's ``frictionloss`` is a soft constraint with stiction, not ``Fc sgn(q')``.
* **Stepping**: ``mj_step`` at ``sampling.period / sampling.substeps`` with
  ``plant.mujoco_integrator`` (default ``"rk4"``, MuJoCo's RK4; ``"euler"`` is MuJoCo's own
  default). A step that MuJoCo flags (a NaN or a huge acceleration, after which MuJoCo resets its
  state) raises `MujocoError`, and the run stops with ``SimulationError(kind="plant_failed")``
  carrying its partial run.

Examples
--------
>>> import numpy as np
>>> from adaptarm import mujoco_plant, robots
>>> arm = mujoco_plant.MujocoArm.two_link("kco89", robots.kco89_arm().parameters())
>>> q, qd, qdd = np.array([0.3, 1.2]), np.array([0.5, -1.0]), np.array([2.0, 1.0])
>>> bool(np.allclose(arm.inverse_dynamics(q, qd, qdd), robots.kco89_arm().rnea(q, qd, qdd), rtol=0, atol=1e-14))
True
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ._core import AdaptarmError, Scenario

__all__ = [
    "INTEGRATORS",
    "STANDARD_GRAVITY",
    "KCO89_RELATIVE_FROM_ABSOLUTE",
    "MujocoArm",
    "MujocoError",
    "mjcf_from_urdf",
    "describe",
    "mjcf_two_link",
    "scenario_with_plant",
    "two_link_bodies",
]

STANDARD_GRAVITY = (0.0, 0.0, -9.81)
"""adaptarm's gravity for a URDF robot without ``robot.gravity`` (m/s^2, world frame)."""

INTEGRATORS = {"rk4": "RK4", "euler": "Euler", "implicitfast": "implicitfast", "implicit": "implicit"}
"""``plant.mujoco_integrator`` -> MJCF ``<option integrator>``."""

KCO89_RELATIVE_FROM_ABSOLUTE = np.array([[1.0, 0.0], [-1.0, 1.0]])
"""``phi = A q``: MuJoCo's relative hinge angles from KCO89's absolute angles."""

PAYLOAD_BODY = "adaptarm_payload"
"""The name of the payload body a payload change fills (URDF arms)."""

_BODY_FIELDS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_sameframe", "body_subtreemass")
"""The model fields a payload change copies from the model after the change."""


class MujocoError(AdaptarmError):
    """MuJoCo refused a model adaptarm built, or flagged a step (NaN, a huge acceleration); or
    ``mujoco`` is too old. Inside a run it stops the run (``SimulationError`` of kind
    ``"plant_failed"`` with the partial run)."""


def _mujoco() -> Any:
    """The ``mujoco`` module, or an ImportError that says how to install it."""
    try:
        import mujoco  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - the test suite installs mujoco
        raise ImportError("plant.engine = \"mujoco\" needs the MuJoCo Python package: pip install 'adaptarm[mujoco]' (or pip install mujoco)") from e
    return mujoco


# ---------------------------------------------------------------------------------------------
# rotations


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's ``rpy``: ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (fixed axes x, y, z)."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by `angle` about the unit vector `axis` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def quaternion(r: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(w, x, y, z)`` of the rotation matrix `r` (Shepperd's method)."""
    t = np.trace(r)
    if t > 0.0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    v = np.array(q)
    return v / np.linalg.norm(v)


def _num(x: float) -> str:
    """A float as MJCF text that reads back bit for bit."""
    return repr(float(x))


def _nums(v: Sequence[float] | np.ndarray) -> str:
    return " ".join(_num(x) for x in v)


# ---------------------------------------------------------------------------------------------
# URDF -> MJCF


@dataclass
class _Link:
    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # inertia about the centre of mass, in the link frame
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))


@dataclass
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray
    rot: np.ndarray
    axis: np.ndarray


def _floats(text: str | None, n: int, default: float, what: str) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    try:
        v = np.array([float(x) for x in text.split()])
    except ValueError as e:
        raise MujocoError(f"URDF {what}: '{text}' is not {n} numbers") from e
    if v.size != n or not np.all(np.isfinite(v)):
        raise MujocoError(f"URDF {what}: '{text}' is not {n} finite numbers")
    return v


def _origin(el: ET.Element | None, what: str) -> tuple[np.ndarray, np.ndarray]:
    if el is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(el.get("xyz"), 3, 0.0, f"{what} xyz")
    rpy = _floats(el.get("rpy"), 3, 0.0, f"{what} rpy")
    return xyz, rpy_matrix(*rpy)


def _parse_urdf(text: str) -> tuple[str, dict[str, _Link], list[_Joint]]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise MujocoError(f"the URDF is not well-formed XML: {e}") from e
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        name = el.get("name", "")
        link = _Link(name)
        inertial = el.find("inertial")
        if inertial is not None:
            xyz, rot = _origin(inertial.find("origin"), f"link '{name}' inertial origin")
            mass_el = inertial.find("mass")
            link.mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
            i = inertial.find("inertia")
            if i is not None:
                g = {k: float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
                i_urdf = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
                # I_c in the link frame: R I_urdf R^T (the inertial origin's rotation)
                link.inertia = rot @ i_urdf @ rot.T
            link.com = xyz
        links[name] = link
    joints = []
    for el in root.findall("joint"):
        name = el.get("name", "")
        parent, child = el.find("parent"), el.find("child")
        xyz, rot = _origin(el.find("origin"), f"joint '{name}' origin")
        axis_el = el.find("axis")
        # URDF's default axis is x
        axis = np.array([1.0, 0.0, 0.0]) if axis_el is None else _floats(axis_el.get("xyz"), 3, 0.0, f"joint '{name}' axis")
        joints.append(
            _Joint(
                name,
                el.get("type", ""),
                parent.get("link", "") if parent is not None else "",
                child.get("link", "") if child is not None else "",
                xyz,
                rot,
                axis,
            )
        )
    return root.get("name", "robot"), links, joints


def mjcf_from_urdf(
    urdf: str,
    *,
    locked: dict[str, float] | None = None,
    gravity: Sequence[float] = STANDARD_GRAVITY,
    timestep: float = 1e-3,
    integrator: str = "rk4",
    damping: dict[str, float] | None = None,
    payload_on: str | None = None,
    payload: dict[str, Any] | None = None,
    visual: bool = False,
) -> str:
    """The MJCF model of a URDF arm, with its inertias exactly as the URDF gives them.

    One body per link (the root link is the world), nested as the joints say, children in
    byte-wise order of their joints' names (adaptarm's and Pinocchio's order); each link's inertia
    ``R I R^T`` about its centre of mass in the link frame as ``fullinertia``; one hinge or slide
    per revolute, continuous or prismatic joint, placed at the child link's origin with the URDF
    axis; a locked joint (`locked`) is a fixed body at its position. No geometry, contact, limit,
    armature or damping except `damping`.

    Parameters
    ----------
    urdf : str
        The URDF text.
    locked : dict of str to float, optional
        Joints fixed at the given positions (rad or m).
    gravity : sequence of 3 floats, optional
    timestep : float, optional
        MuJoCo's step (s).
    integrator : {"rk4", "euler", "implicitfast", "implicit"}, optional
    damping : dict of str to float, optional
        Viscous friction per joint (N m s / rad), as MuJoCo joint damping.
    payload_on : str, optional
        The link that carries a payload body (`PAYLOAD_BODY`, fixed in its frame).
    payload : dict, optional
        ``mass``, ``com`` and ``inertia`` (``[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` about the payload's
        centre of mass in the link's axes) of the payload body; absent: a massless one.
    visual : bool, optional
        Add shapes to look at in MuJoCo's viewer (a sphere per joint, a capsule per link): no
        mass (``inertiafromgeom="false"``) and no contact (``contype = conaffinity = 0``).

    Returns
    -------
    str

    Raises
    ------
    MujocoError
        A URDF adaptarm's loader would refuse too (not a tree, a floating or planar joint, an
        unknown link), an unknown locked joint, or an unknown integrator.
    """
    if integrator not in INTEGRATORS:
        raise MujocoError(f"plant.mujoco_integrator = \"{integrator}\"; allowed: {', '.join(INTEGRATORS)}")
    locked = dict(locked or {})
    damping = dict(damping or {})
    name, links, joints = _parse_urdf(urdf)
    children: dict[str, list[_Joint]] = {}
    child_of: dict[str, _Joint] = {}
    for j in joints:
        if j.parent not in links or j.child not in links:
            raise MujocoError(f"URDF joint '{j.name}' connects unknown links '{j.parent}' -> '{j.child}'")
        if j.child in child_of:
            raise MujocoError(f"URDF link '{j.child}' is the child of two joints: not a tree")
        child_of[j.child] = j
        children.setdefault(j.parent, []).append(j)
    roots = [n for n in links if n not in child_of]
    if len(roots) != 1:
        raise MujocoError(f"the URDF has {len(roots)} root links {roots}; adaptarm needs exactly one")
    moving = {j.name for j in joints if j.kind in ("revolute", "continuous", "prismatic")}
    unknown = sorted(set(locked) - moving)
    if unknown:
        raise MujocoError(f"locked joints {unknown} are not moving joints of the URDF ({sorted(moving)})")

    lines = [
        f'<mujoco model="{_xml(name)}">',
        '  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" fusestatic="false" boundmass="0" boundinertia="0" autolimits="true"/>',
        f'  <option timestep="{_num(timestep)}" integrator="{INTEGRATORS[integrator]}" gravity="{_nums(gravity)}"/>',
        "  <worldbody>",
    ]

    def body(link_name: str, joint: _Joint, depth: int) -> None:
        pad = "  " * depth
        rot, pos = joint.rot, joint.xyz
        axis = joint.axis / max(np.linalg.norm(joint.axis), 1e-300)
        moves = joint.kind in ("revolute", "continuous", "prismatic") and joint.name not in locked
        if joint.kind in ("revolute", "continuous") and joint.name in locked:
            rot = rot @ axis_angle_matrix(axis, locked[joint.name])
        elif joint.kind == "prismatic" and joint.name in locked:
            pos = pos + rot @ (axis * locked[joint.name])
        elif joint.kind not in ("revolute", "continuous", "prismatic", "fixed"):
            raise MujocoError(f"URDF joint '{joint.name}' is of type '{joint.kind}'; adaptarm (and this MJCF) take revolute, continuous, prismatic and fixed joints")
        lines.append(f'{pad}<body name="{_xml(link_name)}" pos="{_nums(pos)}" quat="{_nums(quaternion(rot))}">')
        if moves:
            kind = "slide" if joint.kind == "prismatic" else "hinge"
            extra = f' damping="{_num(damping[joint.name])}"' if damping.get(joint.name, 0.0) > 0.0 else ""
            lines.append(f'{pad}  <joint name="{_xml(joint.name)}" type="{kind}" axis="{_nums(axis)}" limited="false"{extra}/>')
        link = links[link_name]
        if visual:
            lines.append(f'{pad}  <geom type="sphere" size="0.03" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>')
            for child in children.get(link_name, []):
                if np.linalg.norm(child.xyz) > 1e-6:
                    lines.append(f'{pad}  <geom type="capsule" fromto="0 0 0 {_nums(child.xyz)}" size="0.02" contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>')
        if link.mass > 0.0 or np.any(link.inertia != 0.0):
            lines.append(f"{pad}  " + _inertial(link.mass, link.com, link.inertia))
        if payload_on == link_name:
            lines.append(f'{pad}  <body name="{PAYLOAD_BODY}">')
            lines.append(f"{pad}    " + _payload_inertial(payload))
            lines.append(f"{pad}  </body>")
        for child in sorted(children.get(link_name, []), key=lambda j: j.name.encode()):
            body(child.child, child, depth + 1)
        lines.append(f"{pad}</body>")

    for child in sorted(children.get(roots[0], []), key=lambda j: j.name.encode()):
        body(child.child, child, 2)
    if payload_on is not None and payload_on not in links:
        raise MujocoError(f"the payload's link '{payload_on}' is not a link of the URDF")
    lines.append("  </worldbody>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def _xml(text: str) -> str:
    return text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").replace(">", "&gt;")


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray) -> str:
    """``<inertial>`` with the inertia about the centre of mass in the body frame."""
    i = inertia
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return f'<inertial pos="{_nums(com)}" mass="{_num(mass)}" fullinertia="{_nums(full)}"/>'


def _payload_inertial(payload: dict[str, Any] | None) -> str:
    if payload is None:
        return '<inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>'
    com = np.array(payload.get("com", [0.0, 0.0, 0.0]), dtype=float)
    ixx, ixy, iyy, ixz, iyz, izz = payload.get("inertia", [0.0] * 6)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    if not np.any(inertia):
        return f'<inertial pos="{_nums(com)}" mass="{_num(payload["mass"])}" diaginertia="0 0 0"/>'
    return _inertial(float(payload["mass"]), com, inertia)


# ---------------------------------------------------------------------------------------------
# the closed-form arms


def two_link_bodies(k1: float, j2: float, a: float, b: float, l1: float) -> tuple[tuple[float, float], tuple[float, np.ndarray, float]]:
    """Bodies of a planar two-link arm (relative angles, vertical axes) whose mass matrix is

    ``H = [[k1 + j2 + 2 (a c2 - b s2), j2 + a c2 - b s2], [j2 + a c2 - b s2, j2]]``

    with ``k1 = J1 + m2 l1^2`` (link 1 about joint 1 with link 2's mass at the elbow), ``j2`` link
    2 about joint 2, ``(a, b) = l1 m2 (c2x, c2y)``. Link 1's centre of mass is on joint 1's axis;
    link 2's mass is the middle of the masses that keep both links' moments positive,
    ``(a^2 + b^2) / (l1^2 j2) < m2 < k1 / l1^2``.

    Returns
    -------
    ((m1, izz1), (m2, c2, izz2))
        Masses, link 2's centre of mass (in its frame) and the moments about the centres of mass.

    Raises
    ------
    MujocoError
        When no bodies exist: ``a^2 + b^2 >= k1 j2`` (then ``H`` is singular somewhere), or a
        moment that is not positive.
    """
    if not (k1 > 0.0 and j2 > 0.0 and l1 > 0.0) or a * a + b * b >= k1 * j2:
        raise MujocoError(
            f"no planar two-link bodies have these parameters (k1 = {k1:g}, j2 = {j2:g}, l1 m2 c2 = ({a:g}, {b:g})): "
            "they need k1 > 0, j2 > 0 and (l1 m2 c2x)^2 + (l1 m2 c2y)^2 < k1 j2 (a mass matrix positive definite at every angle)"
        )
    lo, hi = (a * a + b * b) / (l1 * l1 * j2), k1 / (l1 * l1)
    m2 = 0.5 * (lo + hi)
    c2 = np.array([a / (l1 * m2), b / (l1 * m2), 0.0])
    izz2 = j2 - m2 * float(c2 @ c2)
    izz1 = k1 - m2 * l1 * l1
    return (m2, izz1), (m2, c2, izz2)


def mjcf_two_link(
    kind: str,
    parameters: Sequence[float],
    *,
    link_lengths: Sequence[float] = (0.5, 0.5),
    timestep: float = 1e-3,
    integrator: str = "rk4",
    damping: Sequence[float] | None = None,
) -> str:
    """The MJCF model of a closed-form arm of the papers.

    ``kind = "kco89"``: KCO89's arm (``theta1 .. theta4``; absolute angles, so MuJoCo's hinges are
    ``phi = A q`` with `KCO89_RELATIVE_FROM_ABSOLUTE`): ``k1 = theta1``, ``j2 = theta2``,
    ``(a, b) = (theta3, -theta4)``. ``kind = "pt01"``: PT01's arm (``p1 .. p3``, relative angles):
    ``k1 = p1 - p2``, ``j2 = p2``, ``(a, b) = (p3, 0)``. Both move in a horizontal plane (hinges
    about z, no gravity). `damping` is viscous friction in adaptarm's coordinates: joint damping for
    PT01, a fixed tendon along each absolute angle (``q1 = phi1``, ``q2 = phi1 + phi2``) for KCO89.

    Parameters
    ----------
    kind : {"kco89", "pt01"}
    parameters : sequence of float
    link_lengths : sequence of 2 floats, optional
        ``l1`` sets the elbow (the bodies depend on it, the dynamics do not); ``l2`` is unused.
    timestep, integrator
        As `mjcf_from_urdf`.
    damping : sequence of 2 floats, optional

    Returns
    -------
    str
    """
    p = [float(x) for x in parameters]
    if kind == "kco89":
        if len(p) != 4:
            raise MujocoError(f"the KCO89 arm has 4 parameters, not {len(p)}")
        k1, j2, a, b = p[0], p[1], p[2], -p[3]
    elif kind == "pt01":
        if len(p) != 3:
            raise MujocoError(f"the PT01 arm has 3 parameters, not {len(p)}")
        k1, j2, a, b = p[0] - p[1], p[1], p[2], 0.0
    else:
        raise MujocoError(f"robot.kind = \"{kind}\" is not a closed-form arm (\"kco89\" or \"pt01\")")
    if integrator not in INTEGRATORS:
        raise MujocoError(f"plant.mujoco_integrator = \"{integrator}\"; allowed: {', '.join(INTEGRATORS)}")
    l1 = float(link_lengths[0])
    (m1, izz1), (m2, c2, izz2) = two_link_bodies(k1, j2, a, b, l1)
    fv = [0.0, 0.0] if damping is None else [float(x) for x in damping]
    joint_damping = fv if kind == "pt01" else [0.0, 0.0]

    def jd(i: int) -> str:
        return f' damping="{_num(joint_damping[i])}"' if joint_damping[i] > 0.0 else ""

    lines = [
        f'<mujoco model="{kind}">',
        '  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" fusestatic="false" boundmass="0" boundinertia="0" autolimits="true"/>',
        f'  <option timestep="{_num(timestep)}" integrator="{INTEGRATORS[integrator]}" gravity="0 0 0"/>',
        "  <worldbody>",
        '    <body name="link1">',
        f'      <joint name="joint1" type="hinge" axis="0 0 1" limited="false"{jd(0)}/>',
        f'      <inertial pos="0 0 0" mass="{_num(m1)}" diaginertia="{_nums([izz1, izz1, izz1])}"/>',
        f'      <body name="link2" pos="{_num(l1)} 0 0">',
        f'        <joint name="joint2" type="hinge" axis="0 0 1" limited="false"{jd(1)}/>',
        f'        <inertial pos="{_nums(c2)}" mass="{_num(m2)}" diaginertia="{_nums([izz2, izz2, izz2])}"/>',
        "      </body>",
        "    </body>",
        "  </worldbody>",
    ]
    if kind == "kco89" and any(x > 0.0 for x in fv):
        # q = A^-1 phi: q1 = phi1, q2 = phi1 + phi2; a tendon of length q_i with damping Fv_i
        # applies -Fv_i q_i' along q_i, i.e. adaptarm's friction in absolute angles
        inv = np.linalg.inv(KCO89_RELATIVE_FROM_ABSOLUTE)
        lines.append("  <tendon>")
        for i, name in enumerate(["q1_absolute", "q2_absolute"]):
            if fv[i] > 0.0:
                lines.append(f'    <fixed name="{name}" damping="{_num(fv[i])}">')
                for j, joint in enumerate(["joint1", "joint2"]):
                    if inv[i, j] != 0.0:
                        lines.append(f'      <joint joint="{joint}" coef="{_num(inv[i, j])}"/>')
                lines.append("    </fixed>")
        lines.append("  </tendon>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# the plant


def _per_joint(value: Any, names: Sequence[str]) -> list[float]:
    if value is None:
        return [0.0] * len(names)
    if isinstance(value, (int, float)):
        return [float(value)] * len(names)
    return [float(x) for x in value]


class MujocoArm:
    """An arm in MuJoCo, seen in adaptarm's joint coordinates.

    It holds the ``mujoco.MjModel`` (`model`) and ``mujoco.MjData`` (`data`) of an MJCF model and
    the map between adaptarm's coordinates ``q`` (its joint order; KCO89's absolute angles) and
    MuJoCo's ``phi = A q``: `qpos_address` and `dof_address` say where each of adaptarm's joints is
    in ``qpos``/``qvel``/``qfrc_applied``, `q_from_mujoco` is ``A^-1`` and `tau_to_mujoco` is
    ``A^-T`` (``None`` when ``A`` is the identity).

    adaptarm's engine drives it from Rust (``plant.engine = "mujoco"``): it calls `reset` once,
    writes the held torque into ``data.qfrc_applied``, calls `step` once per control period (or
    per MuJoCo step when a disturbance must be evaluated in between) and reads ``data.qpos`` and
    ``data.qvel``; `set_segment` switches a payload. A loop of one's own uses `set_torque`,
    `step` and `state` (see ``examples/mujoco_loop.py``).

    Parameters
    ----------
    mjcf : str
        The model.
    joints : sequence of str
        MuJoCo's joint names for adaptarm's coordinates, in adaptarm's order.
    names : sequence of str, optional
        adaptarm's joint names (default `joints`).
    relative_from_absolute : (n, n) array, optional
        ``A`` of ``phi = A q`` (default the identity).
    after : str, optional
        The MJCF model after a payload change (same bodies, other inertias).
    substeps : int, optional
        MuJoCo steps per control period (the engine passes it to `step`).

    Attributes
    ----------
    model, data, mjcf, joint_names, qpos_address, dof_address, q_from_mujoco, tau_to_mujoco,
    substeps, integrator
    """

    def __init__(
        self,
        mjcf: str,
        joints: Sequence[str],
        *,
        names: Sequence[str] | None = None,
        relative_from_absolute: np.ndarray | None = None,
        after: str | None = None,
        substeps: int = 1,
    ) -> None:
        mujoco = _mujoco()
        self._mujoco = mujoco
        self.mjcf = mjcf
        self.model = _compile(mujoco, mjcf, "the model")
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        self.joint_names = list(names if names is not None else joints)
        ids = []
        for j in joints:
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)
            if jid < 0:
                raise MujocoError(f"the MuJoCo model has no joint '{j}'")
            ids.append(jid)
        self.qpos_address = [int(self.model.jnt_qposadr[i]) for i in ids]
        self.dof_address = [int(self.model.jnt_dofadr[i]) for i in ids]
        if self.model.nv != len(ids) or self.model.nq != len(ids):
            raise MujocoError(f"the MuJoCo model has nq = {self.model.nq}, nv = {self.model.nv}; adaptarm's arm has {len(ids)} joints")
        n = len(ids)
        a = None if relative_from_absolute is None else np.asarray(relative_from_absolute, dtype=float)
        if a is not None and np.array_equal(a, np.eye(n)):
            a = None
        self._a = a
        self.q_from_mujoco = None if a is None else np.linalg.inv(a)
        self.tau_to_mujoco = None if a is None else np.linalg.inv(a).T
        self.substeps = int(substeps)
        self.integrator = {v: k for k, v in INTEGRATORS.items()}.get(
            {0: "Euler", 1: "RK4", 2: "implicit", 3: "implicitfast"}.get(int(self.model.opt.integrator), ""), "other"
        )
        self._segments = [{f: np.array(getattr(self.model, f)) for f in _BODY_FIELDS if hasattr(self.model, f)}]
        self.after_mjcf = after
        if after is not None:
            m2 = _compile(mujoco, after, "the model after the payload change")
            if m2.nbody != self.model.nbody or m2.nv != self.model.nv:
                raise MujocoError("the model after the payload change has other bodies or joints than the model before it")
            self._segments.append({f: np.array(getattr(m2, f)) for f in self._segments[0]})
        self.segment = 0
        w = mujoco.mjtWarning
        self._bad = [(int(w.mjWARN_BADQPOS), "position"), (int(w.mjWARN_BADQVEL), "velocity"), (int(w.mjWARN_BADQACC), "acceleration")]
        # live views and the step in force, read once: each attribute of MuJoCo's bindings costs
        # about a microsecond
        self._warnings = self.data.warning.number
        self._timestep = float(self.model.opt.timestep)

    # -- the engine's calls ---------------------------------------------------------------------

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Starts at ``(q, q')`` (adaptarm's coordinates) at ``t = 0``, before any payload change."""
        self._mujoco.mj_resetData(self.model, self.data)
        self._warnings = self.data.warning.number
        self.set_segment(0)
        self._set_state(self.data, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        self._mujoco.mj_forward(self.model, self.data)

    def step(self, t0: float, t1: float, substeps: int | None = None) -> None:
        """Advances from `t0` to `t1` by `substeps` (default `substeps`) equal ``mj_step``s with the
        torque in ``data.qfrc_applied`` held.

        Raises
        ------
        MujocoError
            MuJoCo flagged a NaN, an infinity or a huge value in the position, velocity or
            acceleration (it then resets its state, which adaptarm never silently accepts).
        """
        n = self.substeps if substeps is None else int(substeps)
        h = (t1 - t0) / n
        if h != self._timestep:
            self.model.opt.timestep = self._timestep = h
        warnings = self._warnings
        before = warnings.tolist()
        self._mujoco.mj_step(self.model, self.data, n)
        after = warnings.tolist()
        if after != before:
            flagged = [name for i, name in self._bad if after[i] != before[i]]
            if flagged:
                raise MujocoError(
                    f"MuJoCo flagged a NaN, infinity or huge value in the {' and '.join(flagged)} between t = {t0:g} and {t1:g} s "
                    "(and reset its state, which adaptarm does not accept)"
                )

    def set_segment(self, segment: int) -> None:
        """Switches to the inertias before (0) or after (1) the payload change."""
        segment = min(int(segment), len(self._segments) - 1)
        if segment == self.segment:
            return
        for f, v in self._segments[segment].items():
            getattr(self.model, f)[...] = v
        self.segment = segment

    # -- a loop of one's own --------------------------------------------------------------------

    def set_torque(self, tau: np.ndarray) -> None:
        """Holds the joint torque `tau` (adaptarm's coordinates) over the next steps."""
        tau = np.asarray(tau, dtype=float)
        self.data.qfrc_applied[self.dof_address] = tau if self.tau_to_mujoco is None else self.tau_to_mujoco @ tau

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, q')`` now, in adaptarm's coordinates."""
        phi = self.data.qpos[self.qpos_address]
        phid = self.data.qvel[self.dof_address]
        if self.q_from_mujoco is None:
            return phi.copy(), phid.copy()
        return self.q_from_mujoco @ phi, self.q_from_mujoco @ phid

    # -- MuJoCo's dynamics in adaptarm's coordinates (for checks) -------------------------------

    def _set_state(self, data: Any, q: np.ndarray, qd: np.ndarray) -> None:
        a = self._a
        data.qpos[self.qpos_address] = q if a is None else a @ q
        data.qvel[self.dof_address] = qd if a is None else a @ qd

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """MuJoCo's ``mj_inverse`` in adaptarm's coordinates: ``A^T qfrc_inverse(A q, A q', A q'')``
        (the torque that gives `qdd`, passive forces such as damping included)."""
        d = self._scratch
        self._set_state(d, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        qdd = np.asarray(qdd, dtype=float)
        d.qacc[self.dof_address] = qdd if self._a is None else self._a @ qdd
        self._mujoco.mj_inverse(self.model, d)
        f = d.qfrc_inverse[self.dof_address]
        return f.copy() if self._a is None else self._a.T @ f

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's ``mj_fullM`` in adaptarm's coordinates: ``A^T M(A q) A``."""
        d = self._scratch
        n = len(self.dof_address)
        self._set_state(d, np.asarray(q, dtype=float), np.zeros(n))
        self._mujoco.mj_forward(self.model, d)
        full = np.zeros((self.model.nv, self.model.nv))
        self._mujoco.mj_fullM(self.model, d, full)
        m = full[np.ix_(self.dof_address, self.dof_address)]
        return m if self._a is None else self._a.T @ m @ self._a

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """MuJoCo's ``mj_forward`` acceleration for the torque `tau`, in adaptarm's coordinates."""
        d = self._scratch
        self._set_state(d, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
        tau = np.asarray(tau, dtype=float)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self.dof_address] = tau if self.tau_to_mujoco is None else self.tau_to_mujoco @ tau
        self._mujoco.mj_forward(self.model, d)
        a = d.qacc[self.dof_address]
        return a.copy() if self.q_from_mujoco is None else self.q_from_mujoco @ a

    # -- constructors ---------------------------------------------------------------------------

    @classmethod
    def two_link(
        cls,
        kind: str,
        parameters: Sequence[float],
        *,
        link_lengths: Sequence[float] = (0.5, 0.5),
        timestep: float = 1e-3,
        integrator: str = "rk4",
        damping: Sequence[float] | None = None,
        after: Sequence[float] | None = None,
        substeps: int = 1,
    ) -> "MujocoArm":
        """A closed-form arm of the papers (`mjcf_two_link`), in adaptarm's coordinates (KCO89:
        absolute angles ``q1_absolute``, ``q2_absolute``; PT01: ``joint1``, ``joint2``); `after`:
        its parameters after a payload change."""
        kw: dict[str, Any] = dict(link_lengths=link_lengths, timestep=timestep, integrator=integrator, damping=damping)
        mjcf = mjcf_two_link(kind, parameters, **kw)
        after_mjcf = None if after is None else mjcf_two_link(kind, after, **kw)
        if kind == "kco89":
            return cls(mjcf, ["joint1", "joint2"], names=["q1_absolute", "q2_absolute"], relative_from_absolute=KCO89_RELATIVE_FROM_ABSOLUTE, after=after_mjcf, substeps=substeps)
        return cls(mjcf, ["joint1", "joint2"], after=after_mjcf, substeps=substeps)

    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike[str],
        *,
        joint_names: Sequence[str] | None = None,
        locked: dict[str, float] | None = None,
        gravity: Sequence[float] = STANDARD_GRAVITY,
        timestep: float = 1e-3,
        integrator: str = "rk4",
        damping: dict[str, float] | None = None,
        payload: dict[str, Any] | None = None,
        substeps: int = 1,
        visual: bool = False,
    ) -> "MujocoArm":
        """A URDF arm (`mjcf_from_urdf`; `urdf` is a path or the text itself). `joint_names` are
        adaptarm's joints in its order (default: the moving joints in MuJoCo's order, which is
        adaptarm's for a URDF); a `payload` (``mass``, ``com``, ``inertia``) goes on the last of
        them and switches on at `set_segment(1)`."""
        text = _urdf_text(urdf)
        if joint_names is None:
            probe = mjcf_from_urdf(text, locked=locked, gravity=gravity, timestep=timestep, integrator=integrator)
            mujoco = _mujoco()
            m = _compile(mujoco, probe, "the model")
            joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
        joint_names = list(joint_names)
        carrier = None
        if payload is not None:
            _, _, joints = _parse_urdf(text)
            carrier = next((j.child for j in joints if j.name == joint_names[-1]), None)
        kw: dict[str, Any] = dict(locked=locked, gravity=gravity, timestep=timestep, integrator=integrator, damping=damping, payload_on=carrier, visual=visual)
        mjcf = mjcf_from_urdf(text, payload=None, **kw)
        after = None if payload is None else mjcf_from_urdf(text, payload=payload, **kw)
        return cls(mjcf, joint_names, after=after, substeps=substeps)

    @classmethod
    def from_scenario(cls, scenario: Scenario | dict[str, Any] | str | os.PathLike[str], *, visual: bool = False) -> "MujocoArm":
        """The MuJoCo model of a scenario's plant: its robot, locked joints, gravity, viscous
        friction and payload change; MuJoCo's step ``sampling.period / sampling.substeps`` and
        integrator ``plant.mujoco_integrator`` (default ``"rk4"``).

        Parameters
        ----------
        scenario : Scenario, dict or path
        visual : bool, optional
            Shapes for MuJoCo's viewer (URDF arms; see `mjcf_from_urdf`).

        Returns
        -------
        MujocoArm

        Raises
        ------
        MujocoError
            A model MuJoCo refuses (e.g. a moving link without mass).
        ScenarioError
            An invalid scenario.
        """
        if not isinstance(scenario, Scenario):
            from ._core import load_scenario

            scenario = Scenario.from_dict(scenario) if isinstance(scenario, dict) else load_scenario(scenario)
        d = scenario.to_dict()
        robot, plant, sampling = d["robot"], d.get("plant", {}), d.get("sampling", {})
        substeps = int(sampling.get("substeps", 1))
        timestep = float(sampling.get("period", 1e-3)) / substeps
        integrator = plant.get("mujoco_integrator", "rk4")
        names = scenario.robot().joint_names
        viscous = _per_joint(plant.get("viscous"), names)
        payload = plant.get("payload")
        kind = robot["kind"]
        if kind in ("kco89", "pt01"):
            from ._core import kco89_arm, pt01_arm

            params = robot.get("parameters") or list((kco89_arm() if kind == "kco89" else pt01_arm()).parameters())
            after = None if payload is None else payload.get("parameters")
            return cls.two_link(kind, params, timestep=timestep, integrator=integrator, damping=viscous, after=after, substeps=substeps)
        path = Path(robot["urdf"])
        if not path.is_absolute():
            path = Path(scenario.base_dir) / path
        fixed = robot.get("fixed_joints", [])
        positions = robot.get("fixed_positions", [0.0] * len(fixed))
        return cls.from_urdf(
            path,
            joint_names=names,
            locked=dict(zip(fixed, positions)),
            gravity=robot.get("gravity", STANDARD_GRAVITY),
            timestep=timestep,
            integrator=integrator,
            damping={n: f for n, f in zip(names, viscous) if f > 0.0},
            payload=None if payload is None or payload.get("mass") is None else payload,
            substeps=substeps,
            visual=visual,
        )

    def __repr__(self) -> str:
        return f"MujocoArm(joints={self.joint_names}, integrator={self.integrator!r}, timestep={self.model.opt.timestep:g}, substeps={self.substeps})"


def scenario_with_plant(scenario: Scenario, engine: str = "mujoco") -> tuple[Scenario, list[str]]:
    """`scenario` with ``plant.engine = engine`` (what ``--plant`` does on the command line), and
    what else had to change, in words.

    MuJoCo integrates the arm itself, so a continuous-time scenario (KCO89's) becomes sampled at
    its period with a zero-order hold on the torque, and DOP853 becomes RK4 (MuJoCo's step is
    ``sampling.period / sampling.substeps``). For ``engine = "adaptarm"`` the MuJoCo fields are
    removed and nothing else changes.

    Parameters
    ----------
    scenario : Scenario
    engine : {"mujoco", "adaptarm"}

    Returns
    -------
    (Scenario, list of str)

    Raises
    ------
    ScenarioError
        When the result has mistakes (e.g. Coulomb friction, which MuJoCo cannot express as
        adaptarm models it).

    Examples
    --------
    >>> import adaptarm
    >>> s, notes = scenario_with_plant(adaptarm.scenarios.load("kco89"))
    >>> s.get("plant.engine"), s.get("sampling.mode")
    ('mujoco', 'sampled')
    """
    if engine == "adaptarm":
        return scenario.with_values({"plant.engine": "adaptarm", "plant.mujoco_integrator": None}), []
    changes: dict[str, Any] = {"plant.engine": engine}
    notes: list[str] = []
    period = scenario.get("sampling.period")
    if scenario.get("sampling.mode") == "continuous":
        changes["sampling.mode"] = "sampled"
        notes.append(
            f"sampling.mode = \"sampled\": MuJoCo integrates the arm itself, so the controller of this continuous-time scenario runs every {period:g} s with a zero-order hold on the torque"
        )
    if scenario.get("sampling.integrator") == "dop853":
        changes.update({"sampling.integrator": "rk4", "sampling.rtol": None, "sampling.atol": None})
        notes.append(f"sampling.integrator = \"rk4\": MuJoCo has no adaptive step; it steps every {period:g} s / sampling.substeps")
    return scenario.with_values(changes), notes


def describe(scenario: Scenario) -> str:
    """One line on the scenario's plant: ``"adaptarm's own plant (RK4, 1 step per period)"`` or
    ``"MuJoCo 3.x (RK4, step 0.001 s)"``.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    str
    """
    substeps = scenario.get("sampling.substeps", 1)
    period = scenario.get("sampling.period")
    if scenario.get("plant.engine", "adaptarm") != "mujoco":
        integ = scenario.get("sampling.integrator")
        return f"adaptarm's own plant ({integ}, step {period / substeps:g} s)" if integ == "rk4" else f"adaptarm's own plant ({integ})"
    try:
        version = _mujoco().__version__
    except ImportError:
        version = "(not installed)"
    return f"MuJoCo {version} ({scenario.get('plant.mujoco_integrator', 'rk4')}, mj_step of {period / substeps:g} s)"


def _urdf_text(urdf: str | os.PathLike[str]) -> str:
    if isinstance(urdf, os.PathLike) or (isinstance(urdf, str) and "<" not in urdf):
        return Path(urdf).read_text()
    return str(urdf)


def _compile(mujoco: Any, mjcf: str, what: str) -> Any:
    try:
        return mujoco.MjModel.from_xml_string(mjcf)
    except ValueError as e:
        raise MujocoError(f"MuJoCo refuses {what}: {e}".strip()) from e
