"""Zribi & Ahmad 1991 (ZA91-coop, SPEC.md section 3) reproduced: two planar 3-link arms carrying
a bar, adaptive in arm and bar parameters (the project's reconstruction of the paper's Theorem 1;
the paper's control law is not legible), with its switching sigma-modification (Theorem 2).

What is run (from ``adaptarm/data/za91_coop.toml``, the case's scenario file):

* the consistent-reference controller, 20 s, the bar's centre on a circle of 0.06 m and a tilt
  ``0.15 sin(2 pi t / 4)``, estimates 40 % off (``consistent``);
* the paper's joint-reference variant on the same case (``joint``), whose Lyapunov derivative has
  the extra term ``sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i)``, integrated here;
* the consistent controller sampled at 1 kHz with the integral internal-force loop on the
  measured grasp wrenches (``force_loop``), and the effect of the load shares (``shares``:
  ``3 : 1``) and of the squeeze (``no_squeeze``: 0 N against 5 N);
* the bar held still under a bounded torque disturbance for 600 s with the plain gradient law
  (``gradient_disturbed``) and with switching sigma (``sigma_disturbed``);
* beyond the paper, two Pandas lifting a 0.3 m box by 0.1 m and turning it by 0.3 rad with the
  same controller in 3-D (redundant arms, 18 joints; ``two_pandas``, from
  ``adaptarm/data/two_panda_box.toml``), sampled at 1 kHz with the internal-force loop.

``V = sum_i s_i^T H_i s_i / 2 + s_o^T M_o s_o / 2 + sum a~^T Gamma^-1 a~ / 2`` is computed here
from the logged sliding variables and estimates with the arms' mass matrices evaluated
independently (`planar_mass_matrix`), and checked against the logged dissipation
``D = int s^T K s + s_o^T K_o s_o``: ``V + D`` stays at ``V(0)`` (consistent), ``V + D - X`` with
``X`` the extra term's integral (joint variant). The core computes the same ``V`` with the true
models (``run.lyapunov``) and certifies the balance (``run.certificate``), which `certificate`
reports; the two ``V`` agree to rounding (tests/test_cooperative_run.py).

Examples
--------
>>> from adaptarm.reproduce import zribi1991
>>> s = zribi1991.scenario(duration=0.05)
>>> s["object"]["mass"], len(s["arms"])
(1.5, 2)
"""

from __future__ import annotations

import copy
import json
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .. import plots as _plots
from .. import report
from .._core import Run, SimulationError, simulate
from . import Outcome

__all__ = ["TITLE", "VERDICT", "checks", "figures", "lyapunov", "planar_mass_matrix", "reproduce", "run_all", "scenario", "two_panda_checks", "two_panda_figures", "two_panda_scenario"]

TITLE = "Zribi & Ahmad 1991 (ZA91-coop): two planar arms carrying a bar, adaptive in arm and load parameters, switching sigma"
"""What is reproduced (the report's title)."""

VERDICT = ("the paper's facts hold", "SOME CHECKS FAIL")
"""The last line printed: every check holds, or one does not."""

SCENARIO_FILE = Path(__file__).resolve().parent.parent / "data" / "za91_coop.toml"
"""The case's scenario file."""

TWO_PANDA_FILE = Path(__file__).resolve().parent.parent / "data" / "two_panda_box.toml"
"""The two-Panda case's scenario file (its URDF, ``panda.urdf``, beside it)."""

TWO_PANDA_CASES = ("two_pandas",)
"""The spatial cases among `run_all`'s (their table row, checks and figures are their own)."""

TWO_PANDA_SETTLED = 2.8
"""The two-Panda checks' tracking starts here (s): 0.5 s after the lift-and-turn ends (2.3 s)."""

DISTURBED_DURATION = 600.0
"""The long run under disturbance (s)."""

SIGMA0 = 0.5
"""Switching sigma's ``sigma0`` (1/s)."""

M0_RELATIVE = 1.05
"""Switching sigma's ``M0`` of each law, relative to the norm of its starting estimate."""


def scenario(**changes: Any) -> dict[str, Any]:
    """The ZA91-coop scenario as a dict, with dotted-path changes (``"load.squeeze": 0.0``, or
    keyword arguments for top-level fields).

    Parameters
    ----------
    **changes
        Field changes; a key ``a__b`` means ``a.b``.

    Returns
    -------
    dict
    """
    s = tomllib.loads(SCENARIO_FILE.read_text())
    for key, value in changes.items():
        path = key.replace("__", ".").split(".")
        node = s
        for p in path[:-1]:
            node = node.setdefault(p, {})
        node[path[-1]] = copy.deepcopy(value)
    return s


