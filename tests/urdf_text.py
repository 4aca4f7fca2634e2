"""Small URDF documents written by the tests (helpers, not a test module)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Link:
    name: str
    mass: float | str = 1.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] | None = (0.01, 0.0, 0.0, 0.01, 0.0, 0.01)
    """ixx, ixy, ixz, iyy, iyz, izz (about the centre of mass); None for a link without <inertial>."""

    def xml(self) -> str:
        if self.inertia is None:
            return f'  <link name="{self.name}"/>\n'
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia
        x, y, z = self.com
        return (
            f'  <link name="{self.name}">\n'
            f'    <inertial>\n'
            f'      <origin xyz="{x} {y} {z}" rpy="0 0 0"/>\n'
            f'      <mass value="{self.mass}"/>\n'
            f'      <inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>\n'
            f'    </inertial>\n'
            f'  </link>\n'
        )


@dataclass
class Joint:
    name: str
    parent: str
    child: str
    kind: str = "revolute"
    xyz: tuple[float, float, float] | tuple[str, str, str] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def xml(self) -> str:
        x, y, z = self.xyz
        r, p, w = self.rpy
        a, b, c = self.axis
        limit = '    <limit lower="-3" upper="3" effort="10" velocity="3"/>\n' if self.kind in ("revolute", "prismatic") else ""
        axis = f'    <axis xyz="{a} {b} {c}"/>\n' if self.kind != "fixed" else ""
        return (
            f'  <joint name="{self.name}" type="{self.kind}">\n'
            f'    <parent link="{self.parent}"/>\n'
            f'    <child link="{self.child}"/>\n'
            f'    <origin xyz="{x} {y} {z}" rpy="{r} {p} {w}"/>\n'
            f"{axis}{limit}"
            f"  </joint>\n"
        )


def urdf(name: str, links: list[Link], joints: list[Joint]) -> str:
    """A URDF document with these links and joints."""
    body = "".join(link.xml() for link in links) + "".join(j.xml() for j in joints)
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}</robot>\n'


def chain(n: int = 2, **link_overrides) -> str:
    """A planar chain of `n` revolute joints about z, links 0.5 m long (a valid model)."""
    links = [Link("base", inertia=None)] + [Link(f"l{i}", com=(0.25, 0.0, 0.0)) for i in range(1, n + 1)]
    for i, over in link_overrides.items():
        links[int(i[1:])] = over
    joints = [Joint(f"j{i}", f"l{i - 1}" if i > 1 else "base", f"l{i}", xyz=(0.5 if i > 1 else 0.0, 0, 0)) for i in range(1, n + 1)]
    return urdf("chain", links, joints)


def planar_2r(
    com2: tuple[float, float, float],
    *,
    mass1: float = 2.0,
    inertia1: tuple[float, float, float] = (0.001, 0.04, 0.04),
    mass2: float = 1.0,
    inertia2: tuple[float, float, float] = (0.001, 0.02, 0.02),
    l1: float = 0.5,
) -> str:
    """A planar 2R arm moving in a horizontal plane (both joint axes along z, parallel to gravity,
    so G = 0), relative joint angles: link 1 of length `l1` with its centre of mass at `l1 / 2` on
    the line of the links, link 2 with its centre of mass at `com2` in its own frame. Inertias are
    principal moments `(ixx, iyy, izz)` about the centres of mass."""
    a, b, c = inertia1
    d, e, f = inertia2
    links = [
        Link("base", inertia=None),
        Link("link1", mass=mass1, com=(l1 / 2, 0.0, 0.0), inertia=(a, 0.0, 0.0, b, 0.0, c)),
        Link("link2", mass=mass2, com=com2, inertia=(d, 0.0, 0.0, e, 0.0, f)),
    ]
    joints = [
        Joint("joint1", "base", "link1"),
        Joint("joint2", "link1", "link2", xyz=(l1, 0.0, 0.0)),
    ]
    return urdf("planar_2r", links, joints)


def kco89_urdf() -> str:
    """The KCO89 arm (Kelly, Carelli & Ortega 1989, section 4.4) as a URDF, in relative angles:
    `theta = (0.15, 0.04, 0.03, 0.025)` with `theta1 = Izz1 + m2 l1^2` (about joint 1),
    `theta2 = Izz2` (about joint 2), `theta3 = l1 m2 cx2`, `theta4 = -l1 m2 cy2`; link 2's centre of
    mass is off the line of the links."""
    l1, m2, cx, cy = 0.5, 0.2, 0.3, -0.25
    izz2 = 0.04 - m2 * (cx * cx + cy * cy)
    izz1 = 0.15 - m2 * l1 * l1 - 1.0 * (l1 / 2) ** 2
    return planar_2r((cx, cy, 0.0), mass1=1.0, inertia1=(0.001, izz1, izz1), mass2=m2, inertia2=(0.005, 0.005, izz2), l1=l1)


def pt01_urdf() -> str:
    """The PT01 arm (Pagilla & Tomizuka 2001) as a URDF: `p = (3.5, 0.3, 0.45)` with
    `p1 = Izz1 + m2 l1^2 + Izz2`, `p2 = Izz2`, `p3 = l1 m2 cx2`; link 2's centre of mass on the
    line of the links (`cy2 = 0`), link lengths 0.5 m."""
    l1, m2, cx = 0.5, 4.5, 0.2
    izz2 = 0.3 - m2 * cx * cx
    izz1 = 3.5 - 0.3 - m2 * l1 * l1 - 3.0 * (l1 / 2) ** 2
    return planar_2r((cx, 0.0, 0.0), mass1=3.0, inertia1=(0.05, izz1, izz1), mass2=m2, inertia2=(0.01, izz2, izz2), l1=l1)
