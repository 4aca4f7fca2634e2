"""Plots of runs with matplotlib (Agg backend, PNG files): one run's signals, the paper's figures of
the KCO89 case, and several runs of one case overlaid.

Every function takes runs (`adaptarm.Run`) and a directory, writes PNG files there and returns
their paths. matplotlib is an optional dependency (``pip install adaptarm[plot]``).

Examples
--------
>>> import adaptarm, tempfile
>>> from adaptarm import plots
>>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
>>> with tempfile.TemporaryDirectory() as d:
...     files = plots.kelly1989_figures(run, d)
...     sorted(p.name for p in files)[:2]
['certificate.png', 'fig5_desired_trajectory.png']
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._core import Run

__all__ = ["compare_figures", "kelly1989_figures", "run_figures"]

_Dir = str | os.PathLike[str]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _labels(run: Run) -> list[str]:
    names = run.joint_names
    return names if len(names) == run.q.shape[1] else [f"joint {i + 1}" for i in range(run.q.shape[1])]


def _per_joint(
    runs: Mapping[str, Run],
    values: Mapping[str, np.ndarray],
    title: str,
    ylabel: str,
    path: Path,
    *,
    reference: Mapping[str, np.ndarray] | None = None,
    zero_line: bool = False,
) -> Path:
    """One axes per joint, one line per run (and dashed references)."""
    plt = _pyplot()
    first = next(iter(runs.values()))
    labels = _labels(first)
    n = len(labels)
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(8.0, 1.6 + 1.5 * n), squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        for name, run in runs.items():
            ax.plot(run.t, values[name][:, i], lw=1.2, label=name if len(runs) > 1 else None)
            if reference is not None:
                ax.plot(run.t, reference[name][:, i], "k--", lw=0.9, label="desired" if len(runs) == 1 else None)
        if zero_line:
            ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{labels[i]}\n{ylabel}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t (s)")
    if len(runs) > 1 or reference is not None:
        axes[0, 0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _estimates(run: Run, title: str, path: Path) -> Path:
    plt = _pyplot()
    th, names, true = run.theta_hat, run.parameter_names, run.theta_true
    p = th.shape[1]
    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    shown = range(p) if p <= 10 else range(10)
    for j in shown:
        c = colours[j % len(colours)]
        label = names[j] if j < len(names) else f"theta{j + 1}"
        ax.plot(run.t, th[:, j], color=c, lw=1.3, label=f"{label}^")
        if true is not None:
            ax.axhline(true[j], color=c, ls="--", lw=0.8)
    ax.set_title(title + ("" if true is None else " (dashed: true values)") + ("" if p <= 10 else f" (first 10 of {p})"))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("estimate")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _monitors(run: Run, path: Path) -> Path | None:
    """The certificate's quantities: V(t), the two supplies against their bounds, ||v||^2_T."""
    cert = run.certificate
    if cert is None or run.h2_supply is None:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8.0, 7.0))
    t = run.t
    if run.lyapunov is not None:
        axes[0].plot(t, run.lyapunov, lw=1.3, label="V = v'Hv/2 + theta~'Gamma^-1 theta~/2")
    axes[0].plot(t, run.storage, lw=1.0, label="storage v'Hv/2")
    axes[0].set_ylabel("Lyapunov")
    axes[0].legend(fontsize=7)
    axes[1].plot(t, run.h1_supply, lw=1.3, label="<-v, Phi theta~>_T (H1)")
    if cert.get("beta1") is not None:
        axes[1].axhline(-cert["beta1"], color="C0", ls="--", lw=0.9, label="-beta1")
    axes[1].plot(t, run.h2_supply, lw=1.3, color="C1", label="<Phi theta~, v>_T (H2)")
    if cert.get("mu2") is not None:
        axes[1].plot(t, -cert["beta2"] + cert["mu2"] * run.v_norm2, color="C1", ls="--", lw=0.9, label="-beta2 + mu2 ||v||^2_T")
    axes[1].set_ylabel("supply")
    axes[1].legend(fontsize=7, loc="center right")
    axes[2].plot(t, run.v_norm2, lw=1.3, label="||v||^2_T")
    if cert.get("beta1") is not None and cert.get("mu2"):
        axes[2].axhline((cert["beta1"] + cert["beta2"]) / cert["mu2"], color="k", ls="--", lw=0.9, label="(beta1 + beta2) / mu2")
    axes[2].set_ylabel("L2 norm")
    axes[2].set_xlabel("t (s)")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Passivity and Lyapunov certificate (KCO89 Theorem 3, Proposition 5)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_figures(run: Run, out: _Dir, *, prefix: str = "") -> list[Path]:
    """One run's figures: tracking, position and velocity errors, torques, estimates, monitors.

    Parameters
    ----------
    run : Run
    out : str or os.PathLike
        The directory (created if needed).
    prefix : str, optional
        Put before every file name.

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    one = {"run": run}
    files = [
        _per_joint(one, {"run": run.q}, "Joint positions", "q (rad)", d / f"{prefix}positions.png", reference={"run": run.q_ref}),
        _per_joint(one, {"run": run.q - run.q_ref}, "Position errors e = q - q_d", "e (rad)", d / f"{prefix}position_errors.png", zero_line=True),
        _per_joint(one, {"run": run.qd - run.qd_ref}, "Velocity errors e' = q' - q'_d", "e' (rad/s)", d / f"{prefix}velocity_errors.png", zero_line=True),
        _per_joint(one, {"run": run.tau}, "Applied torques", "tau (N m)", d / f"{prefix}torques.png", zero_line=True),
        _estimates(run, "Parameter estimates", d / f"{prefix}parameter_estimates.png"),
    ]
    mon = _monitors(run, d / f"{prefix}certificate.png")
    return files + ([mon] if mon is not None else [])


def kelly1989_figures(run: Run, out: _Dir) -> list[Path]:
    """Figures 5-9 of Kelly, Carelli & Ortega 1989 from a run of the KCO89 case, and the
    certificate's quantities.

    Fig. 5 desired trajectory, fig. 6 position errors, fig. 7 velocity errors, fig. 8 torques,
    fig. 9 parameter estimates. Errors are plotted as ``e = q - q_d`` (the paper plots
    ``q~ = q_d - q``, the same curves mirrored).

    Parameters
    ----------
    run : Run
    out : str or os.PathLike

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    one = {"run": run}
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    for i, label in enumerate(_labels(run)):
        ax.plot(run.t, run.q_ref[:, i], lw=1.4, label=f"q_d{i + 1} ({label})")
    ax.set_title("Fig. 5: desired trajectory")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("q_d (rad)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig5 = d / "fig5_desired_trajectory.png"
    fig.savefig(fig5, dpi=110)
    plt.close(fig)
    files = [
        fig5,
        _per_joint(one, {"run": run.q - run.q_ref}, "Fig. 6: position errors e = q - q_d", "e (rad)", d / "fig6_position_errors.png", zero_line=True),
        _per_joint(one, {"run": run.qd - run.qd_ref}, "Fig. 7: velocity errors e' = q' - q'_d", "e' (rad/s)", d / "fig7_velocity_errors.png", zero_line=True),
        _per_joint(one, {"run": run.tau}, "Fig. 8: torques", "tau (N m)", d / "fig8_torques.png", zero_line=True),
        _estimates(run, "Fig. 9: parameter estimates", d / "fig9_parameter_estimates.png"),
    ]
    mon = _monitors(run, d / "certificate.png")
    return files + ([mon] if mon is not None else [])


def compare_figures(runs: Mapping[str, Run], out: _Dir, *, prefix: str = "compare_") -> list[Path]:
    """The same case with several controllers, overlaid: position errors, velocity errors,
    torques, and the error norm ``|e(t)|`` on a log scale.

    Parameters
    ----------
    runs : mapping of label to Run
        Runs of one case (same joints).
    out : str or os.PathLike
    prefix : str, optional

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    err = {k: r.q - r.q_ref for k, r in runs.items()}
    files = [
        _per_joint(runs, err, "Position errors e = q - q_d", "e (rad)", d / f"{prefix}position_errors.png", zero_line=True),
        _per_joint(runs, {k: r.qd - r.qd_ref for k, r in runs.items()}, "Velocity errors e' = q' - q'_d", "e' (rad/s)", d / f"{prefix}velocity_errors.png", zero_line=True),
        _per_joint(runs, {k: r.tau for k, r in runs.items()}, "Applied torques", "tau (N m)", d / f"{prefix}torques.png", zero_line=True),
    ]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    for k, r in runs.items():
        ax.semilogy(r.t, np.maximum(np.linalg.norm(err[k], axis=1), 1e-12), lw=1.2, label=k)
    ax.set_title("Position error norm |e(t)|")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|e| (rad)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    norm = d / f"{prefix}error_norm.png"
    fig.savefig(norm, dpi=110)
    plt.close(fig)
    return files + [norm]
