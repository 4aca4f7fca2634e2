"""Pagilla & Tomizuka 2001 (PT01-exp, SPEC.md section 4) reproduced: adaptive output feedback
with the PT01 velocity observer on the 2-link direct-drive arm, sampled at 4 ms with 16-bit
encoders, against the paper's reported figures.

What is run (all from the scenarios that ship with the package, ``pt01`` and ``pt01_passivity``):

* the PT01 controller and observer from both initial estimates ``(1.5, 0.01, 0.3)`` and
  ``(6.0, 0.5, 0.6)`` of ``p = (3.5, 0.3, 0.45)`` (the paper's figures 3-6);
* the passivity-based controller with the exact parameters on one-step finite differences at
  4 ms and at 2 ms (the paper's figures 7-12);
* the observer's transient from a large initial observer error (``x2^(0) = 5 rad/s``) against its
  stated bound, and the bounded error ``e_A`` against the plain error ``e`` from a large initial
  position error (2 rad on each joint): what the bound buys;
* with encoder noise of ``1e-4`` rad, the velocity-estimation RMS of the PT01 observer, the dirty
  derivative (bandwidth 150 rad/s) and the finite difference at 4 ms and 2 ms, each in the PT01
  closed loop.

The transient bound (``crates/control/src/pt01_observer.rs``): with ``x1^(0) = x1(0)`` and real
observer poles, ``|e~2(t)| <= h(t) |e~2(0)| + (L1 / L2) sup |q'' - q''_d|`` with the kernel
``h = (1 + L1 t / 2) exp(-L1 t / 2)`` (``L2 = L1^2 / 4``), ``h(0) = 1``, ``int h = L1 / L2``; sampled
by forward Euler the kernel is ``[M^k]_22``, ``M = I + T [[-L1, 1], [-L2, 0]]``, plus the encoder
error and the plant's motion within a sample. `observer_bound` evaluates it sample by sample.

Examples
--------
>>> from adaptarm.reproduce import pagilla2001
>>> res = pagilla2001.run_all(noise=False)
>>> all(ok for _, ok in pagilla2001.checks(res))
True
>>> print(pagilla2001.paper_table(res).splitlines()[0])  # doctest: +ELLIPSIS
| quantity | paper (PT01 section 5.2) | ...
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import plots as _plots
from .. import report, scenarios
from .._core import Run, Scenario, simulate_batch
from . import Outcome, plant_lines, plant_scenario

__all__ = [
    "INITIAL_ESTIMATES",
    "NOISE_STD",
    "TITLE",
    "TRUE_PARAMETERS",
    "VERDICT",
    "Results",
    "build_scenarios",
    "checks",
    "estimation_peak",
    "estimation_rms",
    "figures",
    "noise_table",
    "observer_bound",
    "paper_table",
    "position_feedback_peak",
    "position_peak",
    "reproduce",
    "run_all",
    "transient_text",
]

TITLE = "Pagilla & Tomizuka 2001 (PT01-exp): adaptive output feedback with a velocity observer, 2-link direct-drive arm, T = 4 ms"
"""What is reproduced (the report's title)."""

VERDICT = ("the targets hold", "SOME CHECKS FAIL")
"""The last line printed: every check holds, or one does not."""

TRUE_PARAMETERS = (3.5, 0.3, 0.45)
"""The project's true ``(p1, p2, p3)`` of the PT01 arm (SPEC.md section 4)."""

INITIAL_ESTIMATES = {"A": (1.5, 0.01, 0.3), "B": (6.0, 0.5, 0.6)}
"""The paper's two initial estimates of ``(p1, p2, p3)``."""

NOISE_STD = 1e-4
"""Encoder noise (rad, standard deviation) of the noise comparison."""

KICK = (5.0, 5.0)
"""The large initial observer error: ``x2^(0)`` (rad/s) with the arm at rest."""

OFFSET = 2.0
"""The large initial position error (rad on each joint) of the bounded-error comparison."""

DIRTY_BANDWIDTH = 150.0
"""Bandwidth (rad/s) of the dirty derivative in the noise comparison (equal to ``L1``)."""

_Dir = str | os.PathLike[str]


@dataclass
class Results:
    """The runs of the reproduction, by name.

    Attributes
    ----------
    runs : dict of str to Run
        ``"pt01_A"``, ``"pt01_B"`` (the two initial estimates), ``"passivity_4ms"``,
        ``"passivity_2ms"``, ``"kick"`` (``x2^(0) = 5 rad/s``), ``"offset_bounded"`` and
        ``"offset_plain"`` (2 rad initial position error with ``e_A`` and with ``e``), and for the
        noise comparison ``"noise_<observer>_<ms>ms"`` and ``"clean_<observer>_<ms>ms"``.
    scenarios : dict of str to Scenario
        The scenario of each run.
    """

    runs: dict[str, Run] = field(default_factory=dict)
    scenarios: dict[str, Scenario] = field(default_factory=dict)


def _observer(kind: str) -> dict[str, Any]:
    if kind == "pt01":
        return {"kind": "pt01", "l1": 150.0, "l2": 5625.0}
    if kind == "dirty_derivative":
        return {"kind": "dirty_derivative", "bandwidth": DIRTY_BANDWIDTH}
    return {"kind": "finite_difference"}


def _desired_start() -> np.ndarray:
    """``q_d(0)`` of the circle (inverse kinematics of the start point (0.75, 0.2) m, elbow down)."""
    l1 = l2 = 0.5
    x, y = 0.75, 0.2
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q2 = math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2)
    return np.array([q1, q2])


