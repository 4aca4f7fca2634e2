"""The ``adaptarm`` command line.

``adaptarm info [URDF]`` prints an arm's dimensions, its parameter and base-parameter counts and
how well its computed dynamics satisfy the closed-form identities at random states. Without a
URDF it uses the built-in demonstration arm; ``--builtin kco89`` or ``--builtin pt01`` selects a
closed-form arm of the papers instead.

Exit status: 0 when every identity holds to the tolerance, 1 when one does not, 2 for a usage
error or a model that cannot be loaded.

Examples
--------
>>> from adaptarm.cli import main
>>> main(["info", "--builtin", "kco89", "--samples", "3"])  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from . import robots
from ._core import AdaptarmError, Robot, __version__

__all__ = ["Check", "IdentityReport", "check_identities", "main"]


@dataclass
class Check:
    """One identity and its worst residual over the sampled states.

    Attributes
    ----------
    name : str
        What is compared, as an equation.
    residual : float
        The largest absolute residual over the states.
    scale : float
        The largest magnitude of the compared quantities (the residual is judged relative to it).
    """

    name: str
    residual: float = 0.0
    scale: float = 0.0

    def update(self, residual: float, scale: float) -> None:
        """Keep the worst residual and the largest scale seen so far."""
        self.residual = max(self.residual, float(residual))
        self.scale = max(self.scale, float(scale))

    def passed(self, tol: float) -> bool:
        """Whether ``residual <= tol * max(1, scale)``."""
        return self.residual <= tol * max(1.0, self.scale)


@dataclass
class IdentityReport:
    """The dimensions of an arm and its identity checks.

    Attributes
    ----------
    name, dof, joint_names, num_parameters, base_count, base_names
        What the arm is.
    checks : list of Check
        The identities, worst residual each.
    """

    name: str
    dof: int
    joint_names: list[str]
    num_parameters: int
    base_count: int
    base_names: list[str]
    checks: list[Check] = field(default_factory=list)


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if np.size(x) else 0.0


def check_identities(robot: Robot, *, samples: int = 20, seed: int = 0, step: float = 1e-6) -> IdentityReport:
    """Evaluate the closed-form identities of the dynamics at random states.

    The identities: ``Y(q, qd, qd, qdd) theta = rnea(q, qd, qdd)``; ``Y(q, qd, b, a) theta =
    H a + C b + G`` (arms without friction parameters); ``H = H^T``; ``x^T (H' - 2C) x = 0`` with
    ``H'`` by a central difference along ``qd``; column ``j`` of ``H`` equals
    ``rnea(q, 0, e_j) - rnea(q, 0, 0)``; ``Y_p theta = H qd``; ``T = qd^T H qd / 2``;
    ``dU/dq = G`` by central differences.

    Parameters
    ----------
    robot : Robot
    samples : int, optional
        Number of random states (q, qd, qdd uniform in [-1, 1]).
    seed : int, optional
        Seed of the states.
    step : float, optional
        Step of the central differences.

    Returns
    -------
    IdentityReport

    Examples
    --------
    >>> rep = check_identities(robots.kco89_arm(), samples=3)
    >>> all(c.passed(1e-6) for c in rep.checks)
    True
    """
    rng = np.random.default_rng(seed)
    n = robot.dof
    theta = robot.parameters()
    has_extras = any(name.endswith((".viscous", ".coulomb", ".rotor_inertia")) for name in robot.parameter_names)
    base = robot.base_parameters()
    checks = {
        "regressor": Check("max |Y(q,qd,qd,qdd) theta - rnea(q,qd,qdd)|"),
        "slotine_li": Check("max |Y(q,qd,b,a) theta - (H a + C b + G)|"),
        "base": Check("max |Y_base values - Y theta|"),
        "symmetry": Check("max |H - H^T|"),
        "skew": Check("max |x^T (H' - 2C) x| (H' by central difference)"),
        "crba": Check("max |H[:, j] - (rnea(q,0,e_j) - rnea(q,0,0))|"),
        "momentum": Check("max |Y_p theta - H qd|"),
        "kinetic": Check("max |T - qd^T H qd / 2|"),
        "potential": Check("max |dU/dq - G| (central difference)"),
    }
    if has_extras:
        del checks["slotine_li"]
    zeros = np.zeros(n)
    for _ in range(samples):
        q, qd, qdd, a, b, x = (rng.uniform(-1.0, 1.0, n) for _ in range(6))
        tau = robot.rnea(q, qd, qdd)
        y = robot.regressor(q, qd, qd, qdd)
        checks["regressor"].update(_max_abs(y @ theta - tau), _max_abs(tau))
        h = robot.mass_matrix(q)
        c = robot.coriolis_matrix(q, qd)
        g = robot.gravity(q)
        if "slotine_li" in checks:
            ysl = robot.regressor(q, qd, b, a)
            rhs = h @ a + c @ b + g
            checks["slotine_li"].update(_max_abs(ysl @ theta - rhs), _max_abs(rhs))
        yb = base.regressor(robot, q, qd, qd, qdd)
        checks["base"].update(_max_abs(yb @ base.values - y @ theta), _max_abs(tau))
        checks["symmetry"].update(_max_abs(h - h.T), _max_abs(h))
        h_dot = (robot.mass_matrix(q + step * qd) - robot.mass_matrix(q - step * qd)) / (2.0 * step)
        skew = float(x @ (h_dot - 2.0 * c) @ x)
        checks["skew"].update(abs(skew), abs(float(x @ h_dot @ x)))
        tau0 = robot.rnea(q, zeros, zeros)
        cols = np.column_stack([robot.rnea(q, zeros, e) - tau0 for e in np.eye(n)])
        checks["crba"].update(_max_abs(h - cols), _max_abs(h))
        hq = h @ qd
        checks["momentum"].update(_max_abs(robot.momentum_regressor(q, qd) @ theta - hq), _max_abs(hq))
        ke = robot.kinetic_energy(q, qd)
        checks["kinetic"].update(abs(ke - 0.5 * float(qd @ hq)), abs(ke))
        grad = np.array(
            [
                (robot.potential_energy(q + step * e) - robot.potential_energy(q - step * e)) / (2.0 * step)
                for e in np.eye(n)
            ]
        )
        checks["potential"].update(_max_abs(grad - g), _max_abs(g))
    return IdentityReport(
        name=robot.name,
        dof=n,
        joint_names=robot.joint_names,
        num_parameters=robot.num_parameters,
        base_count=base.count,
        base_names=base.names,
        checks=list(checks.values()),
    )


def _tolerances(tol: float, fd_tol: float, report: IdentityReport) -> list[float]:
    # A central difference is exact only to about step^2 * (third derivative) + eps / step.
    return [fd_tol if ("central difference" in c.name) else tol for c in report.checks]


def _load(args: argparse.Namespace) -> Robot:
    if args.urdf is not None and args.builtin is not None:
        raise SystemExit("adaptarm info: give either a URDF path or --builtin, not both")
    if args.urdf is not None:
        return Robot.from_urdf(args.urdf)
    return {"demo": robots.demo_arm, "kco89": robots.kco89_arm, "pt01": robots.pt01_arm}[args.builtin or "demo"]()


def _info(args: argparse.Namespace) -> int:
    try:
        robot = _load(args)
    except (AdaptarmError, OSError) as e:
        print(f"adaptarm info: cannot load the arm: {e}", file=sys.stderr)
        return 2
    source = args.urdf if args.urdf is not None else f"built-in '{args.builtin or 'demo'}'"
    report = check_identities(robot, samples=args.samples, seed=args.seed)
    tols = _tolerances(args.tol, args.fd_tol, report)
    ok = all(c.passed(t) for c, t in zip(report.checks, tols))
    if args.json:
        out = {
            "source": str(source),
            "name": report.name,
            "dof": report.dof,
            "joint_names": report.joint_names,
            "num_parameters": report.num_parameters,
            "base_parameter_count": report.base_count,
            "base_parameter_names": report.base_names,
            "samples": args.samples,
            "checks": [
                {"identity": c.name, "max_residual": c.residual, "scale": c.scale, "tolerance": t, "passed": c.passed(t)}
                for c, t in zip(report.checks, tols)
            ],
            "passed": ok,
        }
        print(json.dumps(out, indent=2))
        return 0 if ok else 1
    print(f"arm: {report.name} ({source})")
    print(f"dof: {report.dof}")
    print(f"joints: {', '.join(report.joint_names)}")
    print(f"parameters: {report.num_parameters} standard, {report.base_count} base")
    if args.verbose:
        for i, name in enumerate(report.base_names):
            print(f"  base[{i}] = {name}")
    print(f"identities at {args.samples} random states (seed {args.seed}):")
    width = max(len(c.name) for c in report.checks)
    for c, t in zip(report.checks, tols):
        verdict = "ok" if c.passed(t) else "FAIL"
        print(f"  {c.name:<{width}}  {c.residual:9.2e}  (scale {c.scale:8.2e}, tol {t:.0e} x scale)  {verdict}")
    print("all identities hold" if ok else "SOME IDENTITIES FAIL")
    return 0 if ok else 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="adaptarm", description="Adaptive motion control of robot manipulators.")
    p.add_argument("--version", action="version", version=f"adaptarm {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    info = sub.add_parser(
        "info",
        help="an arm's dimensions, parameter counts and agreement with the dynamics identities",
        description="Print an arm's dimensions, parameter and base-parameter counts and the worst "
        "residual of each dynamics identity at random states.",
    )
    info.add_argument("urdf", nargs="?", default=None, help="URDF file (default: the built-in demonstration arm)")
    info.add_argument("--builtin", choices=["demo", "kco89", "pt01"], default=None, help="use a built-in arm")
    info.add_argument("--samples", type=int, default=20, help="number of random states (default 20)")
    info.add_argument("--seed", type=int, default=0, help="seed of the random states (default 0)")
    info.add_argument("--tol", type=float, default=1e-9, help="relative tolerance of the exact identities")
    info.add_argument("--fd-tol", type=float, default=1e-5, help="relative tolerance of the finite-difference ones")
    info.add_argument("--json", action="store_true", help="print the report as JSON")
    info.add_argument("-v", "--verbose", action="store_true", help="also list the base parameters")
    info.set_defaults(func=_info)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional

    Returns
    -------
    int
    """
    args = _parser().parse_args(argv)
    if args.samples < 1:
        print("adaptarm info: --samples must be >= 1", file=sys.stderr)
        return 2
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
