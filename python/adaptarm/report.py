"""Plain-text reports of runs: metrics tables (one run per joint, or several runs side by side),
the certificate, and the pieces every reproduction (`adaptarm.reproduce`) writes its report with.

Examples
--------
>>> import adaptarm
>>> from adaptarm import report
>>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
>>> print(report.metrics_table(run).splitlines()[0])
| joint | RMS error (rad) | peak error (rad) | peak error after 0.5 s (rad) | settling time (s) | RMS velocity error (rad/s) | torque RMS (N m) | torque peak (N m) |
>>> report.certificate_text(run).startswith("Theory: KCO89 Theorem 3")
True
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._core import Run

__all__ = ["certificate_held", "certificate_text", "check_lines", "comparison_table", "cooperative_metrics_table", "metrics_table", "summary", "write_text", "write_texts"]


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
    if "arms" in m:
        return cooperative_metrics_table(run)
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
        base = m.get("parameter_error_base")
        if base is not None and base != m["parameter_error"]:
            # an estimate in standard parameters: the identifiable part first, the whole beside it
            text = (
                f"parameter error in base parameters |B (theta^(T) - theta)| = {base:.3e} (relative {_num(m.get('parameter_error_base_relative'), '.3f')}), "
                f"in standard parameters |theta^(T) - theta| = {m['parameter_error']:.3e} (relative {_num(m.get('parameter_error_relative'), '.3f')}, "
                "including directions no motion identifies)"
            )
        else:
            text = f"parameter error |theta^(T) - theta| = {m['parameter_error']:.3e} (relative {_num(m.get('parameter_error_relative'), '.3f')})"
        lines.append(f"{text}; settling band {m['settling_band']:.3g} rad ({_band_origin(m)})")
    return "\n".join(lines)


def cooperative_metrics_table(run: Run) -> str:
    """A cooperative run's metrics (several arms carrying an object): the object's pose error,
    the internal wrench against its set point, the grasp residual, then one row per arm (torques,
    parameter error, estimate norm) and the object's estimates (Markdown tables).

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
    after = m["after"]
    lines = [_row(["object and grasps", "final", "RMS", f"max after {after:g} s"]), _row(["---"] * 4)]
    for label, key in (
        ("position error (m)", "object_position_error"),
        ("orientation error (rad)", "object_orientation_error"),
        ("internal force error (N)", "internal_force_error"),
        ("internal moment error (N m)", "internal_moment_error"),
    ):
        if m.get(f"{key}_rms") is not None:
            lines.append(_row([label, _num(m.get(f"{key}_final")), _num(m[f"{key}_rms"]), _num(m[f"{key}_max_after"])]))
    lines.append(_row(["grasp residual (m, rad)", "-", "-", f"{_num(m['grasp_residual_max'])} (largest over the run)"]))
    lines += ["", _row(["arm", "torque RMS (N m)", "torque peak (N m)", "parameter error (relative)", "largest estimate norm"]), _row(["---"] * 5)]
    errs = m.get("arm_parameter_error_relative") or [None] * len(m["arms"])
    norms = m.get("estimate_norm_max") or []
    for i, arm in enumerate(m["arms"]):
        lines.append(_row([arm, _num(m["arm_torque_rms"][i], ".3f"), _num(m["arm_torque_peak"][i], ".3f"), _num(errs[i], ".3f"), _num(norms[i] if i < len(norms) else None)]))
    if m.get("object_parameter_error_relative") is not None:
        lines.append(_row(["object", "-", "-", _num(m["object_parameter_error_relative"], ".3f"), _num(norms[-1] if norms else None)]))
    if m.get("parameter_error") is not None:
        lines += ["", f"parameter error |theta^(T) - theta| = {m['parameter_error']:.3e} (relative {_num(m.get('parameter_error_relative'), '.3f')})"]
    if m.get("energy_drift") is not None:
        lines += ["", f"energy drift max |E(t) - E(0)| = {m['energy_drift']:.3e} J (relative {_num(m.get('energy_drift_relative'))})"]
    return "\n".join(lines)


def _band_origin(m: dict) -> str:
    """How the settling band was chosen, in words."""
    band = m["options"]["band"]
    if "relative" in band:
        return f"{100 * band['relative']:g} % of the motion's size {m['motion_size']:.3g}"
    return "given"


def _after(run: Run) -> float:
    m = run.metrics or {}
    return float(m.get("options", {}).get("after", 0.0))


def _torque_peak_after(run: Run) -> float | None:
    sel = run.t >= _after(run)
    return float(np.max(np.abs(run.tau[sel]))) if np.any(sel) else None


def _columns(after: float) -> list[tuple[str, Any]]:
    """The candidate columns of `comparison_table`: header and cell of a run with metrics."""

    def settle(m: dict[str, Any]) -> str:
        s = m["settling_time"]
        return "not settled" if any(x is None for x in s) else _num(max(s), ".3f")

    return [
        ("status", lambda r, m: r.status + (f" at {r.stop_time:g} s ({r.stop_reason})" if r.status == "stopped" else "")),
        ("max RMS error (rad)", lambda r, m: _num(max(m["rms_error"]))),
        (f"max RMS error after {after:g} s (rad)", lambda r, m: _num(max(m["rms_error_after"]))),
        (f"max peak error after {after:g} s (rad)", lambda r, m: _num(max(m["peak_error_after"]))),
        ("max settling time (s)", lambda r, m: settle(m)),
        ("max torque RMS (N m)", lambda r, m: _num(max(m["torque_rms"]), ".3f")),
        ("max torque peak (N m)", lambda r, m: _num(max(m["torque_peak"]), ".3f")),
        (f"max torque peak after {after:g} s (N m)", lambda r, m: _num(_torque_peak_after(r), ".3f")),
        ("parameter error at the end, relative, in base parameters", lambda r, m: _num(m.get("parameter_error_base_relative", m.get("parameter_error_relative")), ".3f")),
    ]


