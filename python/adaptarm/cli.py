"""The ``adaptarm`` command line.

``adaptarm info [URDF]`` prints an arm's dimensions, its parameter and base-parameter counts and
how well its computed dynamics satisfy the closed-form identities at random states. Without a
URDF it uses the built-in demonstration arm; ``--builtin kco89`` or ``--builtin pt01`` selects a
closed-form arm of the papers instead. Exit status: 0 when every identity holds to the
tolerance, 1 when one does not, 2 for a usage error or a model that cannot be loaded.

``adaptarm run FILE [--out DIR]`` runs a scenario file, prints its metrics and certificate, and
saves the run (``.npz``) and its plots (PNG) in DIR.

``adaptarm reproduce kelly1989 [--out DIR]`` runs the KCO89 reference case (the scenario that
ships with the package) and writes the paper's figures 5-9, a metrics table and the passivity
and Lyapunov certificate. ``adaptarm reproduce pagilla2001 [--out DIR]`` runs PT01-exp (both
initial estimates, the passivity-based comparison at 4 and 2 ms, the observer transient, the
encoder-noise comparison; `adaptarm.pagilla2001`) and writes its figures and a table beside the
paper's reported figures.

``adaptarm compare FILE --controllers slotine_li,kco89,... [--out DIR]`` runs the same case with
each controller (gains derived from the file's, see `derive_controller`), over all cores, and
writes overlay plots and a table.

Exit status of the simulation commands: 0 when the runs complete (and, for ``reproduce``, the
paper's facts and the certificate hold), 1 when a run stops early or a check fails, 2 for a
usage error or a scenario with mistakes. Progress goes to stderr.

Examples
--------
>>> from adaptarm.cli import main
>>> main(["info", "--builtin", "kco89", "--samples", "3"])  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

from . import plots, report, robots, scenarios
from ._core import (
    AdaptarmError,
    Robot,
    Run,
    Scenario,
    ScenarioError,
    SimulationError,
    __version__,
    load_scenario,
    simulate,
    simulate_batch,
)

__all__ = ["CONTROLLERS", "Check", "IdentityReport", "check_identities", "derive_controller", "main"]

CONTROLLERS = ("slotine_li", "sadegh_horowitz", "kco89", "computed_torque", "pd_gravity", "passivity_based")
"""The controller kinds `adaptarm compare` knows."""

ADAPTIVE = ("slotine_li", "sadegh_horowitz", "kco89")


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

# ---------------------------------------------------------------------------------------------
# simulation commands: run, reproduce, compare


class _Progress:
    """Progress on stderr: the fraction done of a long single run, ``done/total`` of a batch."""

    def __init__(self, label: str, *, quiet: bool = False) -> None:
        self.label = label
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.start = time.monotonic()
        self.last = 0.0
        self.shown = False

    def _show(self, text: str, *, force: bool = False) -> None:
        now = time.monotonic()
        if self.quiet or (not force and now - self.last < (0.2 if self.tty else 2.0)):
            return
        self.last = now
        self.shown = True
        if self.tty:
            print(f"\r{self.label}: {text}\x1b[K", end="", file=sys.stderr, flush=True)
        else:
            print(f"{self.label}: {text}", file=sys.stderr, flush=True)

    def batch(self, done: int, total: int) -> None:
        """The `simulate_batch` progress callback."""
        elapsed = time.monotonic() - self.start
        eta = f", about {elapsed * (total - done) / done:.0f} s left" if 0 < done < total else ""
        self._show(f"{done}/{total} runs done ({elapsed:.1f} s{eta})", force=done == total)

    def run(self, fraction: float) -> None:
        """The `simulate` progress callback: the fraction of a single run done, shown once the
        run has taken more than a second."""
        elapsed = time.monotonic() - self.start
        if elapsed < 1.0 and not self.shown:
            return
        eta = f", about {elapsed * (1 - fraction) / fraction:.0f} s left" if 0 < fraction < 1 else ""
        self._show(f"{100 * fraction:.0f} % of the run done ({elapsed:.1f} s{eta})", force=fraction >= 1.0 and self.shown)

    def done(self) -> None:
        if self.shown and self.tty and not self.quiet:
            print(file=sys.stderr)


def _simulate_with_progress(scenario: Scenario, label: str, *, quiet: bool = False) -> Run:
    """`simulate` with the fraction done shown on stderr once the run has taken more than a
    second (the engine reports its control steps; the GIL is released while it runs)."""
    progress = _Progress(label, quiet=quiet)
    try:
        return simulate(scenario, progress=progress.run)
    finally:
        progress.done()


def _value(text: str) -> Any:
    """A command-line value as TOML (``20``, ``[1, 2]``, ``"x"``), else the text itself."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _overrides(items: Sequence[str], command: str) -> list[tuple[str | None, str, Any]]:
    """``[KIND:]PATH=VALUE`` items as (kind or None, dotted path, value)."""
    out = []
    for item in items:
        if "=" not in item:
            raise SystemExit(f"adaptarm {command}: --set takes PATH=VALUE (e.g. controller.kp=[100,200]), not '{item}'")
        key, text = item.split("=", 1)
        kind, _, path = key.rpartition(":")
        out.append((kind or None, path.strip(), _value(text.strip())))
    return out