def two_panda_scenario(**changes: Any) -> dict[str, Any]:
    """The two-Panda scenario (``two_panda_box.toml``) as a dict with its URDF paths made absolute,
    with dotted-path changes as `scenario`.

    Parameters
    ----------
    **changes
        Field changes; a key ``a__b`` means ``a.b``.

    Returns
    -------
    dict

    Examples
    --------
    >>> s = two_panda_scenario(duration=0.1)
    >>> s["space"], [a["name"] for a in s["arms"]], s["object"]["mass"]
    ('spatial', ['panda1', 'panda2'], 1.2)
    """
    s = tomllib.loads(TWO_PANDA_FILE.read_text())
    for arm in s["arms"]:
        arm["urdf"] = str(TWO_PANDA_FILE.parent / arm["urdf"])
    for key, value in changes.items():
        path = key.replace("__", ".").split(".")
        node = s
        for p in path[:-1]:
            node = node.setdefault(p, {})
        node[path[-1]] = copy.deepcopy(value)
    return s


def planar_mass_matrix(q: np.ndarray, lengths: list[float], masses: list[float]) -> np.ndarray:
    """The mass matrix of a planar chain of uniform rods (revolute joints about z), from the
    links' centre-of-mass Jacobians: ``H = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i``, ``I_i = m l^2 / 12``.

    Parameters
    ----------
    q : numpy.ndarray
        Joint angles (relative), shape (n,).
    lengths, masses : list of float

    Returns
    -------
    numpy.ndarray
        Shape (n, n).
    """
    n = len(q)
    phi = np.cumsum(q)
    joints = np.zeros((n + 1, 2))
    for i in range(n):
        joints[i + 1] = joints[i] + lengths[i] * np.array([np.cos(phi[i]), np.sin(phi[i])])
    h = np.zeros((n, n))
    for i in range(n):
        c = joints[i] + 0.5 * lengths[i] * np.array([np.cos(phi[i]), np.sin(phi[i])])
        jv = np.zeros((2, n))
        for j in range(i + 1):
            r = c - joints[j]
            jv[:, j] = [-r[1], r[0]]
        jw = np.array([1.0 if j <= i else 0.0 for j in range(n)])
        h += masses[i] * jv.T @ jv + masses[i] * lengths[i] ** 2 / 12.0 * np.outer(jw, jw)
    return h


def _true_parameters(s: dict[str, Any]) -> np.ndarray:
    """The true parameters in the controller's order: per link ``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy,
    Ixz, Iyz, Izz]`` about the joint (parallel axes), then the bar's ``[m, mc_x, mc_y, I_zz]``."""
    out: list[float] = []
    for arm in s["arms"]:
        for length, mass in zip(arm["lengths"], arm["masses"]):
            i_c = mass * length**2 / 12.0
            i_o = i_c + mass * (length / 2) ** 2
            out += [mass, mass * length / 2, 0.0, 0.0, 1e-9 * mass * length**2, 0.0, i_o, 0.0, 0.0, i_o]
    o = s["object"]
    com = np.array(o.get("com", [0.0, 0.0, 0.0]))
    izz = o["inertia"][2] + o["mass"] * (com[0] ** 2 + com[1] ** 2)
    out += [o["mass"], o["mass"] * com[0], o["mass"] * com[1], izz]
    return np.array(out)


