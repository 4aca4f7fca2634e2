"""Plain-text reports of runs: metrics tables (one run per joint, or several runs side by side),
the certificate, and the checks of the KCO89 paper's figures.

Examples
--------
>>> import adaptarm
>>> from adaptarm import report
>>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
>>> print(report.metrics_table(run).splitlines()[0])
| joint | RMS error (rad) | peak error (rad) | peak error after 0.5 s (rad) | settling time (s) | RMS velocity error (rad/s) | torque RMS (N m) | torque peak (N m) |
>>> all(ok for _, ok in report.kelly1989_checks(run))
True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ._core import Run

__all__ = ["certificate_text", "comparison_table", "kelly1989_checks", "metrics_table", "summary"]


def _num(x: Any, fmt: str = ".3e") -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not np.isfinite(x):
        return "-"
    return format(x, fmt)


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def metrics_table(run: Run) -> str:
    """The run's metrics, one row per joint (a Markdown table), and the parameter error.

    Parameters
    ----------
    run : Run

    Returns
    -------
    str
    """
    m = run.metrics
    if m is None:
        return "(no metrics)"
    after = m["options"]["after"]
    head = [
        "joint",
        "RMS error (rad)",
        "peak error (rad)",
        f"peak error after {after:g} s (rad)",
        "settling time (s)",
        "RMS velocity error (rad/s)",
        "torque RMS (N m)",
        "torque peak (N m)",
    ]
    lines = [_row(head), _row(["---"] * len(head))]
    names = run.joint_names
    for i in range(len(m["rms_error"])):
        lines.append(
            _row(
                [
                    names[i] if i < len(names) else str(i + 1),
                    _num(m["rms_error"][i]),
                    _num(m["peak_error"][i]),
                    _num(m["peak_error_after"][i]),
                    _num(m["settling_time"][i], ".3f"),
                    _num(m["rms_velocity_error"][i]),
                    _num(m["torque_rms"][i], ".3f"),
                    _num(m["torque_peak"][i], ".3f"),
                ]
            )
        )
    if m.get("parameter_error") is not None:
        lines.append("")
        lines.append(
            f"parameter error |theta^(T) - theta| = {m['parameter_error']:.3e} (relative {_num(m.get('parameter_error_relative'), '.3f')}); "
            f"settling band {m['options']['band']:g} rad"
        )
    return "\n".join(lines)


def comparison_table(runs: Mapping[str, Run | None], notes: Mapping[str, str] | None = None) -> str:
    """Several runs of one case side by side, one row per run (worst joint of each metric).

    Parameters
    ----------
    runs : mapping of label to Run (None for a run that failed)
    notes : mapping of label to str, optional
        A remark per run (its gains, why it failed).

    Returns
    -------
    str
    """
    head = [
        "controller",
        "status",
        "max RMS error (rad)",
        "max peak error after (rad)",
        "max settling time (s)",
        "max torque RMS (N m)",
        "max torque peak (N m)",
        "parameter error",
        "notes",
    ]
    lines = [_row(head), _row(["---"] * len(head))]
    for label, run in runs.items():
        note = (notes or {}).get(label, "")
        if run is None or run.metrics is None:
            lines.append(_row([label, "failed" if run is None else run.status] + ["-"] * 6 + [note]))
            continue
        m = run.metrics
        settle = m["settling_time"]
        settle_cell = "not settled" if any(s is None for s in settle) else _num(max(settle), ".3f")
        lines.append(
            _row(
                [
                    label,
                    run.status,
                    _num(max(m["rms_error"])),
                    _num(max(m["peak_error_after"])),
                    settle_cell,
                    _num(max(m["torque_rms"]), ".3f"),
                    _num(max(m["torque_peak"]), ".3f"),
                    _num(m.get("parameter_error")),
                    note,
                ]
            )
        )
    return "\n".join(lines)


def certificate_text(run: Run) -> str:
    """The passivity and Lyapunov certificate as sentences (or why there is none).

    Parameters
    ----------
    run : Run

    Returns
    -------
    str
    """
    c = run.certificate
    if c is None:
        return "No certificate: the monitors need the true parameters in the controller's parameterisation (and output.monitors = true)."
    return str(c["text"])


def kelly1989_checks(run: Run) -> list[tuple[str, bool]]:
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


def summary(run: Run) -> str:
    """A few lines on how the run went: status, steps, the worst errors.

    Parameters
    ----------
    run : Run

    Returns
    -------
    str
    """
    info = run.info
    lines = [
        f"run '{run.name}': {run.status}"
        + (f" at t = {run.stop_time:g} s ({run.stop_reason})" if run.status == "stopped" else "")
        + f"; {info['controller']} + {info['adaptation']}, {info['mode']}, {info['integrator']}"
        + f" (period {info['period']:g} s, {info['substeps']} substeps); {info['control_steps']} control steps, {info['plant_steps']} plant steps",
    ]
    return "\n".join(lines)
