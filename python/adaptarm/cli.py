"""The ``adaptarm`` command line.

``adaptarm info [URDF]`` prints an arm's dimensions, its parameter and base-parameter counts and
how well its computed dynamics satisfy the closed-form identities at random states. Without a
URDF it uses the built-in demonstration arm; ``--builtin kco89`` or ``--builtin pt01`` selects a
closed-form arm of the papers instead. Exit status: 0 when every identity holds to the
tolerance, 1 when one does not, 2 for a usage error or a model that cannot be loaded.

``adaptarm run FILE [--out DIR] [--plant mujoco]`` runs a scenario file, prints its metrics and
certificate, and saves the run (``.npz``) and its plots (PNG) in DIR. ``--plant mujoco`` runs the
scenario's controller against MuJoCo instead of adaptarm's own plant (`adaptarm.mujoco_plant`;
``reproduce`` and ``compare`` take it too). ``--set PATH=VALUE`` changes a field; in a cooperative
file (``[[arms]]``) a field of an arm is ``arms.<name>.<field>`` or ``arms.<index>.<field>``
(``--set arms.arm1.kd=12``).

``adaptarm reproduce NAME [--out DIR]`` reproduces a paper's simulation (`adaptarm.reproduce`,
``--list`` names them): ``kelly1989`` runs the KCO89 reference case (the scenario that ships with
the package) and writes the paper's figures 5-9, a metrics table and the passivity and Lyapunov
certificate; ``pagilla2001`` runs PT01-exp (both initial estimates, the passivity-based
comparison at 4 and 2 ms, the observer transient, the encoder-noise comparison) and writes its
figures and a table beside the paper's reported figures.

``adaptarm compare FILE --controllers slotine_li,kco89,...|all [--out DIR]`` runs the same case
with each controller (gains derived from the file's, shared gains equal: see
`adaptarm.compare.derive_controller`), over all cores, and writes overlay plots and a table.

``adaptarm scenario --template URDF [--out FILE]`` prints (or writes) a commented starting scenario
file for any URDF that runs as it is (`adaptarm.templates.scenario_template`); ``adaptarm scenario
--format-doc`` prints the reference of the scenario format (``docs/scenario-format.md``,
`adaptarm.docs.scenario_format`).

``adaptarm kinds [--cooperative] [--json]`` lists the registry of kinds: every kind a scenario can
name, with a line of description and its fields (single-arm scenarios, then cooperative ones).

Exit status of the simulation commands: 0 when the runs complete (and, for ``reproduce``, the
paper's facts and the certificate hold), 1 when a run stops early or a check fails, 2 for a
usage error or a scenario with mistakes, 130 when interrupted (Ctrl-C; ``run`` saves the partial
run). Progress goes to stderr. A reader that stops early (``adaptarm run FILE | head -3``) is not
an error: the command prints nothing more, finishes its work (its files are written) and exits
with its usual status, with no traceback.

Examples
--------
>>> from adaptarm.cli import main
>>> main(["info", "--builtin", "kco89", "--samples", "3"])  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import errno
import io
import json
import os
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence, TextIO

import numpy as np

from . import compare, kinds, mujoco_plant, plots, report, reproduce, robots, scenarios
from ._core import (
    AdaptarmError,
    CooperativeScenario,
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
from ._progress import Progress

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

# ---------------------------------------------------------------------------------------------
# simulation commands: run, reproduce, compare


def _simulate_with_progress(scenario: Scenario, label: str, *, quiet: bool = False) -> Run:
    """`simulate` with the fraction done shown on stderr once the run has taken more than a
    second (the engine reports its control steps; the GIL is released while it runs)."""
    progress = Progress(label, quiet=quiet)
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
    if _is_builtin(name):
        s = scenarios.load(name)
        if not isinstance(s, Scenario):
            raise ScenarioError(f"the built-in scenario '{name}' is a cooperative one (several arms): adaptarm run and adaptarm sweep take it, adaptarm compare does not")
        return s
    return load_scenario(path)


def _is_builtin(name: str) -> bool:
    """Whether `name` names a built-in scenario (or an alias) and no file of that name exists."""
    return not Path(name).exists() and (name in scenarios.names() or name in scenarios.ALIASES)


def _with_plant(s: Scenario, plant: str | None) -> Scenario:
    """`s` with ``--plant`` applied (`adaptarm.mujoco_plant.scenario_with_plant`), its notes and
    the plant printed."""
    if plant is None:
        return s
    s, notes = mujoco_plant.scenario_with_plant(s, plant)
    print(f"plant: {mujoco_plant.describe(s)}")
    for note in notes:
        print(f"  note: {note}")
    return s


def _is_cooperative_file(name: str) -> bool:
    """Whether `name` is a scenario file of several arms carrying an object (``[[arms]]``), or
    the name of a cooperative built-in scenario (``za91_coop``)."""
    if _is_builtin(name):
        return scenarios.is_cooperative(name)
    path = Path(name)
    if not path.is_file():
        return False
    try:
        return "arms" in tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError):
        return False


def _cooperative_arg(name: str, sets: Sequence[str], command: str) -> CooperativeScenario:
    """A cooperative scenario file with ``--set PATH=VALUE`` applied (a field of an arm by the
    arm's name or index: ``arms.arm1.kd=12``, ``arms.0.kd=12``, ``arms[0].kd=12``); `name` a
    file or a cooperative built-in scenario."""
    builtin = scenarios.load(name) if _is_builtin(name) else None
    s = builtin if isinstance(builtin, CooperativeScenario) else CooperativeScenario.from_file(name)
    changes = {path: value for _, path, value in _overrides(sets, command)}
    return s.with_values(changes) if changes else s


def _run_cooperative(args: argparse.Namespace) -> int:
    """``adaptarm run`` of a cooperative scenario (with its ``--set`` overrides): the run, its
    arrays in an ``.npz`` and a summary."""
    name = Path(args.file).stem
    out = Path(args.out) if args.out is not None else Path("out") / name
    npz = out / f"{name}.npz"
    stopped: SimulationError | None = None
    try:
        run = simulate(_cooperative_arg(args.file, args.set, "run"))
    except SimulationError as e:
        stopped, run = e, e.run
    except AdaptarmError as e:
        print(f"adaptarm run: {args.file}: {e}", file=sys.stderr)
        return 2
    run.save(npz)
    err = run["object_pose_error"] if "object_pose_error" in run else None
    print(f"{name}: {len(run.joint_names)} joints of {len({j.split('/')[0] for j in run.joint_names})} arms, {run.t[-1]:g} s, controller {run.info['controller']}")
    if err is not None:
        lin = 2 if err.shape[1] == 3 else 3
        print(f"object pose error at the end: {np.abs(err[-1, :lin]).max():.3e} m, {np.abs(err[-1, lin:]).max():.3e} rad (largest {np.abs(err[:, :lin]).max():.3e} m)")
    print(f"largest grasp residual {run['grasp_residual'].max():.2e}; largest torque {np.abs(run.tau).max():.2f} N m")
    if stopped is not None:
        print(f"STOPPED EARLY: {stopped}")
    print()
    print(report.metrics_table(run))
    print()
    print(report.certificate_text(run))
    print()
    print(f"wrote: {npz}")
    return 0 if stopped is None else 1


def _run(args: argparse.Namespace) -> int:
    if _is_cooperative_file(args.file):
        return _run_cooperative(args)
    try:
        s = _scenario_arg(args.file)
        changes = {path: value for _, path, value in _overrides(args.set, "run")}
        if changes:
            s = s.with_values(changes)
        s = _with_plant(s, args.plant)
    except (ScenarioError, OSError) as e:
        print(f"adaptarm run: {args.file}: {e}", file=sys.stderr)
        return 2
    name = s.name or Path(args.file).stem
    for advice in s.warnings():
        print(f"adaptarm run: warning: {advice}", file=sys.stderr)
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
    except (AdaptarmError, ImportError) as e:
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
    streamed = run.info.get("streamed")
    if streamed is not None and Path(streamed["file"]).resolve() == npz.resolve():
        # the engine wrote every row there as the run went; the run here keeps every k-th
        written = [npz]
    else:
        run.save(npz)
        written = [npz]
    print(report.summary(run))
    if stopped is not None:
        print(f"STOPPED EARLY: {stopped}")
    print()
    print(report.metrics_table(run))
    print()
    print(report.certificate_text(run))
    if not args.no_plots and plots.available("run"):
        written += plots.run_figures(run, out, prefix=f"{name}_")
    print()
    print("wrote: " + ", ".join(str(p) for p in written))
    return 0 if stopped is None else 1


def _reproduce(args: argparse.Namespace) -> int:
    if args.list or args.paper is None:
        for name in reproduce.names():
            print(f"{name}: {reproduce.module(name).TITLE}")
        if args.paper is None and not args.list:
            print("adaptarm reproduce: name a reproduction (above), e.g. adaptarm reproduce kelly1989", file=sys.stderr)
            return 2
        return 0
    return reproduce.main(args.paper, args.out, quiet=args.quiet, plant=args.plant or "adaptarm")


def _controllers(text: str) -> list[str]:
    """The ``--controllers`` list: comma-separated kinds, or ``all``."""
    names = [k.strip() for k in text.split(",") if k.strip()]
    if names == ["all"]:
        return list(kinds.controller_kinds())
    return names


def _adaptation_note(runs: dict[str, Run], cases: compare.Cases) -> str:
    """What adaptation buys: each adaptive controller against its fixed-estimate twin with the
    same gains (`adaptarm.compare.twins`)."""
    lines = []
    for a, b in compare.twins(runs):
        ga, gb = cases.scenarios[a].get("controller"), cases.scenarios[b].get("controller")
        shared = kinds.shared_gains(a, b)
        if any(ga.get(g) != gb.get(h) for g, h in shared.items()):
            lines.append(f"* {a} and {b} were given different {', '.join(shared)} (--set): not the same law with and without adaptation")
            continue
        ma, mb = runs[a].metrics, runs[b].metrics
        if ma is None or mb is None:
            continue
        after = ma["options"]["after"]
        rms = max(ma["rms_error_after"]) / max(max(mb["rms_error_after"]), 1e-300)
        peak = max(ma["peak_error_after"]) / max(max(mb["peak_error_after"]), 1e-300)
        model_error = mb.get("parameter_error_base_relative", mb.get("parameter_error_relative"))
        held = f", {model_error:.3g} off the true ones relative" if model_error is not None else ""
        lines.append(
            f"* {a} against {b}, the same law with the same {', '.join(shared)} and fixed estimates (the model's parameters{held}): "
            f"{a}'s max RMS error after {after:g} s is {rms:.3g} x {b}'s, its max peak error after {after:g} s {peak:.3g} x"
        )
    return "\n".join(["", "What adaptation buys:", ""] + lines) if lines else ""


def _compare(args: argparse.Namespace) -> int:
    chosen = _controllers(args.controllers)
    known = kinds.controller_kinds()
    unknown = [k for k in chosen if k not in known]
    if not chosen or unknown:
        print(f"adaptarm compare: unknown controller(s) {unknown}; known: {', '.join(known)} (or all)", file=sys.stderr)
        return 2
    try:
        s = _scenario_arg(args.file)
        sets = _overrides(args.set, "compare")
        common = {path: value for kind, path, value in sets if kind is None}
        if common:
            s = s.with_values(common)
        s = _with_plant(s, args.plant)
        name = s.name or Path(args.file).stem
        per_kind = [(k, path, value) for k, path, value in sets if k is not None]
        c = compare.cases(s, chosen, overrides=per_kind)
    except (ScenarioError, OSError) as e:
        print(f"adaptarm compare: {args.file}: {e}", file=sys.stderr)
        return 2
    except ValueError as e:
        print(f"adaptarm compare: {e}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out is not None else Path("out") / f"compare_{name}"
    progress = Progress("adaptarm compare", quiet=args.quiet)
    results = simulate_batch(list(c.scenarios.values()), progress=progress.batch, errors="return")
    progress.done()
    runs: dict[str, Run] = {}
    notes = dict(c.notes)
    failed = []
    written = []
    for kind, r in zip(c.scenarios, results, strict=True):
        if isinstance(r, SimulationError):
            failed.append(kind)
            notes[kind] = f"STOPPED at t = {r.t:g} s ({r.kind}); " + notes[kind]
            r = r.run
        runs[kind] = r
        written.append(out / f"{kind}.npz")
        r.save(written[-1])
    table = report.comparison_table(runs, notes)
    lines = [f"# {name}: {', '.join(c.scenarios)}", "", table]
    buys = _adaptation_note(runs, c)
    if buys:
        lines.append(buys)
    written.append(report.write_text(out / "compare.md", "\n".join(lines)))
    written.append(report.write_text(out / "metrics.json", json.dumps({k: r.metrics for k, r in runs.items()}, indent=2)))
    if not args.no_plots and plots.available("compare"):
        written += plots.compare_figures(runs, out)
    print("\n".join(lines))
    print()
    print("wrote: " + ", ".join(str(p) for p in written))
    return 0 if not failed else 1


def _sweep(args: argparse.Namespace) -> int:
    """``adaptarm sweep``: the definition from the arguments, then `adaptarm.sweeps.sweep` into the
    folder; the report on stdout."""
    from . import sweeps

    s: Scenario | CooperativeScenario
    try:
        if _is_cooperative_file(args.file):
            s = _cooperative_arg(args.file, args.set, "sweep")
        else:
            s = _scenario_arg(args.file)
            changes = {path: value for _, path, value in _overrides(args.set, "sweep")}
            if changes:
                s = s.with_values(changes)
    except (ScenarioError, OSError) as e:
        print(f"adaptarm sweep: {args.file}: {e}", file=sys.stderr)
        return 2
    name = s.name or Path(args.file).stem
    out = Path(args.out) if args.out is not None else Path("out") / f"sweep_{name}"
    try:
        definition = sweeps.Sweep.define(s, args.grid, random=args.random, ranges=args.range, seeds=args.seeds, seed=args.seed)
        points = definition.build()
        backend: sweeps.LocalBackend | sweeps.RayBackend
        if args.backend == "ray":
            backend = sweeps.RayBackend(args.address, chunk=args.chunk, cpus_per_task=args.cpus_per_task, max_retries=args.max_retries)
        elif args.address is not None:
            raise sweeps.SweepError("--address is for the Ray backend: add --backend ray")
        else:
            backend = sweeps.LocalBackend(args.chunk)
    except sweeps.SweepError as e:
        print(f"adaptarm sweep: {e}", file=sys.stderr)
        return 2
    print(f"sweep of {name}: {len(points)} runs into {out}, {args.backend} backend" + (f" ({args.address})" if args.address else ""))
    for line in definition.describe():
        print(f"  {line}")
    if args.dry_run:
        return 0
    outcome = sweeps.Outcome()
    try:
        sweeps.sweep(
            definition,
            folder=out,
            backend=backend,
            metric=args.metric,
            restart=args.restart,
            plots=not args.no_plots,
            progress=not args.quiet,
            outcome=outcome,
        )
    except sweeps.BackendError as e:
        print(f"adaptarm sweep: {e}", file=sys.stderr)
        return 1
    except sweeps.SweepError as e:
        print(f"adaptarm sweep: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"\nadaptarm sweep: interrupted; {outcome.done} of {outcome.total} runs are done and kept in {out} (results.parquet, results.csv); "
            f"the same command again runs only the {outcome.total - outcome.done} missing",
            file=sys.stderr,
        )
        return 130
    finally:
        if isinstance(backend, sweeps.RayBackend):
            backend.shutdown()
    if outcome.resumed:
        print(f"resumed: {outcome.resumed} runs were already in {out}, {outcome.ran} run now")
    print()
    print(outcome.report)
    print("wrote: " + ", ".join(str(p) for p in outcome.files))
    return 0 if outcome.best is not None or outcome.metric is None else 1


def _scenario(args: argparse.Namespace) -> int:
    """``adaptarm scenario``: a starting file for a URDF, or the format's reference."""
    from . import docs, templates

    if args.format_doc:
        text = docs.scenario_format()
    else:
        try:
            text = templates.scenario_template(args.template, duration=args.duration)
        except (AdaptarmError, OSError) as e:
            print(f"adaptarm scenario: {args.template}: {e}", file=sys.stderr)
            return 2
    if args.out is not None:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        print(f"wrote {out}")
    else:
        sys.stdout.write(text)
    return 0


def _kinds(args: argparse.Namespace) -> int:
    """``adaptarm kinds``: every kind of the registry (single-arm scenarios, then cooperative
    ones), its line of description and its fields (an optional one's default with it)."""
    tables = [("single-arm scenarios", kinds.registry()), ("cooperative scenarios ([[arms]], [object])", kinds.cooperative_registry())]
    if args.json:
        print(json.dumps({"single": tables[0][1], "cooperative": tables[1][1]}, indent=2))
        return 0
    for title, reg in tables:
        if args.cooperative and reg is tables[0][1]:
            continue
        print(f"# {title}")
        for field, entries in reg.items():
            print(f"\n{field}:")
            for k in entries:
                print(f"  {k['name']}: {k['summary']}")
                defaults = k.get("defaults", {})
                fields = [*(f"{f} (required)" for f in k["required"]), *(f"{f} (default {json.dumps(defaults[f])})" if f in defaults else f for f in k["optional"])]
                if fields:
                    print(f"      fields: {', '.join(fields)}")
        print()
    return 0


def _plant_option(p: argparse.ArgumentParser) -> None:
    engines = [k["name"] for k in kinds.registry()["plant.engine"]]
    p.add_argument(
        "--plant",
        choices=engines,
        default=None,
        help="what integrates the arm: adaptarm's own plant or MuJoCo (pip install 'adaptarm[mujoco]'; a continuous-time "
        "scenario then runs its controller sampled at its period with a zero-order hold); default: the scenario's plant.engine",
    )


def _file_argument(p: argparse.ArgumentParser, what: str = "scenario file") -> None:
    """The positional ``file``: a scenario file or a built-in scenario's name."""
    p.add_argument("file", help=f"{what} (TOML), or the name of a built-in scenario ({', '.join(scenarios.names())})")


def _set_option(p: argparse.ArgumentParser, help: str, metavar: str = "PATH=VALUE") -> None:
    """``--set PATH=VALUE`` (repeatable): a field of the scenario changed."""
    p.add_argument("--set", action="append", default=[], metavar=metavar, help=help)


def _output_options(p: argparse.ArgumentParser, *, plots: bool = True) -> None:
    """``--no-plots`` (when the command writes plots) and ``-q/--quiet``."""
    if plots:
        p.add_argument("--no-plots", action="store_true", help="do not write plots")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")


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
    _file_argument(run)
    run.add_argument("--out", default=None, help="output directory (default: the scenario's output.file, else out/<name>)")
    _set_option(run, "change a field, e.g. --set controller.lambda=20, or an arm's, --set arms.arm1.kd=12 (repeatable)")
    _output_options(run)
    _plant_option(run)
    run.set_defaults(func=_run)

    listing = "; ".join(f"{n}: {reproduce.module(n).TITLE}" for n in reproduce.names())
    rep = sub.add_parser(
        "reproduce",
        help=f"reproduce a paper's simulation: {', '.join(reproduce.names())}",
        description=f"Reproduce a paper's simulation from the scenarios that ship with the package: its figures (PNG), "
        f"tables, certificate and report, and check the facts the paper shows. Reproductions: {listing}.",
    )
    rep.add_argument("paper", nargs="?", default=None, choices=reproduce.names(), help="which paper (see --list)")
    rep.add_argument("--list", action="store_true", help="list the reproductions and exit")
    rep.add_argument("--out", default=None, help="output directory (default out/<paper>)")
    _output_options(rep, plots=False)
    _plant_option(rep)
    rep.set_defaults(func=_reproduce)

    cmp_ = sub.add_parser(
        "compare",
        help="the same case with several controllers: overlay plots and a table",
        description="Run the case of a scenario file with each controller (gains derived from the file's controller "
        "to the same error bandwidth, gains of the same meaning equal, see adaptarm.compare.derive_controller; override "
        "with --set KIND:PATH=VALUE), over all cores, and write overlay plots, a table and the runs.",
    )
    _file_argument(cmp_)
    cmp_.add_argument("--controllers", required=True, help=f"comma-separated, from: {','.join(kinds.controller_kinds())}; or all")
    cmp_.add_argument("--out", default=None, help="output directory (default out/compare_<name>)")
    _set_option(cmp_, "change a field for every run, or for one controller: --set slotine_li:controller.kd=[3,1]", metavar="[KIND:]PATH=VALUE")
    _output_options(cmp_)
    _plant_option(cmp_)
    cmp_.set_defaults(func=_compare)

    swp = sub.add_parser(
        "sweep",
        help="many runs of a scenario over grids, random draws and seeds: a table, plots and the best run",
        description="Run a scenario over the product of grids of values (--grid), random draws over ranges (--random N --range) "
        "and noise seeds (--seeds K), in chunks over all cores (or on Ray workers), and write the table (results.parquet, "
        "results.csv: one row a run, swept values, status, every metric), plots and report.md naming the best run (best.npz) "
        "into the sweep folder. Finished chunks are kept as they complete: after Ctrl-C the same command runs only what is "
        "missing. Exit status 0 when the sweep is done and a run completed, 1 when none did or the backend failed, 2 for a "
        "usage error, a scenario with mistakes or a folder holding another base scenario, 130 when interrupted.",
    )
    _file_argument(swp, "base scenario file")
    swp.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="FIELD=VALUES",
        help="a swept field (repeatable; several form a product): a list 10,20,30, lin:START:STOP:COUNT, log:START:STOP:COUNT; "
        "vector fields take arrays, controller.kd=[1,2],[3,4] or lin:[1,1]:[5,9]:3; one element: controller.kp[1]=100,200; "
        "an arm's field as --set takes it: arms.arm1.kd=4,8 (arms.0.kd, arms[0].kd)",
    )
    swp.add_argument("--random", type=int, default=0, metavar="N", help="N random draws over the --range fields (the same draws at every grid point)")
    swp.add_argument(
        "--range",
        action="append",
        default=[],
        metavar="FIELD=DIST:LOW:HIGH",
        help="a field drawn at random: uniform:LOW:HIGH or loguniform:LOW:HIGH (arrays elementwise) (repeatable)",
    )
    swp.add_argument("--seed", type=int, default=0, help="seed of the random draws (default 0)")
    swp.add_argument("--seeds", type=int, default=1, metavar="K", help="repeat each point with the scenario's noise seed = 0..K-1 (default 1: the file's seed)")
    _set_option(swp, "change a field of the base scenario (repeatable)")
    swp.add_argument("--out", default=None, help="the sweep folder (default out/sweep_<name>); the same folder again resumes")
    swp.add_argument("--metric", default="peak_error_after", help="what the best run is chosen by, smaller better (default peak_error_after: the largest over the joints; "
                     "also e.g. rms_error_after, rms_error_after[1], torque_peak, parameter_error_relative)")
    swp.add_argument("--backend", choices=["local", "ray"], default="local", help="local: chunks over this machine's cores (default); ray: chunks as Ray tasks")
    swp.add_argument("--address", default=None, help="the Ray cluster, e.g. ray://HOST:10001 (default: RAY_ADDRESS, else Ray started on this machine)")
    swp.add_argument("--chunk", type=int, default=None, metavar="N", help="runs per chunk (default: local, about 2 s of work; Ray, about four tasks per worker)")
    swp.add_argument("--cpus-per-task", type=int, default=1, metavar="N", help="Ray: CPUs (engine threads) per task (default 1)")
    swp.add_argument("--max-retries", type=int, default=3, metavar="N", help="Ray: how often a task whose worker died is run again (default 3)")
    swp.add_argument("--restart", action="store_true", help="discard what the folder holds and start again")
    swp.add_argument("--dry-run", action="store_true", help="check the sweep and print what it would run, run nothing")
    _output_options(swp)
    swp.set_defaults(func=_sweep)

    scn = sub.add_parser(
        "scenario",
        help="a commented starting scenario file for a URDF (--template), or the scenario format's reference (--format-doc)",
        description="--template URDF prints a commented scenario file for the arm that runs as it is: the URDF's joints and "
        "their limits as comments (a gripper's mimic joints locked), Slotine-Li with gradient adaptation on the base parameters, "
        "gains sized from the arm's inertias, a sinusoid inside the joint limits, sampled at 1 kHz. --format-doc prints every "
        "field of the scenario format with its default and allowed values (docs/scenario-format.md).",
    )
    what = scn.add_mutually_exclusive_group(required=True)
    what.add_argument("--template", metavar="URDF", default=None, help="the arm to write a starting scenario for")
    what.add_argument("--format-doc", action="store_true", help="the reference of the scenario format (Markdown)")
    scn.add_argument("--duration", type=float, default=5.0, help="--template: seconds of the run (default 5)")
    scn.add_argument("--out", default=None, metavar="FILE", help="write to FILE instead of stdout")
    scn.set_defaults(func=_scenario)
    knd = sub.add_parser(
        "kinds",
        help="every kind a scenario can name (controllers, laws, trajectories, ...; cooperative ones too), with its fields",
        description="List the registry of kinds: for every scenario field that names a kind, its kinds with a line of description "
        "and the fields each requires and accepts; first those of single-arm scenarios, then those of cooperative ones ([[arms]]).",
    )
    knd.add_argument("--cooperative", action="store_true", help="only the kinds of cooperative scenarios")
    knd.add_argument("--json", action="store_true", help="print both registries as JSON")
    knd.set_defaults(func=_kinds)
    return p


