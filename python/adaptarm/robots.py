"""Ready-made arms: the closed-form arms of the source papers and the built-in demonstration URDF.

Examples
--------
>>> from adaptarm import robots
>>> robots.kco89_arm().parameters()
array([0.15 , 0.04 , 0.03 , 0.025])
>>> robots.demo_arm().dof
4
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ._core import Robot
from ._core import kco89_arm as _kco89_arm
from ._core import pt01_arm as _pt01_arm

__all__ = ["DEMO_URDF", "demo_arm", "demo_urdf_path", "kco89_arm", "pt01_arm"]

DEMO_URDF = "demo_arm.urdf"
"""File name of the built-in demonstration arm inside ``adaptarm/data``."""


def kco89_arm() -> Robot:
    """The 2-link arm of Kelly, Carelli & Ortega 1989 (section 4.4).

    Absolute joint angles, horizontal plane (no gravity), 4 parameters
    ``theta = (0.15, 0.04, 0.03, 0.025)``:
    ``theta1 q1'' + (theta3 c21 + theta4 s21) q2'' - theta3 s21 q2'^2 + theta4 c21 q2'^2 = tau1`` and
    ``(theta3 c21 + theta4 s21) q1'' + theta2 q2'' + theta3 s21 q1'^2 - theta4 c21 q1'^2 = tau2``
    with ``c21 = cos(q2 - q1)``, ``s21 = sin(q2 - q1)``.

    Returns
    -------
    Robot

    Examples
    --------
    >>> arm = kco89_arm()
    >>> arm.num_parameters, arm.base_parameters().count
    (4, 4)
    """
    return _kco89_arm()


def pt01_arm() -> Robot:
    """The 2-link direct-drive arm of Pagilla & Tomizuka 2001.

    Relative joint angles, horizontal plane (no gravity), 3 parameters ``p = (3.5, 0.3, 0.45)``:
    ``H = [[p1 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]]``.

    Returns
    -------
    Robot

    Examples
    --------
    >>> arm = pt01_arm()
    >>> arm.num_parameters, arm.base_parameters().count
    (3, 3)
    """
    return _pt01_arm()


def demo_urdf_path() -> Path:
    """Path of the built-in demonstration URDF that ships inside the package.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> demo_urdf_path().name
    'demo_arm.urdf'
    """
    return Path(str(resources.files("adaptarm").joinpath("data", DEMO_URDF)))


def demo_arm() -> Robot:
    """The built-in demonstration arm: column yaw, shoulder pitch, prismatic forearm, oblique wrist.

    Returns
    -------
    Robot

    Examples
    --------
    >>> demo_arm().joint_names
    ['column_yaw', 'shoulder_pitch', 'forearm_slide', 'wrist_roll']
    """
    return Robot.from_urdf(demo_urdf_path())