def _bar_mass_matrix(pose: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``M_o`` of the planar object about its frame's origin, world axes (object.rs)."""
    m, hx, hy, izz = theta
    c, s_ = np.cos(pose[2]), np.sin(pose[2])
    h = np.array([c * hx - s_ * hy, s_ * hx + c * hy])
    return np.array([[m, 0.0, -h[1]], [0.0, m, h[0]], [-h[1], h[0], izz]])


def lyapunov(run: Run, s: dict[str, Any]) -> np.ndarray:
    """``V(t)`` from a run's logged ``q``, ``s_arms``, ``s_object``, ``object_pose`` and
    ``theta_hat`` and the true parameters (see the module documentation).

    Parameters
    ----------
    run : Run
    s : dict
        The run's scenario.

    Returns
    -------
    numpy.ndarray
        Shape (N,).
    """
    theta = _true_parameters(s)
    gammas = np.concatenate([np.full(10 * len(a["lengths"]), a["gamma"]) for a in s["arms"]] + [np.full(4, s["object"]["gamma"])])
    q, sa, so, pose, th = run.q, run["s_arms"], run["s_object"], run["object_pose"], run.theta_hat
    v = np.zeros(run.t.size)
    for k in range(run.t.size):
        off = 0
        for arm in s["arms"]:
            n = len(arm["lengths"])
            h = planar_mass_matrix(q[k, off : off + n], arm["lengths"], arm["masses"])
            v[k] += 0.5 * sa[k, off : off + n] @ h @ sa[k, off : off + n]
            off += n
        v[k] += 0.5 * so[k] @ _bar_mass_matrix(pose[k], theta[-4:]) @ so[k]
    v += 0.5 * np.sum((th - theta) ** 2 / gammas, axis=1)
    return v


def extra_term_integral(run: Run) -> np.ndarray:
    """``X(t) = int sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i) dt`` (trapezoids over the log;
    the wrench arrays are (N, arms, 3))."""
    rate = np.sum(run["reference_mismatch"] * (run["wrench_desired"] - run["contact_wrench"]), axis=(1, 2))
    x = np.zeros_like(rate)
    x[1:] = np.cumsum(0.5 * np.diff(run.t) * (rate[1:] + rate[:-1]))
    return x


def _cases() -> dict[str, dict[str, Any]]:
    hold = {"kind": "hold", "start": [0.6, 0.45, 0.0]}
    disturbance = {"constant": 0.0, "amplitude": [1.5, 1.0, 0.3, 1.5, 1.0, 0.3], "frequency": [0.7, 1.1, 1.7, 0.9, 1.3, 2.3]}
    long = {
        "duration": DISTURBED_DURATION,
        "object.trajectory": hold,
        "disturbance": disturbance,
        "sampling.period": 0.002,
        "output.decimation": 250,
    }
    return {
        "consistent": scenario(),
        "joint": scenario(**{"controller.reference": "joint", "controller.clik_gain": 20.0, "output.decimation": 1}),
        "force_loop": scenario(**{"sampling.mode": "sampled", "load.force_integral_gain": 50.0}),
        "shares": scenario(**{"duration": 8.0, "load.shares": [3.0, 1.0]}),
        "no_squeeze": scenario(**{"duration": 8.0, "load.squeeze": 0.0}),
        "gradient_disturbed": scenario(**long),
        "sigma_disturbed": scenario(**long, **{"adaptation.robust": "switching_sigma", "adaptation.sigma0": SIGMA0, "adaptation.m0": M0_RELATIVE}),
        "two_pandas": two_panda_scenario(),
    }


def run_all(progress: Any = None, *, cases: list[str] | None = None) -> tuple[dict[str, Run], dict[str, dict[str, Any]]]:
    """Runs the cases (all by default).

    Parameters
    ----------
    progress : adaptarm._progress.Progress, optional
    plant : {"adaptarm"}, optional
        What integrates the arms and the object: only adaptarm's own plant (`PLANTS`).
    cases : list of str, optional

    Returns
    -------
    (dict of Run, dict of scenario dicts)
    """
    all_cases = _cases()
    names = cases or list(all_cases)
    runs = {}
    for i, name in enumerate(names):
        if progress is not None:
            progress.batch(i, len(names))
        runs[name] = simulate(all_cases[name])
    return runs, {n: all_cases[n] for n in names}


def _after(run: Run, name: str, t0: float, cols: slice = slice(None)) -> float:
    a = run[name]
    return float(np.abs(a[run.t >= t0][:, cols]).max())


def _law_norms(run: Run, s: dict[str, Any]) -> np.ndarray:
    """``|a^|`` of each law (arm 1, arm 2, bar) over time, shape (N, 3)."""
    th = run.theta_hat
    out, off = [], 0
    for arm in s["arms"]:
        p = 10 * len(arm["lengths"])
        out.append(np.linalg.norm(th[:, off : off + p], axis=1))
        off += p
    out.append(np.linalg.norm(th[:, off:], axis=1))
    return np.stack(out, axis=1)


def checks(runs: dict[str, Run], cases: dict[str, dict[str, Any]]) -> list[tuple[str, bool]]:
    """The facts the issue asks of ZA91-coop, checked on the runs of `run_all`.

    Parameters
    ----------
    runs : dict of Run
    cases : dict of scenario dicts

    Returns
    -------
    list of (str, bool)
    """
    out: list[tuple[str, bool]] = []
    c = runs["consistent"]
    pos, ang = _after(c, "object_pose_error", 10.0, slice(0, 2)), _after(c, "object_pose_error", 10.0, slice(2, 3))
    out.append((f"consistent: bar pose error after 10 s {pos * 1e3:.3f} mm (< 1 mm) and {ang:.2e} rad (< 0.005 rad)", pos < 1e-3 and ang < 5e-3))
    v = lyapunov(c, cases["consistent"])
    d = c["dissipation"][:, 0]
    drift = float(np.abs(v + d - v[0]).max())
    rise = float(np.diff(v).max())
    out.append((f"consistent: V + D = V(0) to {drift / v[0]:.1e} of V(0) (< 1e-6; V' = -s^T K s - s_o^T K_o s_o)", drift < 1e-6 * v[0]))
    out.append((f"consistent: V non-increasing, its largest rise between log rows {rise:.1e} (<= 1e-9 V(0))", rise <= 1e-9 * v[0]))
    j = runs["joint"]
    pos_j, ang_j = _after(j, "object_pose_error", 10.0, slice(0, 2)), _after(j, "object_pose_error", 10.0, slice(2, 3))
    out.append((f"joint variant: bar pose error after 10 s {pos_j * 1e3:.3f} mm and {ang_j:.2e} rad (< 1 mm, < 0.005 rad)", pos_j < 1e-3 and ang_j < 5e-3))
    vj = lyapunov(j, cases["joint"])
    xj = extra_term_integral(j)
    dj = j["dissipation"][:, 0]
    bal = float(np.abs(vj + dj - xj - vj[0]).max())
    out.append(
        (
            f"joint variant: its extra term's integral X(20 s) = {xj[-1]:.3e} (largest |X| {np.abs(xj).max():.2e}); V + D - X = V(0) to {bal / vj[0]:.1e} of V(0) (< 1e-5)",
            bal < 1e-5 * vj[0] and np.abs(xj).max() > 0.0,
        )
    )
    f = runs["force_loop"]
    sq_f = float(np.abs(f["squeeze"][f.t >= 10.0, 0] - 5.0).max())
    sq_c = float(np.abs(c["squeeze"][c.t >= 10.0, 0] - 5.0).max())
    out.append((f"internal-force loop: squeeze within {sq_f:.3f} N of its 5 N set point after 10 s (< 0.05 N; {sq_c:.2f} N without the loop)", sq_f < 0.05))
    res = max(float(r["grasp_residual"].max()) for r in runs.values())
    out.append((f"the grasps hold in every run: grasp residual <= {res:.1e} m/rad (<= 1e-9)", res <= 1e-9))
    sh, eq = runs["shares"], runs["no_squeeze"]
    late_s, late_e = sh.t >= 2.0, eq.t >= 2.0
    share = float(np.mean(sh["contact_wrench"][late_s, 0, 1] / (sh["contact_wrench"][late_s, 0, 1] + sh["contact_wrench"][late_s, 1, 1])))
    share_eq = float(np.mean(c["contact_wrench"][c.t >= 2.0, 0, 1] / (c["contact_wrench"][c.t >= 2.0, 0, 1] + c["contact_wrench"][c.t >= 2.0, 1, 1])))
    out.append((f"load shares 3 : 1 give arm 1 {share:.2f} of the lift ({share_eq:.2f} with 1 : 1)", share > 0.65 and abs(share_eq - 0.5) < 0.1))
    sq0 = float(np.mean(eq["squeeze"][late_e, 0]))
    sq5 = float(np.mean(c["squeeze"][(c.t >= 2.0) & (c.t <= 8.0), 0]))
    out.append((f"the squeeze setting moves the internal force: mean squeeze {sq0:.2f} N (set 0) against {sq5:.2f} N (set 5)", sq5 - sq0 > 2.5))
    g, sg = runs["gradient_disturbed"], runs["sigma_disturbed"]
    ng, ns = _law_norms(g, cases["gradient_disturbed"]), _law_norms(sg, cases["sigma_disturbed"])
    t = g.t
    k100, k300 = np.searchsorted(t, 100.0), np.searchsorted(t, 300.0)
    growth = ng[-1] - ng[k300]
    growth_early = ng[k300] - ng[k100]
    drifting = bool(np.max(growth) > 0.02 * np.max(ng[0]) and np.max(growth_early) > 0)
    out.append((f"gradient under disturbance, held still: |a^| of the laws grows by {np.array2string(growth, precision=3)} over the last {t[-1] - t[k300]:.0f} s (it keeps drifting)", drifting))
    m0 = M0_RELATIVE * ns[0]
    engaged = bool(np.any(ns.max(axis=0) > m0))
    out.append(
        (
            f"switching sigma: |a^| stays below 2 M0 ({np.array2string(ns.max(axis=0) / m0, precision=2)} M0 at most; the leakage engaged above M0: {engaged})",
            bool(np.all(ns.max(axis=0) < 2.0 * m0)) and engaged,
        )
    )
    growth_s = ns[-1] - ns[k300]
    out.append(
        (
            f"switching sigma stops the drift: |a^| changes by {np.array2string(growth_s, precision=3)} over the last {t[-1] - t[k300]:.0f} s (gradient: {np.array2string(growth, precision=3)})",
            bool(np.max(np.abs(growth_s)) < 0.25 * np.max(growth)),
        )
    )
    half = sg.t >= sg.t[-1] / 2
    e_late, e_early = float(np.abs(sg["object_pose_error"][half]).max()), float(np.abs(sg["object_pose_error"][~half & (sg.t > 10.0)]).max())
    out.append((f"switching sigma: errors bounded (largest pose error {e_early:.2e} in the first half, {e_late:.2e} in the second)", e_late < 2.0 * e_early + 1e-4))
    if "two_pandas" in runs:
        out += two_panda_checks(runs["two_pandas"], cases["two_pandas"])
    return out


def table(runs: dict[str, Run], cases: dict[str, dict[str, Any]]) -> str:
    """A Markdown table: per case, the pose errors after 10 s, the largest torque, the squeeze and
    the grasp residual."""
    rows = ["| case | duration (s) | pose error after 10 s (mm, mrad) | max abs tau (N m) | mean squeeze after 2 s (N) | max grasp residual |", "|---|---|---|---|---|---|"]
    for name, r in runs.items():
        if name in TWO_PANDA_CASES:
            rows.append(two_panda_row(name, r))
            continue
        t0 = min(10.0, r.t[-1] / 2)
        pos, ang = _after(r, "object_pose_error", t0, slice(0, 2)), _after(r, "object_pose_error", t0, slice(2, 3))
        rows.append(
            f"| {name} | {r.t[-1]:g} | {pos * 1e3:.3f}, {ang * 1e3:.3f} | {np.abs(r.tau).max():.2f} | {np.mean(r['squeeze'][r.t >= 2.0, 0]):.2f} | {r['grasp_residual'].max():.1e} |"
        )
    return "\n".join(rows)


def figures(runs: dict[str, Run], cases: dict[str, dict[str, Any]], out: str | os.PathLike[str]) -> list[Path]:
    """The case's figures: the bar's path against the desired one, pose errors, torques per arm,
    contact and internal wrenches, arm and load estimates, gradient against switching sigma.

    Parameters
    ----------
    runs : dict of Run
    cases : dict of scenario dicts
    out : str or os.PathLike

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    paths = []
    c, j = runs["consistent"], runs["joint"]
    fig = _plots.new_figure((6.0, 5.0))
    ax = fig.subplots()
    ref = c["object_pose_ref"]
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.0, label="desired")
    ax.plot(c["object_pose"][:, 0], c["object_pose"][:, 1], lw=1.2, label="consistent")
    ax.plot(j["object_pose"][:, 0], j["object_pose"][:, 1], lw=1.0, alpha=0.7, label="joint (paper's)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("The bar's centre against the desired circle")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_plots.save_figure(fig, d / "bar_path.png"))

    fig, axes = _plots.joint_axes(3, "Bar pose errors e_o (x, y, angle)")
    for k, label in enumerate(["e_x (m)", "e_y (m)", "e_angle (rad)"]):
        for name, r in (("consistent", c), ("joint", j)):
            axes[k].plot(r.t, r["object_pose_error"][:, k], lw=1.0, label=name)
        axes[k].set_ylabel(label)
        axes[k].set_yscale("symlog", linthresh=1e-5)
    axes[0].legend(fontsize=8)
    paths.append(_plots.save_figure(fig, d / "pose_errors.png"))

    fig, axes = _plots.joint_axes(2, "Joint torques per arm (consistent)")
    for a in range(2):
        for i in range(3):
            axes[a].plot(c.t, c.tau[:, 3 * a + i], lw=1.0, label=c.joint_names[3 * a + i])
        axes[a].set_ylabel("tau (N m)")
        axes[a].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "torques.png"))

    fig, axes = _plots.joint_axes(2, "Contact wrenches F_i (solid) and internal wrenches (dashed); force-loop case")
    f = runs["force_loop"]
    for a in range(2):
        for k, lab in enumerate(["f_x", "f_y", "m_z"]):
            line = axes[a].plot(f.t, f["contact_wrench"][:, a, k], lw=1.0, label=f"arm{a + 1} {lab}")[0]
            axes[a].plot(f.t, f["internal_wrench"][:, a, k], "--", lw=0.8, color=line.get_color())
        axes[a].set_ylabel("N, N m")
        axes[a].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "wrenches.png"))

    fig, axes = _plots.joint_axes(2, "Squeeze: with the internal-force loop, without, and set to 0 N")
    for name in ("consistent", "force_loop", "no_squeeze"):
        r = runs[name]
        axes[0].plot(r.t, r["squeeze"][:, 0], lw=1.0, label=name)
    axes[0].axhline(5.0, color="k", lw=0.6, ls=":")
    axes[0].set_ylabel("squeeze (N)")
    axes[0].legend(fontsize=7)
    for name in ("consistent", "shares"):
        r = runs[name]
        w = r["contact_wrench"]
        axes[1].plot(r.t, w[:, 0, 1] / (w[:, 0, 1] + w[:, 1, 1]), lw=1.0, label=f"{name} ({cases[name]['load']['shares']})")
    axes[1].set_ylabel("arm 1's share of f_y")
    axes[1].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "load_distribution.png"))

    fig, axes = _plots.joint_axes(2, "Estimates relative to the true parameters (consistent): arms and bar")
    theta = _true_parameters(cases["consistent"])
    big = np.abs(theta) > 1e-6
    rel = (c.theta_hat[:, big] - theta[big]) / np.abs(theta[big])
    names = [n for n, b in zip(c.parameter_names, big) if b]
    for k, n in enumerate(names):
        (axes[1] if n.startswith("object/") else axes[0]).plot(c.t, rel[:, k], lw=0.8, label=n)
    axes[0].set_ylabel("arms (a^ - a) / |a|")
    axes[1].set_ylabel("bar (a^ - a) / |a|")
    axes[1].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "estimates.png"))

    g, sg = runs["gradient_disturbed"], runs["sigma_disturbed"]
    ng, ns = _law_norms(g, cases["gradient_disturbed"]), _law_norms(sg, cases["sigma_disturbed"])
    fig, axes = _plots.joint_axes(2, f"Held still under a bounded torque disturbance, {DISTURBED_DURATION:g} s")
    for k, lab in enumerate(["arm1", "arm2", "bar"]):
        line = axes[0].plot(g.t, ng[:, k], lw=1.0, label=f"{lab}: gradient")[0]
        axes[0].plot(sg.t, ns[:, k], "--", lw=1.0, color=line.get_color(), label=f"{lab}: switching sigma")
        axes[0].axhline(2 * M0_RELATIVE * ns[0, k], color=line.get_color(), lw=0.5, ls=":")
    axes[0].set_ylabel("|a^| (dotted: 2 M0)")
    axes[0].legend(fontsize=6, ncol=2)
    axes[1].plot(g.t, np.linalg.norm(g["object_pose_error"], axis=1), lw=1.0, label="gradient")
    axes[1].plot(sg.t, np.linalg.norm(sg["object_pose_error"], axis=1), lw=1.0, label="switching sigma")
    axes[1].set_ylabel("|e_o|")
    axes[1].set_yscale("log")
    axes[1].set_ylim(1e-5, None)
    axes[1].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "sigma_vs_gradient.png"))
    if "two_pandas" in runs:
        paths += two_panda_figures(runs["two_pandas"], cases["two_pandas"], d)
    return paths


def _per_arm(a: np.ndarray, arms: int) -> np.ndarray:
    """A logged wrench array as (N, arms, m), whether it is logged (N, arms * m) or (N, arms, m)."""
    return np.reshape(np.asarray(a), (a.shape[0], arms, -1))


def _rotation_vectors(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation vectors ``log(R)`` (rad, world axes) of unit quaternions ``(w, x, y, z)``, shape (N, 3)."""
    q = np.asarray(quat_wxyz, dtype=float)
    q = q * np.where(q[:, :1] < 0.0, -1.0, 1.0)
    v = q[:, 1:]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, q[:, 0])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return v * scale[:, None]