class _PipeSafe(io.TextIOBase):
    """A text stream that survives its reader going away (``| head``): the first broken pipe
    points the file descriptor at the null device (so nothing later, not even the final flush at
    exit, fails) and every later write is dropped."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
        self.broken = False

    def _close_quietly(self) -> None:
        self.broken = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, io.UnsupportedOperation):
            pass

    def _guard(self, call: Any, *args: Any) -> Any:
        if self.broken:
            return None
        try:
            return call(*args)
        except BrokenPipeError:
            self._close_quietly()
        except OSError as e:
            if e.errno != errno.EPIPE:
                raise
            self._close_quietly()
        return None

    def write(self, text: str) -> int:
        """Writes `text` (dropped once the pipe is broken)."""
        self._guard(self._stream.write, text)
        return len(text)

    def flush(self) -> None:
        """Flushes (nothing once the pipe is broken)."""
        self._guard(self._stream.flush)

    def isatty(self) -> bool:
        """Whether the stream is a terminal."""
        return (not self.broken) and self._stream.isatty()

    def fileno(self) -> int:
        """The underlying file descriptor."""
        return self._stream.fileno()

    @property
    def encoding(self) -> str:  # type: ignore[override]
        """The underlying stream's encoding."""
        return getattr(self._stream, "encoding", "utf-8")

    def writable(self) -> bool:
        """True."""
        return True


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); returns the exit status.

    Output that nobody reads any more (a closed pipe) is dropped without a traceback and the
    command finishes with its usual status; Ctrl-C outside a run exits with 130.

    Parameters
    ----------
    argv : sequence of str, optional

    Returns
    -------
    int
    """
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _PipeSafe(out), _PipeSafe(err)
    try:
        args = _parser().parse_args(argv)
        if args.command == "info" and args.samples < 1:
            print("adaptarm info: --samples must be >= 1", file=sys.stderr)
            return 2
        status = int(args.func(args))
        sys.stdout.flush()
        return status
    except KeyboardInterrupt:
        print("\nadaptarm: interrupted", file=sys.stderr)
        return 130
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        sys.stdout, sys.stderr = out, err


if __name__ == "__main__":
    sys.exit(main())