def build_scenarios(*, noise: bool = True, plant: str = "adaptarm") -> dict[str, Scenario]:
    """The scenarios of the reproduction (see `Results.runs` for the names).

    Parameters
    ----------
    noise : bool, optional
        Include the noise comparison (12 more runs).
    plant : {"adaptarm", "mujoco"}, optional
        What integrates the arm (`adaptarm.reproduce.plant_scenario`; PT01's cases are sampled
        already, so nothing else changes).

    Returns
    -------
    dict of str to Scenario
    """
    pt01, _ = plant_scenario(scenarios.load("pt01"), plant)
    pbc, _ = plant_scenario(scenarios.load("pt01_passivity"), plant)
    out: dict[str, Scenario] = {}
    for label, theta in INITIAL_ESTIMATES.items():
        out[f"pt01_{label}"] = pt01.with_values({"initial.theta_hat": list(theta)})
    out["passivity_4ms"] = pbc
    out["passivity_2ms"] = pbc.with_values({"sampling.period": 0.002, "sampling.substeps": 2})
    out["kick"] = pt01.with_values({"observer.initial_velocity": list(KICK)})
    q0 = (_desired_start() + OFFSET).tolist()
    out["offset_bounded"] = pt01.with_values({"initial.q": q0})
    out["offset_plain"] = pt01.with_values({"initial.q": q0, "controller.bounded_error": False})
    if noise:
        for ms, substeps in ((4, 4), (2, 2)):
            for kind in ("pt01", "dirty_derivative", "finite_difference"):
                base = {"observer": _observer(kind), "sampling.period": ms * 1e-3, "sampling.substeps": substeps, "output.metrics_after": 0.5, "seed": 3}
                out[f"clean_{kind}_{ms}ms"] = pt01.with_values(base)
                out[f"noise_{kind}_{ms}ms"] = pt01.with_values({**base, "sensor.noise_std": NOISE_STD})
    return out


def run_all(*, noise: bool = True, progress: Callable[[int, int], object] | None = None, plant: str = "adaptarm") -> Results:
    """Runs every scenario of the reproduction over all cores.

    Parameters
    ----------
    noise : bool, optional
        Include the noise comparison.
    progress : callable, optional
        ``progress(done, total)``, as for `adaptarm.simulate_batch`.
    plant : {"adaptarm", "mujoco"}, optional
        What integrates the arm.

    Returns
    -------
    Results
    """
    scen = build_scenarios(noise=noise, plant=plant)
    runs = simulate_batch(list(scen.values()), progress=progress)
    return Results(runs=dict(zip(scen, runs, strict=True)), scenarios=scen)


# ---------------------------------------------------------------------------------------------
# numbers


def _peak(x: np.ndarray, t: np.ndarray, after: float = -1.0) -> np.ndarray:
    sel = t > after
    return np.max(np.abs(x[sel]), axis=0) if np.any(sel) else np.full(x.shape[1], np.nan)


def position_peak(run: Run, after: float = -1.0) -> np.ndarray:
    """Peak ``|q - q_d|`` per joint over ``t > after``."""
    return _peak(run.q - run.q_ref, run.t, after)


def estimation_peak(run: Run, after: float = -1.0) -> np.ndarray:
    """Peak ``|qd_hat - qd|`` per joint over ``t > after``."""
    return _peak(run.qd_hat - run.qd, run.t, after)


def estimation_rms(run: Run, after: float = 0.5) -> np.ndarray:
    """RMS of ``qd_hat - qd`` per joint over ``t >= after`` (the run's metric)."""
    m = run.metrics
    if m is not None and abs(m["options"]["after"] - after) < 1e-12:
        return np.asarray(m["velocity_estimation_rms_after"])
    sel = run.t >= after
    return np.sqrt(np.mean((run.qd_hat - run.qd)[sel] ** 2, axis=0))