def two_panda_checks(run: Run, s: dict[str, Any]) -> list[tuple[str, bool]]:
    """The two-Panda case's facts (beyond the paper), checked on its run.

    * tracking once the lift-and-turn has ended (from `TWO_PANDA_SETTLED`): the box's position
      error below 1 mm and its rotation error below 2 mrad (2 mrad turn the grasp points, 0.15 m
      from the box's centre, by 0.3 mm), and the box at its goal (up by the lift, turned by the
      turn, to the same tolerances);
    * the grasps hold over the whole run: the residual of every grasp (the norm of its position
      and rotation error, so both) at most 1e-9 m and rad, the bound asked of the plant;
    * the internal wrench at its set point from 1 s on (the integral internal-force loop has
      settled; its start transient is the 20 % model error's): ``|P F - F_int^d|`` below 0.05 N and
      0.05 N m per component (0.5 % of the 10 N squeeze, ZA91-coop's tolerance), the mean
      squeeze within 0.05 N of the setting.

    Parameters
    ----------
    run : Run
        The ``two_pandas`` run of `run_all`.
    s : dict
        Its scenario.

    Returns
    -------
    list of (str, bool)
    """
    out: list[tuple[str, bool]] = []
    t = run.t
    late = t >= TWO_PANDA_SETTLED
    if not late.any() or t[-1] < 1.0:
        return [(f"two Pandas: the run ends at {t[-1]:g} s, before the checks' {TWO_PANDA_SETTLED:g} s", False)]
    e = run["object_pose_error"]
    pos, rot = float(np.abs(e[late, :3]).max()), float(np.abs(e[late, 3:]).max())
    out.append((f"two Pandas: box pose error after {TWO_PANDA_SETTLED:g} s {pos * 1e3:.3f} mm (< 1 mm) and {rot * 1e3:.3f} mrad (< 2 mrad); largest during the run {np.abs(e[:, :3]).max() * 1e3:.2f} mm", pos < 1e-3 and rot < 2e-3))
    tr = s["object"]["trajectory"]
    goal = np.array(tr["poses"][-1], dtype=float)
    pose = run["object_pose"][-1]
    lift_err = float(np.abs(pose[:3] - goal[:3]).max())
    turn = _rotation_vectors(run["object_pose"][-1:, 3:])[0]
    turn_err = float(np.abs(turn - goal[3:]).max())  # a turn about z alone: its roll-pitch-yaw is its rotation vector
    out.append((f"two Pandas: the box is lifted by {pose[2] - tr['start'][2]:.4f} m and turned by {turn[2]:.4f} rad about z (goal {goal[2] - tr['start'][2]:g} m, {goal[5]:g} rad; off by {lift_err * 1e3:.3f} mm, {turn_err * 1e3:.3f} mrad)", lift_err < 1e-3 and turn_err < 2e-3))
    res = float(run["grasp_residual"].max())
    out.append((f"two Pandas: the grasps hold, grasp residual <= {res:.1e} m and rad over the whole run (<= 1e-9)", res <= 1e-9))
    arms = len(s["arms"])
    settled = t >= 1.0
    d = _per_arm(run["internal_wrench"], arms)[settled] - _per_arm(run["internal_wrench_desired"], arms)[settled]
    df, dm = float(np.abs(d[:, :, :3]).max()), float(np.abs(d[:, :, 3:]).max())
    squeeze = float(s["load"].get("squeeze", 0.0))
    sq = float(np.abs(run["squeeze"][settled, 0] - squeeze).max())
    out.append((f"two Pandas: internal wrench at its set point after 1 s, |P F - F_int^d| <= {df:.1e} N and {dm:.1e} N m (< 0.05), squeeze within {sq:.1e} N of {squeeze:g} N", df < 0.05 and dm < 0.05 and sq < 0.05))
    return out


