"""Kelly, Carelli & Ortega 1989, section 4.4 (KCO89-sim, SPEC.md section 2) reproduced: the KCO89
adaptive law with the gradient update on the Slotine-Li 2-link arm, 2 s, RK4 at 1 kHz, from the
scenario that ships with the package (``kco89``).

It writes the paper's figures 5-9 (desired trajectory, position errors, velocity errors, torques,
parameter estimates) and the certificate's quantities as PNG, a metrics table, the passivity and
Lyapunov certificate and a report, and checks what the figures show.

Examples
--------
>>> import adaptarm
>>> from adaptarm.reproduce import kelly1989
>>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
>>> all(ok for _, ok in kelly1989.checks(run))
True
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import plots as _plots
from .. import report, scenarios
from .._core import Run, SimulationError, simulate
from . import Outcome, plant_lines, plant_scenario

__all__ = ["TITLE", "VERDICT", "checks", "figures", "reproduce"]

TITLE = "Kelly, Carelli & Ortega 1989, section 4.4 (KCO89-sim): KCO89 law + gradient adaptation, 2-link arm"
"""What is reproduced (the report's title)."""

VERDICT = ("the paper's facts and the certificate hold", "SOME CHECKS FAIL")
"""The last line printed: every check holds, or one does not."""

FIGURES = [
    "fig5_desired_trajectory.png",
    "fig6_position_errors.png",
    "fig7_velocity_errors.png",
    "fig8_torques.png",
    "fig9_parameter_estimates.png",
]
"""The paper's figures, as written (then ``certificate.png``)."""


def checks(run: Run) -> list[tuple[str, bool]]:
    """What the paper's figures 5-9 show, checked on a run of the KCO89 case.

    Errors converge to zero within the 2 s, the torques stay within a few N m, ``theta1^``
    approaches 0.15 (the others need not converge).

    Parameters
    ----------
    run : Run

    Returns
    -------
    list of (str, bool)
    """
    e = np.abs(run.q - run.q_ref)
    ed = np.abs(run.qd - run.qd_ref)
    late = run.t >= run.t[-1] - 0.25
    tau = float(np.abs(run.tau).max())
    th1 = float(run.theta_hat[-1, 0])
    return [
        (f"position errors converge: max |e| over the last 0.25 s = {e[late].max():.2e} rad (< 1e-3)", bool(e[late].max() < 1e-3)),
        (f"velocity errors converge: max |e'| over the last 0.25 s = {ed[late].max():.2e} rad/s (< 1e-2)", bool(ed[late].max() < 1e-2)),
        (f"torques within a few N m: max |tau| = {tau:.2f} N m (< 10)", tau < 10.0),
        (f"theta1^ approaches 0.15: theta1^({run.t[-1]:g} s) = {th1:.4f} (within 0.005)", abs(th1 - 0.15) < 5e-3),
    ]


def figures(run: Run, out: str | os.PathLike[str]) -> list[Path]:
    """Figures 5-9 of the paper from a run of the KCO89 case, and the certificate's quantities.

    Fig. 5 desired trajectory, fig. 6 position errors, fig. 7 velocity errors, fig. 8 torques,
    fig. 9 parameter estimates (with the relative parameter error over time). Errors are plotted
    as ``e = q - q_d`` (the paper plots ``q~ = q_d - q``, the same curves mirrored).

    Parameters
    ----------
    run : Run
    out : str or os.PathLike

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    paths = [d / name for name in FIGURES]
    fig = _plots.new_figure((8.0, 4.0))
    ax = fig.subplots()
    for i, label in enumerate(run.joint_names):
        ax.plot(run.t, run.q_ref[:, i], lw=1.4, label=f"q_d{i + 1} ({label})")
    ax.set_title("Fig. 5: desired trajectory")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("q_d (rad)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _plots.save_figure(fig, paths[0])
    _plots.plot_joints(run, run.q - run.q_ref, "Fig. 6: position errors e = q - q_d", "e (rad)", zero_line=True, path=paths[1])
    _plots.plot_joints(run, run.qd - run.qd_ref, "Fig. 7: velocity errors e' = q' - q'_d", "e' (rad/s)", zero_line=True, path=paths[2])
    _plots.plot_joints(run, run.tau, "Fig. 8: torques", "tau (N m)", zero_line=True, path=paths[3])
    _plots.plot_parameters(run, paths[4], title="Fig. 9: parameter estimates")
    if run.certificate is not None and run.h2_supply is not None:
        _plots.plot_certificate(run, d / "certificate.png")
        paths.append(d / "certificate.png")
    return paths


def reproduce(out: str | os.PathLike[str], *, plots: bool = True, progress: Any = None, plant: str = "adaptarm") -> Outcome:
    """Runs the KCO89 case and writes its run, scenario, report, metrics, certificate and figures
    to `out`.

    Parameters
    ----------
    out : str or os.PathLike
        Output directory (created).
    plots : bool, optional
        Write the figures (needs matplotlib).
    progress : adaptarm._progress.Progress, optional
        Shows the fraction of the run done.
    plant : {"adaptarm", "mujoco"}, optional
        What integrates the arm: adaptarm's own plant (the paper's continuous-time case) or MuJoCo
        (the controller then sampled at 1 kHz with a zero-order hold; see
        `adaptarm.reproduce.plant_scenario`).

    Returns
    -------
    Outcome
    """
    d = Path(out)
    scenario, notes = plant_scenario(scenarios.load("kco89"), plant)
    try:
        run = simulate(scenario, progress=None if progress is None else progress.run)
    except SimulationError as e:
        e.run.save(d / "kelly1989_partial.npz")
        return Outcome(stopped=f"the KCO89 case stopped early: {e}")
    written = [d / "kelly1989.npz"]
    run.save(written[0])
    if plant == "adaptarm":
        written.append(scenarios.write("kco89", d / "scenario.toml"))
    else:
        written += report.write_texts(d, {"scenario.toml": scenario.to_toml()})
    cks = checks(run)
    table = report.metrics_table(run)
    cert = report.certificate_text(run)
    lines = [f"# {TITLE}", "", *plant_lines(scenario, notes), report.summary(run), "", "## Metrics", "", table, "", "## Certificate", "", cert, "", "## The paper's figures 5-9", ""]
    lines += report.check_lines(cks)
    text = "\n".join(lines)
    written += report.write_texts(
        d, {"report.md": text, "metrics.md": table, "metrics.json": json.dumps(run.metrics, indent=2), "certificate.txt": cert}
    )
    if plots:
        written += figures(run, d)
    return Outcome(text=text, written=written, ok=all(ok for _, ok in cks) and report.certificate_held(run))