def observer_bound(run: Run, *, l1: float = 150.0, l2: float = 5625.0) -> dict[str, np.ndarray]:
    """The sampled PT01 observer's transient bound along a run, per sample and joint.

    With ``u_j = q''_d[j] - (q'[j+1] - q'[j]) / T`` (the mean acceleration error of sample ``j``),
    ``d_j = y[j] - q[j]`` (the encoder error) and ``r_j = q[j+1] - q[j] - T q'[j]``,
    ``M = I + T [[-L1, 1], [-L2, 0]]``::

        e~[k] = M^k e~[0] + sum_{j<k} M^(k-1-j) (T L1 d_j - r_j, T (u_j + L2 d_j))
        |e~2[k]| <= |[M^k e~[0]]_2| + sum_{j<k} T |[.]_22| |u_j| + T |L1 [.]_21 + L2 [.]_22| |d_j| + |[.]_21| |r_j|

    Parameters
    ----------
    run : Run
        A sampled run with the PT01 observer, logged at every sample.
    l1, l2 : float, optional
        The observer gains.

    Returns
    -------
    dict
        ``"error"`` (``|qd_hat - qd|``), ``"bound"`` (the pointwise bound), ``"free"`` (the free
        response ``|[M^k e~[0]]_2|``), ``"apriori"`` (``h_k |e~2(0)| + (L1/L2) max|u| +
        c_d max|d| + c_r max|r|``), ``"u_max"`` (per joint), ``"identity"`` (the largest
        difference between the signed sum and the run: zero up to rounding), each (rows, n) or (n,).
    """
    t = run.t
    period = float(t[1] - t[0])
    q, qd, y, qddr = run.q, run.qd, run.q_meas, run.qdd_ref
    rows, n = q.shape
    m = np.array([[1.0 - l1 * period, period], [-l2 * period, 1.0]])
    pw = np.empty((rows, 2, 2))
    pw[0] = np.eye(2)
    for k in range(1, rows):
        pw[k] = m @ pw[k - 1]
    h21, h22 = pw[:, 1, 0], pw[:, 1, 1]
    kd = period * (l1 * h21 + l2 * h22)
    u = qddr[:-1] - np.diff(qd, axis=0) / period
    d = y - q
    r = np.diff(q, axis=0) - period * qd[:-1]
    xo = run.observer_state
    if xo is None:
        raise ValueError("observer_bound needs a run with an observer (observer_state)")
    e1_0 = xo[0, :n] - q[0]
    e2_0 = run.qd_hat[0] - qd[0]
    err = run.qd_hat - qd
    bound = np.zeros((rows, n))
    free = np.zeros((rows, n))
    identity = 0.0

    def conv(kern: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``out[k] = sum_{j<k} kern[k-1-j] x[j]`` (the sums over earlier samples)."""
        return np.concatenate(([0.0], np.convolve(kern[: rows - 1], x)[: rows - 1]))

    for i in range(n):
        f = h21 * e1_0[i] + h22 * e2_0[i]
        free[:, i] = np.abs(f)
        abs_sum = conv(period * np.abs(h22), np.abs(u[:, i])) + conv(np.abs(kd), np.abs(d[:-1, i])) + conv(np.abs(h21), np.abs(r[:, i]))
        signed = f + conv(period * h22, u[:, i]) + conv(kd, d[:-1, i]) - conv(h21, r[:, i])
        identity = max(identity, float(np.max(np.abs(signed - err[:, i]))))
        bound[:, i] = np.abs(f) + abs_sum
    c_d, c_r = float(np.sum(np.abs(kd))), float(np.sum(np.abs(h21)))
    u_max, d_max, r_max = np.max(np.abs(u), axis=0), np.max(np.abs(d), axis=0), np.max(np.abs(r), axis=0)
    apriori = np.abs(h22)[:, None] * np.abs(e2_0) + (l1 / l2) * u_max + c_d * d_max + c_r * r_max + np.abs(h21)[:, None] * np.abs(e1_0)
    return {"error": np.abs(err), "bound": bound, "free": free, "apriori": apriori, "u_max": u_max, "identity": np.array(identity)}


def _gains(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, float]:
    return np.asarray(scenario.get("controller.kv"), float), np.asarray(scenario.get("controller.kp"), float), float(scenario.get("controller.a"))


def position_feedback_peak(run: Run, scenario: Scenario) -> np.ndarray:
    """Peak of the position-error part of PT01's torque, ``(K_p + a K_v) |e_A|`` (or ``|e|`` when
    the scenario sets ``controller.bounded_error = false``), per joint."""
    kv, kp, a = _gains(scenario)
    e = run.q_meas - run.q_ref
    ea = e if scenario.get("controller.bounded_error") is False else e / (1.0 + np.abs(e))
    return np.max(np.abs((kp + a * kv) * ea), axis=0)


def _fmt(x: Any, digits: int = 4) -> str:
    if isinstance(x, (list, tuple, np.ndarray)):
        return "(" + ", ".join(_fmt(v, digits) for v in x) + ")"
    return f"{float(x):.{digits}g}"


def checks(res: Results) -> list[tuple[str, bool]]:
    """The targets of issue 4 on the PT01 case, each with whether it holds.

    Parameters
    ----------
    res : Results

    Returns
    -------
    list of (str, bool)
    """
    out: list[tuple[str, bool]] = []
    true = np.asarray(TRUE_PARAMETERS)
    for label, theta in INITIAL_ESTIMATES.items():
        run = res.runs[f"pt01_{label}"]
        e = position_peak(run, 2.0)
        out.append((f"theta^(0) = {theta}: peak |e| after the first cycle {_fmt(e)} rad <= (0.01, 0.015)", bool(e[0] <= 0.01 and e[1] <= 0.015)))
        v = estimation_peak(run, 0.5)
        out.append((f"theta^(0) = {theta}: peak |qd_hat - qd| after 0.5 s {_fmt(v)} rad/s <= 0.2", bool(np.all(v <= 0.2))))
        last = run.theta_hat[-1]
        rel = np.abs(last - true) / true
        out.append((f"theta^(0) = {theta}: final p^ = {_fmt(last)}, {_fmt(100 * rel, 2)} % off the true {TRUE_PARAMETERS} (<= 5 %)", bool(np.all(rel <= 0.05))))
    e4, e2 = position_peak(res.runs["passivity_4ms"]), position_peak(res.runs["passivity_2ms"])
    out.append((f"passivity-based on finite differences: peak |e| {_fmt(e2)} rad at 2 ms < {_fmt(e4)} rad at 4 ms", bool(np.all(e2 < e4))))
    kick = observer_bound(res.runs["kick"])
    held = bool(np.all(kick["error"] <= kick["bound"] * (1 + 1e-9) + 1e-12))
    out.append((f"x2^(0) = {KICK} rad/s: |qd_hat - qd| within the observer's stated bound at every sample (identity to {float(kick['identity']):.1e})", held))
    late = estimation_peak(res.runs["kick"], 0.5)
    out.append((f"x2^(0) = {KICK} rad/s: peak |qd_hat - qd| after 0.5 s {_fmt(late)} rad/s <= 0.2", bool(np.all(late <= 0.2))))
    vb, vp = estimation_peak(res.runs["offset_bounded"]), estimation_peak(res.runs["offset_plain"])
    out.append((f"e(0) = {OFFSET} rad: peak |qd_hat - qd| {_fmt(vb)} rad/s with e_A below half of {_fmt(vp)} with e (joint 2)", bool(vb[1] < 0.5 * vp[1])))
    return out


def paper_table(res: Results) -> str:
    """The measured numbers beside the paper's reported figures (a Markdown table).

    Parameters
    ----------
    res : Results

    Returns
    -------
    str
    """
    a, b = res.runs["pt01_A"], res.runs["pt01_B"]
    p4, p2 = res.runs["passivity_4ms"], res.runs["passivity_2ms"]
    rows = [
        ("quantity", "paper (PT01 section 5.2)", "target (issue 4)", f"PT01, p^(0) = {INITIAL_ESTIMATES['A']}", f"PT01, p^(0) = {INITIAL_ESTIMATES['B']}"),
        ("---", "---", "---", "---", "---"),
    ]

    def pair(f: Callable[[Run], np.ndarray], i: int) -> tuple[str, str]:
        return _fmt(f(a)[i]), _fmt(f(b)[i])

    rows.append(("peak abs. position error, joint 1, t > 2 s (rad)", "about 0.01", "<= 0.01", *pair(lambda r: position_peak(r, 2.0), 0)))
    rows.append(("peak abs. position error, joint 2, t > 2 s (rad)", "about 0.015", "<= 0.015", *pair(lambda r: position_peak(r, 2.0), 1)))
    rows.append(("peak abs. position error, joint 1, whole run (rad)", "about 0.01", "-", *pair(position_peak, 0)))
    rows.append(("peak abs. position error, joint 2, whole run (rad)", "about 0.015", "-", *pair(position_peak, 1)))
    rows.append(("peak velocity-estimation error, joint 1, t > 0.5 s (rad/s)", "within 0.2", "<= 0.2", *pair(lambda r: estimation_peak(r, 0.5), 0)))
    rows.append(("peak velocity-estimation error, joint 2, t > 0.5 s (rad/s)", "within 0.2", "<= 0.2", *pair(lambda r: estimation_peak(r, 0.5), 1)))
    for j, name in enumerate(("p1", "p2", "p3")):
        rows.append((f"final {name}^ (true {TRUE_PARAMETERS[j]})", "close to the true value", "within 5 %", _fmt(a.theta_hat[-1, j]), _fmt(b.theta_hat[-1, j])))
    rows.append(("peak torque, joint 1 / joint 2 (N m)", "-", "-", _fmt(np.max(np.abs(a.tau), axis=0)), _fmt(np.max(np.abs(b.tau), axis=0))))
    lines = ["| " + " | ".join(r) + " |" for r in rows]
    lines += ["", "| passivity-based (exact parameters, finite differences) | paper | T = 4 ms | T = 2 ms |", "| --- | --- | --- | --- |"]
    for i in range(2):
        lines.append(f"| peak abs. position error, joint {i + 1} (rad) | similar to PT01 at 4 ms, smaller at 2 ms | {_fmt(position_peak(p4)[i])} | {_fmt(position_peak(p2)[i])} |")
    for i in range(2):
        lines.append(f"| RMS finite-difference velocity error, joint {i + 1}, t >= 2 s (rad/s) | - | {_fmt(estimation_rms(p4, 2.0)[i])} | {_fmt(estimation_rms(p2, 2.0)[i])} |")
    return "\n".join(lines)


def transient_text(res: Results) -> str:
    """The observer's transient against its bound, and the bounded error against the plain one.

    Parameters
    ----------
    res : Results

    Returns
    -------
    str
    """
    l1, l2, period = float(res.scenarios["kick"].get("observer.l1")), float(res.scenarios["kick"].get("observer.l2")), float(res.scenarios["kick"].get("sampling.period"))
    kick = observer_bound(res.runs["kick"], l1=l1, l2=l2)
    t = res.runs["kick"].t
    k01 = int(round(0.1 / period))
    lines = [
        "Stated bound (sampled PT01 observer, L1 = 150, L2 = 5625, T = 4 ms; crates/control/src/pt01_observer.rs):",
        "  |e~2[k]| <= |[M^k e~(0)]_2| + sum_j T [M^(k-1-j)]_22 |u_j| + (encoder and intra-sample terms),",
        f"  kernel sum T sum_k [M^k]_22 = L1 / L2 = {l1 / l2:.5f} s; free response at 0.1 s: {kick['free'][k01].max() / KICK[0] * 100:.2f} % of e~2(0)",
        "",
        f"x2^(0) = {KICK} rad/s (arm at rest, so e~2(0) = x2^(0)):",
    ]
    for i in range(2):
        above = np.nonzero(kick["error"][:, i] > 0.2)[0]
        last_out = t[above[-1]] if above.size else 0.0
        lines.append(
            f"  joint {i + 1}: peak |e~2| {kick['error'][:, i].max():.4g} rad/s, bound at t = 0 {kick['bound'][0, i]:.4g}; "
            f"|e~2| <= bound at every sample: {bool(np.all(kick['error'][:, i] <= kick['bound'][:, i] * (1 + 1e-9) + 1e-12))}; "
            f"last above 0.2 rad/s at t = {last_out:.3f} s; max |q'' - q''_d| = {kick['u_max'][i]:.4g} rad/s^2"
        )
    lines += ["", f"initial position error e(0) = {OFFSET} rad on each joint, e_A (PT01) against e (ablation):"]
    b, p = res.runs["offset_bounded"], res.runs["offset_plain"]
    ob, op = observer_bound(b), observer_bound(p)
    fb, fp = position_feedback_peak(b, res.scenarios["offset_bounded"]), position_feedback_peak(p, res.scenarios["offset_plain"])
    kv, kp, a_ = _gains(res.scenarios["offset_bounded"])
    cap = kp + a_ * kv
    lines += [
        "| quantity | e_A (PT01) | e (plain) |",
        "| --- | --- | --- |",
        f"| peak (K_p + a K_v) abs(e_A or e) (N m); cap K_p + a K_v = {_fmt(cap)} | {_fmt(fb)} | {_fmt(fp)} |",
        f"| max abs(q'' - q''_d) (rad/s^2) | {_fmt(ob['u_max'])} | {_fmt(op['u_max'])} |",
        f"| peak velocity-estimation error (rad/s) | {_fmt(estimation_peak(b))} | {_fmt(estimation_peak(p))} |",
        f"| a-priori bound (L1/L2) max abs(u) + ... (rad/s) | {_fmt(ob['apriori'][-1])} | {_fmt(op['apriori'][-1])} |",
        f"| peak torque (N m) | {_fmt(np.max(np.abs(b.tau), axis=0))} | {_fmt(np.max(np.abs(p.tau), axis=0))} |",
        f"| peak abs(e) after 3 s (rad) | {_fmt(position_peak(b, 3.0))} | {_fmt(position_peak(p, 3.0))} |",
        f"| within the observer bound at every sample | {bool(np.all(ob['error'] <= ob['bound'] * (1 + 1e-9) + 1e-12))} | {bool(np.all(op['error'] <= op['bound'] * (1 + 1e-9) + 1e-12))} |",
    ]
    return "\n".join(lines)


_OBS_LABEL = {"pt01": "PT01 observer (L1 = 150, L2 = 5625)", "dirty_derivative": f"dirty derivative ({DIRTY_BANDWIDTH:g} rad/s)", "finite_difference": "finite difference"}


def noise_table(res: Results) -> str:
    """Velocity-estimation RMS (t >= 0.5 s) of each observer with encoder noise, at 4 ms and 2 ms.

    Parameters
    ----------
    res : Results
        From ``run_all(noise=True)``.

    Returns
    -------
    str
    """
    lines = [
        f"Encoder noise sigma = {NOISE_STD:g} rad (seeded) on top of 2 pi / 2^16 quantisation; each observer drives the PT01 controller; RMS of qd_hat - qd over t >= 0.5 s (rad/s).",
        "",
        "| observer | T | RMS joint 1 | RMS joint 2 | without noise (1, 2) | noise part in quadrature (1, 2) | sqrt(2) sigma / T |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for ms in (4, 2):
        for kind in ("pt01", "dirty_derivative", "finite_difference"):
            noisy, clean = estimation_rms(res.runs[f"noise_{kind}_{ms}ms"]), estimation_rms(res.runs[f"clean_{kind}_{ms}ms"])
            part = np.sqrt(np.maximum(noisy**2 - clean**2, 0.0))
            fd = f"{math.sqrt(2) * NOISE_STD / (ms * 1e-3):.4g}" if kind == "finite_difference" else "-"
            lines.append(f"| {_OBS_LABEL[kind]} | {ms} ms | {noisy[0]:.4g} | {noisy[1]:.4g} | {_fmt(clean)} | {_fmt(part)} | {fd} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# figures


def _overlay(runs: Mapping[str, Run], value: Callable[[Run], np.ndarray], title: str, ylabel: str, path: Path, *, band: tuple[float, ...] | None = None, after: float | None = None) -> Path:
    fig, axes = _plots.joint_axes(2, title, width=8.5, height=1.9, top=1.2, title_size=10)
    for i, ax in enumerate(axes):
        for label, run in runs.items():
            ax.plot(run.t, value(run)[:, i], lw=0.9, label=label)
        if band is not None:
            for s in (1, -1):
                ax.axhline(s * band[i], color="k", ls="--", lw=0.8, label="target" if s == 1 else None)
        if after is not None:
            ax.axvline(after, color="0.5", ls=":", lw=0.8)
        ax.set_ylabel(f"joint {i + 1}\n{ylabel}", fontsize=8)
        ax.axhline(0.0, color="0.6", lw=0.5)
    axes[0].legend(fontsize=7, loc="upper right")
    return _plots.save_figure(fig, path)


def figures(res: Results, out: _Dir) -> list[Path]:
    """The reproduction's figures as PNG files in ``out``.

    ``fig2_desired_motion.png`` (the circle and the joints' desired motion),
    ``fig3_position_errors.png``, ``fig4_velocity_estimation_errors.png``, ``fig5_torques.png``,
    ``fig6_parameter_estimates.png`` (both initial estimates), ``fig7_12_passivity_based.png``
    (position errors, finite-difference velocity errors and torques at 4 ms and 2 ms),
    ``observer_transient.png`` (``x2^(0) = 5 rad/s`` against the bound), ``bounded_error.png``
    (``e_A`` against ``e`` from a 2 rad initial error) and, with the noise runs,
    ``noise_velocity_estimation.png``.

    Parameters
    ----------
    res : Results
    out : str or os.PathLike

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    a, b = res.runs["pt01_A"], res.runs["pt01_B"]
    pair = {f"p^(0) = {INITIAL_ESTIMATES['A']}": a, f"p^(0) = {INITIAL_ESTIMATES['B']}": b}

    # fig. 2: the desired motion
    fig = _plots.new_figure((10.0, 6.0))
    ax = fig.add_subplot(1, 3, 1)
    l1 = l2 = 0.5
    qd = a.q_ref
    x = l1 * np.cos(qd[:, 0]) + l2 * np.cos(qd[:, 0] + qd[:, 1])
    y = l1 * np.sin(qd[:, 0]) + l2 * np.sin(qd[:, 0] + qd[:, 1])
    ax.plot(x, y, lw=1.0)
    q0 = a.q_ref[0]
    elbow = (l1 * math.cos(q0[0]), l1 * math.sin(q0[0]))
    ax.plot([0, elbow[0], x[0]], [0, elbow[1], y[0]], "k-o", lw=1.5, ms=3, label="arm at t = 0")
    ax.set_aspect("equal")
    ax.set_title("end point (m)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    for j, (arr, lab) in enumerate(((a.q_ref, "q_d (rad)"), (a.qd_ref, "q_d' (rad/s)"), (a.qdd_ref, "q_d'' (rad/s^2)"))):
        axj = fig.add_subplot(3, 3, 3 * j + 2)
        axj.plot(a.t, arr[:, 0], lw=0.9)
        axj.set_ylabel(lab, fontsize=8)
        axj.grid(alpha=0.3)
        axj.set_title("joint 1" if j == 0 else "", fontsize=9)
        axk = fig.add_subplot(3, 3, 3 * j + 3)
        axk.plot(a.t, arr[:, 1], lw=0.9, color="C1")
        axk.grid(alpha=0.3)
        axk.set_title("joint 2" if j == 0 else "", fontsize=9)
    fig.suptitle("Fig. 2: desired motion, 14 circles (centre (0.6, 0.2) m, radius 0.15 m) in 16 s, by inverse kinematics (elbow down)", fontsize=9)
    files.append(_plots.save_figure(fig, d / "fig2_desired_motion.png"))

    files.append(_overlay(pair, lambda r: r.q - r.q_ref, "Fig. 3: position errors e = q - q_d (PT01, T = 4 ms, 16-bit encoders)", "e (rad)", d / "fig3_position_errors.png", band=(0.01, 0.015), after=2.0))
    files.append(_overlay(pair, lambda r: r.qd_hat - r.qd, "Fig. 4: velocity-estimation errors qd_hat - qd (PT01 observer)", "(rad/s)", d / "fig4_velocity_estimation_errors.png", band=(0.2, 0.2), after=0.5))
    files.append(_overlay(pair, lambda r: r.tau, "Fig. 5: torques", "tau (N m)", d / "fig5_torques.png"))

    fig = _plots.new_figure((8.5, 6.5))
    axes = fig.subplots(3, 1, sharex=True)
    for j, ax in enumerate(axes):
        for label, run in pair.items():
            ax.plot(run.t, run.theta_hat[:, j], lw=1.1, label=label)
        ax.axhline(TRUE_PARAMETERS[j], color="k", ls="--", lw=0.8, label="true")
        ax.axhspan(0.95 * TRUE_PARAMETERS[j], 1.05 * TRUE_PARAMETERS[j], color="0.85", alpha=0.6, label="within 5 %")
        ax.set_ylabel(f"p{j + 1}^", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title("Fig. 6: parameter estimates (gradient law, Gamma = diag(2, 0.2, 0.5))", fontsize=10)
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t (s)")
    files.append(_plots.save_figure(fig, d / "fig6_parameter_estimates.png"))

    pbc = {"T = 4 ms": res.runs["passivity_4ms"], "T = 2 ms": res.runs["passivity_2ms"]}
    fig = _plots.new_figure((11.0, 7.5))
    axes = fig.subplots(3, 2, sharex=True, squeeze=False)
    for i in range(2):
        for label, run in pbc.items():
            axes[0, i].plot(run.t, (run.q - run.q_ref)[:, i], lw=0.8, label=label)
            axes[1, i].plot(run.t, (run.qd_hat - run.qd)[:, i], lw=0.5, alpha=0.7, label=label)
            axes[2, i].plot(run.t, run.tau[:, i], lw=0.6, label=label)
        axes[0, i].set_title(f"joint {i + 1}", fontsize=9)
        axes[0, i].set_ylabel("e (rad)", fontsize=8)
        axes[1, i].set_ylabel("FD velocity error (rad/s)", fontsize=8)
        axes[2, i].set_ylabel("tau (N m)", fontsize=8)
        axes[2, i].set_xlabel("t (s)")
        for ax in axes[:, i]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Figs. 7-12: passivity-based controller, exact parameters, one-step finite differences (Lambda = 20, K_D = diag(30, 5))", fontsize=9)
    files.append(_plots.save_figure(fig, d / "fig7_12_passivity_based.png"))

    kick = observer_bound(res.runs["kick"])
    t = res.runs["kick"].t
    sel = t <= 1.0
    fig, axes = _plots.joint_axes(2, width=8.5, height=1.9, top=1.2, title_size=10, title=f"Observer transient from x2^(0) = {KICK} rad/s: |qd_hat - qd| and its stated bound")
    for i, ax in enumerate(axes):
        ax.semilogy(t[sel], np.maximum(kick["error"][sel, i], 1e-6), lw=1.0, label="|e~2| (run)")
        ax.semilogy(t[sel], kick["bound"][sel, i], "k--", lw=0.9, label="bound (pointwise)")
        ax.semilogy(t[sel], np.maximum(kick["free"][sel, i], 1e-6), ":", color="C2", lw=1.0, label="free response h_k e~2(0)")
        ax.axhline(0.2, color="C3", lw=0.7, label="0.2 rad/s")
        ax.set_ylim(1e-4, 20.0)
        ax.set_ylabel(f"joint {i + 1}\n(rad/s)", fontsize=8)
    axes[0].legend(fontsize=7, loc="upper right")
    files.append(_plots.save_figure(fig, d / "observer_transient.png"))

    off = {"e_A (PT01)": res.runs["offset_bounded"], "e (plain, ablation)": res.runs["offset_plain"]}
    fig = _plots.new_figure((11.0, 7.5))
    axes = fig.subplots(3, 2, sharex=True, squeeze=False)
    for i in range(2):
        for label, run in off.items():
            sel = run.t <= 2.0
            axes[0, i].plot(run.t[sel], (run.q - run.q_ref)[sel, i], lw=1.0, label=label)
            axes[1, i].plot(run.t[sel], (run.qd_hat - run.qd)[sel, i], lw=1.0, label=label)
            axes[2, i].plot(run.t[sel], run.tau[sel, i], lw=1.0, label=label)
        axes[0, i].set_title(f"joint {i + 1}", fontsize=9)
        axes[0, i].set_ylabel("e (rad)", fontsize=8)
        axes[1, i].set_ylabel("qd_hat - qd (rad/s)", fontsize=8)
        axes[2, i].set_ylabel("tau (N m)", fontsize=8)
        axes[2, i].set_xlabel("t (s)")
        for ax in axes[:, i]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"What the bounded error buys: initial position error {OFFSET} rad on each joint, first 2 s", fontsize=9)
    files.append(_plots.save_figure(fig, d / "bounded_error.png"))

    if "noise_pt01_4ms" in res.runs:
        fig = _plots.new_figure((10.0, 4.0))
        axes = fig.subplots(1, 2, sharey=True)
        kinds = ("pt01", "dirty_derivative", "finite_difference")
        for i, ax in enumerate(axes):
            for k, ms in enumerate((4, 2)):
                vals = [estimation_rms(res.runs[f"noise_{kind}_{ms}ms"])[i] for kind in kinds]
                ax.bar(np.arange(3) + 0.38 * k, vals, width=0.36, label=f"T = {ms} ms")
            ax.set_xticks(np.arange(3) + 0.19, ["PT01", "dirty deriv.", "finite diff."], fontsize=8)
            ax.set_title(f"joint {i + 1}", fontsize=9)
            ax.grid(alpha=0.3, axis="y")
        axes[0].set_ylabel("RMS qd_hat - qd, t >= 0.5 s (rad/s)", fontsize=8)
        axes[0].legend(fontsize=8)
        fig.suptitle(f"Velocity estimation with encoder noise {NOISE_STD:g} rad", fontsize=9)
        files.append(_plots.save_figure(fig, d / "noise_velocity_estimation.png"))
    return files


def reproduce(out: _Dir, *, plots: bool = True, progress: Any = None, plant: str = "adaptarm") -> Outcome:
    """Runs the whole reproduction and writes its report, tables, runs and figures to ``out``.

    Parameters
    ----------
    out : str or os.PathLike
        Output directory (created).
    plots : bool, optional
        Write the PNG figures (needs matplotlib).
    progress : adaptarm._progress.Progress, optional
        Shows ``done/total`` of the batch.
    plant : {"adaptarm", "mujoco"}, optional
        What integrates the arm (`adaptarm.reproduce.plant_scenario`).

    Returns
    -------
    Outcome
        The report text, the files written, and whether every check holds.
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    res = run_all(noise=True, progress=None if progress is None else progress.batch, plant=plant)
    written: list[Path] = []
    for name in ("pt01_A", "pt01_B", "passivity_4ms", "passivity_2ms"):
        path = d / f"{name}.npz"
        res.runs[name].save(path)
        written.append(path)
    for name in ("pt01", "pt01_passivity"):
        if plant == "adaptarm":
            written.append(scenarios.write(name, d / f"{name}.toml"))
        else:
            written += report.write_texts(d, {f"{name}.toml": plant_scenario(scenarios.load(name), plant)[0].to_toml()})
    cks = checks(res)
    parts = [
        f"# {TITLE}",
        "",
        "Scenarios: pt01 (PT01 controller + observer, gradient law) and pt01_passivity (PT01 eq. 29), as shipped with the package.",
        "",
        *plant_lines(res.scenarios["pt01_A"], []),
        "## Beside the paper's figures",
        "",
        paper_table(res),
        "",
        "## Observer transient and the bounded error",
        "",
        transient_text(res),
        "",
        "## Encoder noise",
        "",
        noise_table(res),
        "",
        "## Checks (issue 4 targets)",
        "",
    ]
    parts += report.check_lines(cks)
    text = "\n".join(parts)
    written += report.write_texts(d, {"report.md": text, "paper_table.md": paper_table(res), "noise_table.md": noise_table(res), "transient.md": transient_text(res)})
    if plots:
        written += figures(res, d)
    return Outcome(text=text, written=written, ok=all(ok for _, ok in cks))