def _scenario_arg(name: str) -> Scenario:
    """A scenario file, or the name of a built-in scenario when no such file exists."""
    path = Path(name)
    if not path.exists() and (name in scenarios.names() or name in scenarios.ALIASES):
        return scenarios.load(name)
    return load_scenario(path)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text if text.endswith("\n") else text + "\n")
    return path


def _plots_available(command: str) -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print(f"adaptarm {command}: matplotlib is not installed (pip install adaptarm[plot]); no plots written", file=sys.stderr)
        return False
    return True


def _held(run: Run) -> bool:
    """Whether every inequality the theory promises for this run held."""
    c = run.certificate
    if c is None:
        return True
    keys = ("h1_passive", "h2_output_strictly_passive", "v_l2_bound", "lyapunov_nonincreasing")
    return all(c[k]["held"] for k in keys if c.get(k) is not None and c[k]["applicable"])


def _run(args: argparse.Namespace) -> int:
    try:
        s = _scenario_arg(args.file)
        changes = {path: value for _, path, value in _overrides(args.set, "run")}
        if changes:
            s = s.with_values(changes)
    except (ScenarioError, OSError) as e:
        print(f"adaptarm run: {args.file}: {e}", file=sys.stderr)
        return 2
    name = s.name or Path(args.file).stem
    if args.out is not None:
        out, npz = Path(args.out), Path(args.out) / f"{name}.npz"
    elif s.get("output.file"):
        npz = Path(s.get("output.file"))
        out = npz.parent
    else:
        out = Path("out") / name
        npz = out / f"{name}.npz"
    stopped: SimulationError | None = None
    try:
        run = _simulate_with_progress(s, f"adaptarm run {name}", quiet=args.quiet)
    except SimulationError as e:
        stopped, run = e, e.run
    except AdaptarmError as e:
        print(f"adaptarm run: {args.file}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        # Ctrl-C stopped the run at its next step: keep what it computed
        partial = getattr(e, "run", None)
        if partial is None:
            raise
        partial.save(npz)
        print(f"\nadaptarm run: interrupted at t = {partial.stop_time:g} s; the {partial.t.size} rows logged until then are in {npz}", file=sys.stderr)
        return 130
    run.save(npz)
    written = [npz]
    print(report.summary(run))
    if stopped is not None:
        print(f"STOPPED EARLY: {stopped}")
    print()
    print(report.metrics_table(run))
    print()
    print(report.certificate_text(run))
    if not args.no_plots and _plots_available("run"):
        written += plots.run_figures(run, out, prefix=f"{name}_")
    print()
    print("wrote: " + ", ".join(str(p) for p in written))
    return 0 if stopped is None else 1


def _reproduce(args: argparse.Namespace) -> int:
    if args.paper == "pagilla2001":
        from . import pagilla2001

        return pagilla2001.cli(out=args.out)
    s = scenarios.load("kco89")
    out = Path(args.out) if args.out is not None else Path("out") / args.paper
    try:
        run = _simulate_with_progress(s, "adaptarm reproduce kelly1989", quiet=args.quiet)
    except SimulationError as e:
        print(f"adaptarm reproduce: the KCO89 case stopped early: {e}", file=sys.stderr)
        e.run.save(out / "kelly1989_partial.npz")
        return 1
    written = [out / "kelly1989.npz"]
    run.save(written[0])
    written.append(scenarios.write("kco89", out / "scenario.toml"))
    checks = report.kelly1989_checks(run)
    title = "Kelly, Carelli & Ortega 1989, section 4.4 (KCO89-sim): KCO89 law + gradient adaptation, 2-link arm"
    table = report.metrics_table(run)
    cert = report.certificate_text(run)
    lines = [f"# {title}", "", report.summary(run), "", "## Metrics", "", table, "", "## Certificate", "", cert, "", "## The paper's figures 5-9", ""]
    lines += [f"* {'ok  ' if ok else 'FAIL'} {text}" for text, ok in checks]
    written.append(_write(out / "report.md", "\n".join(lines)))
    written.append(_write(out / "metrics.md", table))
    written.append(_write(out / "metrics.json", json.dumps(run.metrics, indent=2)))
    written.append(_write(out / "certificate.txt", cert))
    if _plots_available("reproduce"):
        written += plots.kelly1989_figures(run, out)
    print("\n".join(lines))
    print()
    print("wrote: " + ", ".join(str(p) for p in written))
    ok = all(ok for _, ok in checks) and _held(run)
    print("the paper's facts and the certificate hold" if ok else "SOME CHECKS FAIL")
    return 0 if ok else 1


def _sig(x: float) -> float:
    """`x` to 4 significant digits (readable derived gains)."""
    return float(f"{x:.4g}")


def derive_controller(kind: str, base: dict[str, Any], h_diag: npt.ArrayLike) -> dict[str, Any]:
    """Gains of controller `kind` comparable with the `base` controller's on one arm.

    Each joint gets the error-dynamics bandwidth ``k`` of the base controller (``sqrt(kp)`` for
    the kv/kp controllers, ``lambda`` for Slotine-Li and the passivity-based law,
    ``sqrt(kp / H_ii)`` for PD plus gravity), and the other controller is tuned to the same ``k``
    with the model's mass-matrix diagonal ``H_ii`` at the start: Slotine-Li and passivity-based
    ``lambda = k``, ``kd = k H_ii`` (error dynamics ``e'' + 2k e' + k^2 e = 0`` with exact
    parameters); computed torque, KCO89 and Sadegh-Horowitz keep ``kv, kp`` (else ``2k, k^2``),
    KCO89's filter pole ``lambda = max k``, Sadegh-Horowitz ``ki = k^3 / 10``, ``kd = k H_ii``;
    PD plus gravity ``kp = k^2 H_ii``, ``kd = 2k H_ii``. A controller of the base's own kind keeps
    its gains.

    Parameters
    ----------
    kind : str
        One of `CONTROLLERS`.
    base : dict
        The ``[controller]`` table of the case.
    h_diag : array_like of float
        ``H_ii`` of the controller's model at the initial state.

    Returns
    -------
    dict
        The ``[controller]`` table for `kind`.

    Examples
    --------
    >>> base = {"kind": "kco89", "kv": [40.0, 60.0], "kp": [400.0, 900.0], "lambda": 30.0}
    >>> derive_controller("slotine_li", base, [0.15, 0.04])
    {'kind': 'slotine_li', 'lambda': [20.0, 30.0], 'kd': [3.0, 1.2]}
    """
    if kind == base["kind"]:
        return dict(base)
    h = np.asarray(h_diag, dtype=float)
    n = h.size

    def each(key: str) -> np.ndarray | None:
        x = base.get(key)
        if x is None:
            return None
        return np.full(n, float(x)) if isinstance(x, (int, float)) else np.asarray(x, dtype=float)

    kv, kp = each("kv"), each("kp")
    if kv is not None and kp is not None:
        k = np.sqrt(kp)
    elif base["kind"] in ("slotine_li", "passivity_based"):
        k = each("lambda")
    elif base["kind"] == "pd_gravity":
        k = np.sqrt(each("kp") / h)
    else:
        raise ValueError(f"cannot derive gains from the controller {base}")
    if kv is None or kp is None:
        kv, kp = 2.0 * k, k**2
    ls = lambda x: [_sig(v) for v in np.asarray(x, dtype=float)]  # noqa: E731
    if kind in ("slotine_li", "passivity_based"):
        return {"kind": kind, "lambda": ls(k), "kd": ls(k * h)}
    if kind == "computed_torque":
        return {"kind": kind, "kv": ls(kv), "kp": ls(kp)}
    if kind == "kco89":
        lam = float(base["lambda"]) if base["kind"] == "kco89" else _sig(float(k.max()))
        return {"kind": kind, "kv": ls(kv), "kp": ls(kp), "lambda": lam}
    if kind == "sadegh_horowitz":
        return {"kind": kind, "kv": ls(kv), "kp": ls(kp), "ki": ls(k**3 / 10.0), "kd": ls(k * h)}
    if kind == "pd_gravity":
        return {"kind": kind, "kp": ls(k**2 * h), "kd": ls(2.0 * k * h)}
    raise ValueError(f"unknown controller kind '{kind}'; known: {', '.join(CONTROLLERS)}")


def _compare(args: argparse.Namespace) -> int:
    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in CONTROLLERS]
    if not kinds or unknown:
        print(f"adaptarm compare: unknown controller(s) {unknown}; known: {', '.join(CONTROLLERS)}", file=sys.stderr)
        return 2
    try:
        s = _scenario_arg(args.file)
        sets = _overrides(args.set, "compare")
        common = {path: value for kind, path, value in sets if kind is None}
        if common:
            s = s.with_values(common)
        # H_ii of the controller's model at the initial state (the first logged row)
        first = simulate(s.with_values({"duration": s.get("sampling.period"), "output.metrics_after": 0.0, "output.monitors": False}))
        h_diag = np.diag(s.model().mass_matrix(first.q[0]))
        base_ctrl = s.get("controller")
        base_law = s.get("adaptation")
        name = s.name or Path(args.file).stem
        cases: list[Scenario] = []
        notes: dict[str, str] = {}
        for kind in kinds:
            d = s.to_dict()
            d["name"] = f"{name}_{kind}"
            d["controller"] = derive_controller(kind, base_ctrl, h_diag)
            if kind in ADAPTIVE:
                d["adaptation"] = base_law
            else:
                d["adaptation"] = {"kind": "none"}
                d.get("initial", {}).pop("theta_hat", None)
            for k, path, value in sets:
                if k == kind:
                    head, _, last = path.rpartition(".")
                    node = d
                    for part in head.split(".") if head else []:
                        node = node.setdefault(part, {})
                    node[last] = value
            gains = ", ".join(f"{k}={v}" for k, v in d["controller"].items() if k != "kind")
            law = f"adaptation {d['adaptation']['kind']}" if kind in ADAPTIVE else "fixed estimates = the model's parameters"
            notes[kind] = f"{gains}; {law}"
            cases.append(Scenario.from_dict(d, base_dir=s.base_dir))
    except (ScenarioError, OSError) as e:
        print(f"adaptarm compare: {args.file}: {e}", file=sys.stderr)
        return 2
    except ValueError as e:
        print(f"adaptarm compare: {e}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out is not None else Path("out") / f"compare_{name}"
    progress = _Progress("adaptarm compare", quiet=args.quiet)
    results = simulate_batch(cases, progress=progress.batch, errors="return")
    progress.done()
    runs: dict[str, Run] = {}
    failed = []
    written = []
    for kind, r in zip(kinds, results):
        if isinstance(r, SimulationError):
            failed.append(kind)
            notes[kind] = f"STOPPED at t = {r.t:g} s ({r.kind}); " + notes[kind]
            r = r.run
        runs[kind] = r
        written.append(out / f"{kind}.npz")
        r.save(written[-1])
    table = report.comparison_table(runs, notes)
    lines = [f"# {name}: {', '.join(kinds)}", "", table]
    written.append(_write(out / "compare.md", "\n".join(lines)))
    written.append(_write(out / "metrics.json", json.dumps({k: r.metrics for k, r in runs.items()}, indent=2)))
    if not args.no_plots and _plots_available("compare"):
        written += plots.compare_figures(runs, out)
    print("\n".join(lines))
    print()
    print("wrote: " + ", ".join(str(p) for p in written))
    return 0 if not failed else 1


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

    run = sub.add_parser(
        "run",
        help="run a scenario file: metrics, certificate, the run (.npz) and plots",
        description="Run a scenario file in the Rust engine, print its metrics and certificate, and save the run "
        "(.npz, read with adaptarm.load_run or numpy.load) and its plots (PNG).",
    )
    run.add_argument("file", help="scenario file (TOML), or the name of a built-in scenario (kco89)")
    run.add_argument("--out", default=None, help="output directory (default: the scenario's output.file, else out/<name>)")
    run.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="change a field, e.g. --set controller.lambda=20 (repeatable)")
    run.add_argument("--no-plots", action="store_true", help="do not write plots")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    run.set_defaults(func=_run)

    rep = sub.add_parser(
        "reproduce",
        help="reproduce a paper's simulation: kelly1989 (figures 5-9, metrics, certificate)",
        description="Reproduce the simulation of Kelly, Carelli & Ortega 1989, section 4.4: figures 5-9 (desired "
        "trajectory, position errors, velocity errors, torques, parameter estimates) as PNG, a metrics table and the "
        "passivity/Lyapunov certificate, from the scenario that ships with the package.",
    )
    rep.add_argument("paper", choices=["kelly1989", "pagilla2001"], help="which paper (pagilla2001: PT01-exp, see adaptarm.pagilla2001)")
    rep.add_argument("--out", default=None, help="output directory (default out/<paper>)")
    rep.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    rep.set_defaults(func=_reproduce)

    cmp_ = sub.add_parser(
        "compare",
        help="the same case with several controllers: overlay plots and a table",
        description="Run the case of a scenario file with each controller (gains derived from the file's controller "
        "to the same error bandwidth, see adaptarm.cli.derive_controller; override with --set KIND:PATH=VALUE), over "
        "all cores, and write overlay plots, a table and the runs.",
    )
    cmp_.add_argument("file", help="scenario file (TOML), or the name of a built-in scenario (kco89)")
    cmp_.add_argument("--controllers", required=True, help=f"comma-separated, from: {','.join(CONTROLLERS)}")
    cmp_.add_argument("--out", default=None, help="output directory (default out/compare_<name>)")
    cmp_.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="[KIND:]PATH=VALUE",
        help="change a field for every run, or for one controller: --set slotine_li:controller.kd=[3,1]",
    )
    cmp_.add_argument("--no-plots", action="store_true", help="do not write plots")
    cmp_.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    cmp_.set_defaults(func=_compare)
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
    if args.command == "info" and args.samples < 1:
        print("adaptarm info: --samples must be >= 1", file=sys.stderr)
        return 2
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