def comparison_table(runs: Mapping[str, Run | None], notes: Mapping[str, str] | None = None, *, keep_constant: bool = False) -> str:
    """Several runs of one case side by side, one row per run (worst joint of each metric).

    A column whose cells are the same for every run says nothing about the difference between
    them: it is left out of the table and its common value is given in a line below it
    (``keep_constant=True`` keeps it). The errors after the transient (``output.metrics_after``)
    and the peak torque after it separate controllers that share the peak at ``t = 0`` (gravity,
    the first reference). The parameter error is ``|theta^(T) - theta| / |theta|`` in the
    controller model's parameterisation (base parameters for ``model.parameterisation =
    "base"``); for a controller without adaptation it is the model's own error.

    Parameters
    ----------
    runs : mapping of label to Run (None for a run that failed)
    notes : mapping of label to str, optional
        A remark per run (its gains, why it failed).
    keep_constant : bool, optional
        Keep the columns that are the same for every run.

    Returns
    -------
    str

    Examples
    --------
    >>> import adaptarm
    >>> s = adaptarm.scenarios.load("kco89")
    >>> runs = {f"gamma {g}": adaptarm.simulate(s.with_values({"adaptation.gamma": g})) for g in (0.1, 0.2)}
    >>> print(comparison_table(runs).splitlines()[-1])  # doctest: +ELLIPSIS
    the same for every run (not in the table): status completed...
    """
    ok = [r for r in runs.values() if r is not None and r.metrics is not None]
    after = _after(ok[0]) if ok else 0.0
    columns = _columns(after)
    cells: dict[str, list[str]] = {}
    for label, run in runs.items():
        if run is None or run.metrics is None:
            cells[label] = ["failed" if run is None else run.status] + ["-"] * (len(columns) - 1)
        else:
            cells[label] = [f(run, run.metrics) for _, f in columns]
    keep = list(range(len(columns)))
    if not keep_constant and len(runs) > 1:
        keep = [j for j in keep if len({c[j] for c in cells.values()}) > 1]
    constant = [j for j in range(len(columns)) if j not in keep]
    head = ["controller"] + [columns[j][0] for j in keep] + ["notes"]
    lines = [_row(head), _row(["---"] * len(head))]
    for label, row in cells.items():
        lines.append(_row([str(label)] + [row[j] for j in keep] + [(notes or {}).get(label, "")]))
    if constant:
        first = next(iter(cells.values()))
        same = ", ".join(f"{columns[j][0]} {first[j]}" for j in constant)
        lines += ["", f"the same for every run (not in the table): {same}"]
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


def certificate_held(run: Run) -> bool:
    """Whether every inequality of the certificate that the theory promises for this run held
    (true when the run has no certificate).

    Parameters
    ----------
    run : Run

    Returns
    -------
    bool
    """
    c = run.certificate
    if c is None:
        return True
    keys = ("h1_passive", "h2_output_strictly_passive", "v_l2_bound", "lyapunov_nonincreasing", "lyapunov_balance")
    return all(c[k]["held"] for k in keys if c.get(k) is not None and c[k]["applicable"])


def check_lines(checks: Iterable[tuple[str, bool]]) -> list[str]:
    """Checks as Markdown list items, ``* ok  what`` or ``* FAIL what``.

    Parameters
    ----------
    checks : iterable of (str, bool)

    Returns
    -------
    list of str

    Examples
    --------
    >>> check_lines([("errors converge", True), ("torques small", False)])
    ['* ok   errors converge', '* FAIL torques small']
    """
    return [f"* {'ok  ' if ok else 'FAIL'} {text}" for text, ok in checks]


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Writes `text` (with a final newline) to `path`, creating its directory; returns the path.

    Parameters
    ----------
    path : str or os.PathLike
    text : str

    Returns
    -------
    pathlib.Path
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text if text.endswith("\n") else text + "\n")
    return out


def write_texts(out: str | os.PathLike[str], texts: Mapping[str, str]) -> list[Path]:
    """Writes each ``name: text`` of `texts` into the directory `out`; returns the paths in order.

    Parameters
    ----------
    out : str or os.PathLike
    texts : mapping of file name to text

    Returns
    -------
    list of pathlib.Path
    """
    return [write_text(Path(out) / name, text) for name, text in texts.items()]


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
    plant = info.get("plant", "arm")
    if plant == "arm":
        how = f"{info['integrator']} (period {info['period']:g} s, {info['substeps']} substeps); {info['control_steps']} control steps, {info['plant_steps']} plant steps"
    else:  # an outside engine (MuJoCo) steps itself
        how = f"plant {plant} (period {info['period']:g} s, {info['substeps']} of its steps each); {info['control_steps']} control steps"
    lines = [
        f"run '{run.name}': {run.status}"
        + (f" at t = {run.stop_time:g} s ({run.stop_reason})" if run.status == "stopped" else "")
        + f"; {info['controller']} + {info['adaptation']}, {info['mode']}, {how}",
    ]
    return "\n".join(lines)