def two_panda_row(name: str, run: Run) -> str:
    """The two-Panda case's row of `table` (its pose error after `TWO_PANDA_SETTLED`, or over
    the last half of a shorter run)."""
    late = run.t >= min(TWO_PANDA_SETTLED, run.t[-1] / 2)
    e = run["object_pose_error"]
    pos, rot = float(np.abs(e[late, :3]).max()), float(np.abs(e[late, 3:]).max())
    return f"| {name} (spatial, 18 joints) | {run.t[-1]:g} | {pos * 1e3:.3f}, {rot * 1e3:.3f} (after {TWO_PANDA_SETTLED:g} s) | {np.abs(run.tau).max():.2f} | {np.mean(run['squeeze'][run.t >= 2.0, 0]):.2f} | {run['grasp_residual'].max():.1e} |"


def two_panda_figures(run: Run, s: dict[str, Any], out: str | os.PathLike[str]) -> list[Path]:
    """The two-Panda case's figures: the box's position and orientation against the desired ones,
    pose errors and the grasp residual, torques per arm, contact and internal wrenches.

    Parameters
    ----------
    run : Run
    s : dict
        Its scenario.
    out : str or os.PathLike

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    paths = []
    t = run.t
    names = [a["name"] for a in s["arms"]]
    arms = len(names)
    pose, ref = run["object_pose"], run["object_pose_ref"]
    fig, axes = _plots.joint_axes(2, "Two Pandas: the box's position and orientation (solid) against the desired (dashed)")
    for k, lab in enumerate("xyz"):
        line = axes[0].plot(t, pose[:, k], lw=1.0, label=lab)[0]
        axes[0].plot(t, ref[:, k], "--", lw=0.8, color=line.get_color())
    axes[0].set_ylabel("position (m)")
    axes[0].legend(fontsize=7)
    rv, rv_ref = _rotation_vectors(pose[:, 3:]), _rotation_vectors(ref[:, 3:])
    for k, lab in enumerate("xyz"):
        line = axes[1].plot(t, rv[:, k], lw=1.0, label=f"rotation vector {lab}")[0]
        axes[1].plot(t, rv_ref[:, k], "--", lw=0.8, color=line.get_color())
    axes[1].set_ylabel("orientation log R (rad)")
    axes[1].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "two_pandas_pose.png"))

    fig, axes = _plots.joint_axes(3, "Two Pandas: pose errors e_o and the grasp residual")
    e = run["object_pose_error"]
    for k, lab in enumerate(["e_x", "e_y", "e_z"]):
        axes[0].plot(t, e[:, k], lw=1.0, label=lab)
    axes[0].set_ylabel("position (m)")
    for k, lab in enumerate(["e_rx", "e_ry", "e_rz"]):
        axes[1].plot(t, e[:, 3 + k], lw=1.0, label=lab)
    axes[1].set_ylabel("rotation (rad)")
    for ax in axes[:2]:
        ax.set_yscale("symlog", linthresh=1e-5)
        ax.axvline(TWO_PANDA_SETTLED, color="k", lw=0.5, ls=":")
        ax.legend(fontsize=7, ncol=3)
    res = run["grasp_residual"]
    for i, n in enumerate(names):
        axes[2].plot(t, np.maximum(res[:, i], 1e-16), lw=1.0, label=n)
    axes[2].axhline(1e-9, color="k", lw=0.6, ls=":")
    axes[2].set_yscale("log")
    axes[2].set_ylabel("grasp residual (m, rad)")
    axes[2].legend(fontsize=7)
    paths.append(_plots.save_figure(fig, d / "two_pandas_errors.png"))

    fig, axes = _plots.joint_axes(arms, "Two Pandas: joint torques per arm")
    per = run.tau.shape[1] // arms
    for a in range(arms):
        for i in range(per):
            axes[a].plot(t, run.tau[:, per * a + i], lw=0.9, label=run.joint_names[per * a + i].split("/")[-1])
        axes[a].set_ylabel(f"{names[a]} tau (N m, N)")
        axes[a].legend(fontsize=6, ncol=3)
    paths.append(_plots.save_figure(fig, d / "two_pandas_torques.png"))

    fig, axes = _plots.joint_axes(2 * arms, "Two Pandas: contact wrenches F_i (solid) and internal wrenches P F (dashed)")
    f, fi = _per_arm(run["contact_wrench"], arms), _per_arm(run["internal_wrench"], arms)
    for a in range(arms):
        for part, labels, unit in ((0, ["f_x", "f_y", "f_z"], "N"), (1, ["m_x", "m_y", "m_z"], "N m")):
            ax = axes[2 * a + part]
            for k, lab in enumerate(labels):
                line = ax.plot(t, f[:, a, 3 * part + k], lw=1.0, label=lab)[0]
                ax.plot(t, fi[:, a, 3 * part + k], "--", lw=0.8, color=line.get_color())
            ax.set_ylabel(f"{names[a]} ({unit})")
            ax.legend(fontsize=6, ncol=3)
            # the scale of the run after the first 0.1 s (the start transient's spike off the axes)
            tail = f[t >= 0.1, a, 3 * part : 3 * part + 3]
            if tail.size:
                lo, hi = float(tail.min()), float(tail.max())
                pad = 0.1 * (hi - lo) + 1e-3
                ax.set_ylim(lo - pad, hi + pad)
    paths.append(_plots.save_figure(fig, d / "two_pandas_wrenches.png"))
    return paths


def certificate(runs: dict[str, Run], cases: dict[str, dict[str, Any]]) -> str:
    """The Lyapunov balance of the consistent and joint runs, in words and numbers, from the
    core's certificate of each run (``run.certificate``, ``run.lyapunov``)."""
    lines = ["ZA91-coop Lyapunov certificate (the project's reconstruction of ZA91 Theorem 1)", ""]
    texts = []
    for name in ("consistent", "joint"):
        r = runs[name]
        c, v = r.certificate, r.lyapunov
        if c is None or v is None:
            raise ValueError(f"the {name} run has no certificate or Lyapunov function (every cooperative run of adaptarm.simulate has both)")
        d = r["dissipation"][:, 0]
        balance, mono = c["lyapunov_balance"], c["lyapunov_nonincreasing"]
        lines.append(
            f"{name}: V(0) = {v[0]:.6f}, V(end) = {v[-1]:.6f}, D(end) = int s^T K s = {d[-1]:.6f}, X(end) = {c['extra_term_integral']:.3e}, "
            f"max |V + D - X - V(0)| = {-balance['worst_margin']:.2e} ({'held' if balance['held'] else 'did NOT hold'} to {balance['tolerance']:.1e}), "
            f"largest rise of V {-mono['worst_margin']:.2e}"
        )
        texts += ["", f"{name}:", c["text"]]
    lines += [
        "",
        "consistent references: V' = -sum s_i^T K_i s_i - s_o^T K_o s_o exactly (the internal wrenches do no work on consistent motions);",
        "joint references (the paper's): V' gains sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i), whose integral X is reported.",
    ]
    return "\n".join(lines + texts)


#: The plants this reproduction runs on: only adaptarm's own closed-chain plant (rigid grasps as
#: constraints; MuJoCo's welds are compliant, so a MuJoCo plant would not be the paper's system).
PLANTS = ("adaptarm",)


def reproduce(out: str | os.PathLike[str], *, plots: bool = True, progress: Any = None, plant: str = "adaptarm") -> Outcome:
    """Runs the cases and writes their runs, scenarios, report, table, certificate and figures to
    `out`.

    Parameters
    ----------
    out : str or os.PathLike
        Output directory (created).
    plots : bool, optional
        Write the figures (needs matplotlib).
    progress : adaptarm._progress.Progress, optional

    Returns
    -------
    Outcome
    """
    if plant not in PLANTS:
        raise ValueError(f"plant {plant!r} is not available for zribi1991; allowed: {', '.join(map(repr, PLANTS))}")
    d = Path(out)
    try:
        runs, cases = run_all(progress)
    except SimulationError as e:
        e.run.save(d / "zribi1991_partial.npz")
        return Outcome(stopped=f"a ZA91-coop run stopped early: {e}")
    written = []
    for name, r in runs.items():
        p = d / f"zribi1991_{name}.npz"
        r.save(p)
        written.append(p)
    written += report.write_texts(d, {"scenario.toml": SCENARIO_FILE.read_text(), "scenario_two_pandas.toml": TWO_PANDA_FILE.read_text(), "cases.json": json.dumps(cases, indent=1)})
    cks = checks(runs, cases)
    tab = table(runs, cases)
    cert = certificate(runs, cases)
    lines = [f"# {TITLE}", "", "## Runs", "", tab, "", "## Certificate", "", cert, "", "## The facts", ""]
    lines += report.check_lines(cks)
    text = "\n".join(lines)
    written += report.write_texts(d, {"report.md": text, "table.md": tab, "certificate.txt": cert})
    if plots:
        written += figures(runs, cases, d)
    return Outcome(text=text, written=written, ok=all(ok for _, ok in cks))
