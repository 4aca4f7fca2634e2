"""Plots of runs with matplotlib: one run's signals and parameters, several runs of one case
overlaid, and the helpers every reproduction (`adaptarm.reproduce`) draws its figures with.

Every ``plot_*`` function returns its matplotlib `~matplotlib.figure.Figure` and, given a path,
also saves it as PNG; a notebook shows the returned figure as it is (``adaptarm.plots.plot_run(run)``
is the one-figure overview). Figures are made without pyplot: no backend is switched, nothing
global is left open, and they work the same in a script, a notebook and the command line.
`run_figures` and `compare_figures` write the files of ``adaptarm run`` and ``adaptarm compare``
and return their paths. matplotlib is an optional dependency (``pip install adaptarm[plot]``).

Examples
--------
>>> import adaptarm, tempfile
>>> from adaptarm import plots
>>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
>>> fig = plots.plot_run(run)
>>> type(fig).__name__, len(fig.axes) >= 3
('Figure', True)
>>> with tempfile.TemporaryDirectory() as d:
...     sorted(p.name for p in plots.run_figures(run, d))[:2]
['certificate.png', 'parameter_estimates.png']
"""

from __future__ import annotations

import math
import os
import re
import sys
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._core import Run

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "available",
    "compare_figures",
    "joint_axes",
    "legend_outside",
    "new_figure",
    "parameter_basis",
    "plot_certificate",
    "plot_compare",
    "plot_error_norm",
    "plot_joints",
    "plot_parameters",
    "plot_position_errors",
    "plot_positions",
    "plot_run",
    "plot_sweep_heatmap",
    "plot_sweep_histogram",
    "plot_sweep_lines",
    "plot_sweep_scatter",
    "plot_torques",
    "plot_velocity_errors",
    "run_figures",
    "save_figure",
    "sweep_figures",
]

_Dir = str | os.PathLike[str]
_Path = str | os.PathLike[str] | None

DPI = 110
"""Resolution of the PNG files (dots per inch)."""


# ---------------------------------------------------------------------------------------------
# the shared set-up: figures, per-joint axes, legends, saving


def available(command: str | None = None) -> bool:
    """Whether matplotlib can be imported; if not and `command` is given, says on stderr that
    ``adaptarm COMMAND`` writes no plots.

    Parameters
    ----------
    command : str, optional

    Returns
    -------
    bool
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        if command is not None:
            print(f"adaptarm {command}: matplotlib is not installed (pip install adaptarm[plot]); no plots written", file=sys.stderr)
        return False
    return True


def _notebook_display() -> None:
    """In IPython, make sure a returned Figure is shown as an image even if pyplot (and with it
    the inline backend's display hook) was never imported."""
    ipython = sys.modules.get("IPython")
    shell = getattr(ipython, "get_ipython", lambda: None)() if ipython is not None else None
    if shell is None or not hasattr(shell, "display_formatter"):
        return
    from matplotlib.figure import Figure

    png = shell.display_formatter.formatters.get("image/png")
    if png is None or _registered(png, Figure):
        return
    from IPython.core.pylabtools import select_figure_formats  # type: ignore[import-not-found, unused-ignore]  # IPython is optional

    select_figure_formats(shell, {"png"})


def _registered(formatter: Any, cls: type) -> bool:
    try:
        formatter.lookup_by_type(cls)
    except KeyError:
        return False
    return True


def new_figure(figsize: tuple[float, float] = (8.0, 4.0), **kwargs: Any) -> Figure:
    """A matplotlib Figure outside pyplot (drawn by Agg when saved; shown by a notebook).

    Parameters
    ----------
    figsize : (float, float), optional
        Width and height in inches.
    **kwargs
        Passed to `matplotlib.figure.Figure`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    _notebook_display()
    return Figure(figsize=figsize, **kwargs)


def joint_axes(
    n: int, title: str, *, width: float = 8.0, height: float = 1.5, top: float = 1.6, title_size: float | None = None
) -> tuple[Figure, list[Axes]]:
    """A figure with one axes per joint, stacked, sharing the time axis.

    Parameters
    ----------
    n : int
        Number of joints.
    title : str
        Above the first axes.
    width, height, top : float, optional
        Figure width, height per joint and the height of the rest (inches).
    title_size : float, optional
        Font size of the title.

    Returns
    -------
    (Figure, list of Axes)
    """
    fig = new_figure((width, top + height * n))
    axes = list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    axes[0].set_title(title, fontsize=title_size)
    axes[-1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig, axes


def legend_outside(ax: Axes, **kwargs: Any) -> Any:
    """A legend to the right of `ax`, outside it (the layout makes room for it).

    Parameters
    ----------
    ax : Axes
    **kwargs
        Passed to `Axes.legend`.

    Returns
    -------
    matplotlib.legend.Legend
    """
    opts: dict[str, Any] = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": 7, "frameon": False}
    opts.update(kwargs)
    return ax.legend(**opts)


def save_figure(fig: Figure, path: str | os.PathLike[str], *, layout: bool = True) -> Path:
    """Lays out `fig` (``tight_layout``) and writes it as PNG to `path`; returns the path.

    Parameters
    ----------
    fig : Figure
    path : str or os.PathLike
        The file (its directory is created).
    layout : bool, optional
        Run ``tight_layout`` first.

    Returns
    -------
    pathlib.Path
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if layout:
        fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    return out


def _finish(fig: Figure, path: _Path) -> Figure:
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, layout=False)
    return fig


def _labels(run: Run) -> list[str]:
    names = run.joint_names
    return names if len(names) == run.q.shape[1] else [f"joint {i + 1}" for i in range(run.q.shape[1])]


def _runs(runs: Run | Mapping[str, Run]) -> dict[str, Run]:
    return {"run": runs} if isinstance(runs, Run) else dict(runs)


def _after(run: Run) -> float:
    """The start of the metrics window (``output.metrics_after``), else a tenth of the run."""
    m = run.metrics
    if m is not None:
        return float(m["options"]["after"])
    return float(run.t[0] + 0.1 * (run.t[-1] - run.t[0]))


# ---------------------------------------------------------------------------------------------
# one run, per joint


def plot_joints(
    runs: Run | Mapping[str, Run],
    values: Mapping[str, np.ndarray] | np.ndarray,
    title: str,
    ylabel: str,
    *,
    reference: Mapping[str, np.ndarray] | np.ndarray | None = None,
    zero_line: bool = False,
    path: _Path = None,
) -> Figure:
    """One axes per joint, one line per run (and dashed references).

    Parameters
    ----------
    runs : Run or mapping of label to Run
        Runs of one case (same joints).
    values : mapping of label to array (rows, n), or one array for one run
    title, ylabel : str
    reference : mapping of label to array, or one array, optional
        Drawn dashed (e.g. ``q_d``).
    zero_line : bool, optional
    path : str or os.PathLike, optional
        Save the figure there.

    Returns
    -------
    Figure
    """
    rs = _runs(runs)
    vals = {next(iter(rs)): values} if isinstance(values, np.ndarray) else dict(values)
    refs = None if reference is None else ({next(iter(rs)): reference} if isinstance(reference, np.ndarray) else dict(reference))
    labels = _labels(next(iter(rs.values())))
    fig, axes = joint_axes(len(labels), title)
    for i, ax in enumerate(axes):
        for name, run in rs.items():
            ax.plot(run.t, vals[name][:, i], lw=1.2, label=name if len(rs) > 1 else None)
            if refs is not None:
                ax.plot(run.t, refs[name][:, i], "k--", lw=0.9, label="desired" if len(rs) == 1 else None)
        if zero_line:
            ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{labels[i]}\n{ylabel}", fontsize=8)
    if len(rs) > 1:
        legend_outside(axes[0])
    elif refs is not None:
        axes[0].legend(fontsize=7, loc="best")
    return _finish(fig, path)


def plot_positions(run: Run, path: _Path = None) -> Figure:
    """Joint positions ``q`` against the desired ``q_d`` (dashed), one axes per joint.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    return plot_joints(run, run.q, "Joint positions", "q (rad)", reference=run.q_ref, path=path)


def plot_position_errors(run: Run, path: _Path = None) -> Figure:
    """Position errors ``e = q - q_d``, one axes per joint.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    return plot_joints(run, run.q - run.q_ref, "Position errors e = q - q_d", "e (rad)", zero_line=True, path=path)


def plot_velocity_errors(run: Run, path: _Path = None) -> Figure:
    """Velocity errors ``e' = q' - q'_d``, one axes per joint.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    return plot_joints(run, run.qd - run.qd_ref, "Velocity errors e' = q' - q'_d", "e' (rad/s)", zero_line=True, path=path)


def plot_torques(run: Run, path: _Path = None) -> Figure:
    """Applied torques ``tau``, one axes per joint.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    return plot_joints(run, run.tau, "Applied torques", "tau (N m)", zero_line=True, path=path)


# ---------------------------------------------------------------------------------------------
# parameters


def parameter_basis(run: Run) -> str:
    """Which parameters a run's ``theta_hat`` is in: ``"base"`` (the base parameters of a URDF
    arm, ``model.parameterisation = "base"``), ``"standard"`` (the 10 per body of a URDF arm,
    which include combinations no motion identifies) or ``"closed form"`` (the papers' arms, whose
    parameters are already a minimal set); ``"unknown"`` without a scenario.

    Parameters
    ----------
    run : Run

    Returns
    -------
    str
    """
    text = run.scenario_toml
    if not text:
        return "unknown"
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return "unknown"
    if d.get("robot", {}).get("kind", "urdf") != "urdf":
        return "closed form"
    return "base" if d.get("model", {}).get("parameterisation", "standard") == "base" else "standard"


_BASIS_TEXT = {
    "base": "in the base parameters (the identifiable ones)",
    "standard": "in the standard parameters (they include directions no motion identifies)",
    "standard, read in base": "in the base parameters (the identifiable combinations of the standard estimate)",
    "closed form": "in the arm's parameters (a minimal set)",
    "unknown": "",
}


def _error_basis_text(run: Run) -> str:
    """What the relative parameter error of `_relative_errors` is measured in, for titles."""
    if _identifiable_map(run) is not None:
        return _BASIS_TEXT["standard, read in base"]
    return _BASIS_TEXT[parameter_basis(run)]


def _short(name: str, width: int) -> str:
    """A parameter name cut to `width` characters: a base parameter's leading term and the number
    of the others (``upper_arm_link.mcz + 4 more``)."""
    if len(name) <= width:
        return name
    terms = [t.strip().replace("1.000000*", "") for t in name.split(" + ")]
    if len(terms) > 1:
        text = f"{terms[0]} + {len(terms) - 1} more"
        if len(text) <= width:
            return text
    return name[: width - 3] + "..."


def _colours(p: int) -> list[Any]:
    from matplotlib import colormaps

    if p <= 10:
        return [colormaps["tab10"](j) for j in range(p)]
    if p <= 20:
        return [colormaps["tab20"](j) for j in range(p)]
    cmap = colormaps["turbo"]
    return [cmap(0.05 + 0.9 * j / (p - 1)) for j in range(p)]


def _identifiable_map(run: Run) -> np.ndarray | None:
    """The base map ``B`` (``theta_b = B theta``) of a run whose estimate is in a URDF arm's
    standard parameters (``run.info["identifiable"]``), else None."""
    ident = run.info.get("identifiable")
    if not ident or not ident.get("map"):
        return None
    b = np.asarray(ident["map"], dtype=float)
    return b if b.ndim == 2 and b.shape[1] == run.theta_hat.shape[1] else None


def _relative_errors(run: Run, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The relative parameter error over time in the identifiable parameters, ``|B (theta^ -
    theta)| / |B theta|`` for an estimate in standard parameters (``B`` the arm's base map) and
    ``|theta^ - theta| / |theta|`` for one in base parameters or of a closed-form arm; the
    per-parameter relative errors of the estimate's own entries (each over
    ``max(|theta_j|, 0.01 max |theta|)``) and those scales."""
    err = run.theta_hat - true
    b = _identifiable_map(run)
    if b is not None:
        norm = float(np.linalg.norm(b @ true))
        total = np.linalg.norm(err @ b.T, axis=1) / (norm if norm > 0 else 1.0)
    else:
        norm = float(np.linalg.norm(true))
        total = np.linalg.norm(err, axis=1) / (norm if norm > 0 else 1.0)
    scale = np.maximum(np.abs(true), 1e-2 * float(np.max(np.abs(true))) if true.size and np.max(np.abs(true)) > 0 else 1.0)
    return total, np.abs(err) / scale, scale


def _positive(x: np.ndarray) -> np.ndarray:
    """`x` with the values that a log axis cannot show (zero, negative) masked as NaN."""
    y = np.array(x, dtype=float, copy=True)
    y[~(y > 0)] = np.nan
    return y


_DECADES = 12


def _log_limits(ax: Axes, series: Sequence[tuple[np.ndarray, np.ndarray]], after: float) -> None:
    """Scale a log axis to the data: from half the smallest value after `after` (the transient
    in which an error grows from ``e(0) = 0`` says nothing) to twice the largest, at most
    `_DECADES` decades (below that lies the round-off of a double-precision run)."""
    lows, highs = [], []
    for t, y in series:
        pos = y[np.isfinite(y) & (y > 0)]
        if pos.size:
            highs.append(float(pos.max()))
        late = y[(t >= after) & np.isfinite(y) & (y > 0)]
        if late.size:
            lows.append(float(late.min()))
        elif pos.size:
            lows.append(float(pos.min()))
    if lows and highs:
        hi = 2.0 * max(highs)
        lo = max(0.5 * min(lows), hi * 10.0**-_DECADES)
        if hi > lo:
            ax.set_ylim(lo, hi)


def plot_parameters(run: Run, path: _Path = None, *, title: str = "Parameter estimates", width: int = 38) -> Figure:
    """The parameter estimates and, where the true parameters are known, the relative parameter
    error over time: ``|theta^(t) - theta| / |theta|`` and each parameter's
    ``|theta^_j - theta_j| / max(|theta_j|, 0.01 max |theta|)`` (thin), in the parameters the controller
    adapts (the base parameters of a URDF arm with ``model.parameterisation = "base"``; the title
    says which, see `parameter_basis`).

    The parameters are numbered; a table beside the axes gives each number's name (shortened to
    `width` characters: a base parameter's leading term and the count of the others) and true
    value in the line's colour, so long base-parameter names never cover the axes.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional
    title : str, optional
        Of the estimates' axes.
    width : int, optional
        Longest name in the table (characters).

    Returns
    -------
    Figure
    """
    th, names, true = run.theta_hat, run.parameter_names, run.theta_true
    t = run.t
    p = th.shape[1]
    names = [names[j] if j < len(names) else f"theta{j + 1}" for j in range(p)]
    basis = _BASIS_TEXT[parameter_basis(run)]
    colours = _colours(p)
    rows_per_col = 40
    table_cols = max(1, math.ceil(p / rows_per_col))
    rows = min(p, rows_per_col)
    font = 7.0 if rows <= 20 else 6.0
    line = font * 1.45 / 72.0  # inches per table row
    height = max(6.5, 1.6 + rows * line)
    slots = max(rows, int((height - 1.2) / line))  # rows keep their spacing from the top
    has_true = true is not None and true.size == p
    entries = [f"{j + 1:>{len(str(p))}}: {_short(names[j], width)}" + (f" ({true[j]:.3g})" if has_true and true is not None else "") for j in range(p)]
    table_width = 0.3 + max(len(e) for e in entries) * font * 0.62 / 72.0  # monospace: 0.6 em per character
    fig = new_figure((8.0 + table_width * table_cols, height))
    grid = fig.add_gridspec(2 if has_true else 1, 1 + table_cols, width_ratios=[8.0] + [table_width] * table_cols)
    ax_err = fig.add_subplot(grid[0, 0]) if has_true else None
    ax_est = fig.add_subplot(grid[-1, 0], sharex=ax_err)
    if ax_err is not None:
        assert true is not None
        total, each, _ = _relative_errors(run, true)
        for j in range(p):
            ax_err.semilogy(t, _positive(each[:, j]), color=colours[j], lw=0.7, alpha=0.8)
        ax_err.semilogy(t, _positive(total), color="k", lw=2.0, label="|B (theta^ - theta)| / |B theta|, B the base map" if _identifiable_map(run) is not None else "|theta^ - theta| / |theta|")
        final = run.info.get("theta_true_final")
        if final is not None and not np.allclose(final, true):
            f = np.asarray(final, dtype=float)
            ax_err.semilogy(t, _positive(np.linalg.norm(th - f, axis=1) / np.linalg.norm(f)), "k--", lw=1.2, label="against the parameters after the payload change")
        _log_limits(ax_err, [(t, total)] + [(t, each[:, j]) for j in range(p)], _after(run))
        ax_err.set_title(f"Relative parameter error {_error_basis_text(run)}".strip(), fontsize=10)
        ax_err.set_ylabel("relative error\n(thin: each parameter)", fontsize=8)
        ax_err.grid(alpha=0.3, which="both")
        ax_err.legend(fontsize=7, loc="lower left")
        ax_err.tick_params(labelbottom=False)
    for j in range(p):
        ax_est.plot(t, th[:, j], color=colours[j], lw=1.2)
        if has_true:
            assert true is not None
            ax_est.axhline(true[j], color=colours[j], ls="--", lw=0.7)
    est_title = title + (" (dashed: true values)" if has_true else "")
    if basis and (not has_true or _identifiable_map(run) is not None):
        # said here when the error axes above speak of other parameters than the estimates'
        est_title += f", {basis}"
    ax_est.set_title(est_title, fontsize=10)
    ax_est.set_xlabel("t (s)")
    ax_est.set_ylabel("theta^_j")
    ax_est.grid(alpha=0.3)
    for c in range(table_cols):
        ax_tab = fig.add_subplot(grid[:, 1 + c])
        ax_tab.axis("off")
        lo, hi = c * rows_per_col, min(p, (c + 1) * rows_per_col)
        if c == 0:
            ax_tab.set_title("j: parameter (true value)", fontsize=font + 1, loc="left")
        for r, j in enumerate(range(lo, hi)):
            ax_tab.text(0.0, 1.0 - (r + 0.5) / slots, entries[j], color=colours[j], fontsize=font, family="monospace", va="center", ha="left", transform=ax_tab.transAxes)
    return _finish(fig, path)


# ---------------------------------------------------------------------------------------------
# the certificate


def plot_certificate(run: Run, path: _Path = None) -> Figure:
    """The certificate's quantities: ``V(t)``, the two supplies against their bounds, ``||v||^2_T``.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure

    Raises
    ------
    ValueError
        The run has no certificate (monitors off, or no true parameters in the controller's
        parameterisation).
    """
    cert = run.certificate
    if cert is None or run.h2_supply is None or run.h1_supply is None or run.v_norm2 is None:
        raise ValueError("the run has no certificate (it needs output.monitors = true and the true parameters in the controller's parameterisation)")
    fig = new_figure((8.0, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    t = run.t
    if run.lyapunov is not None:
        axes[0].plot(t, run.lyapunov, lw=1.3, label="V = v'Hv/2 + theta~'Gamma^-1 theta~/2")
    if run.storage is not None:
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
    return _finish(fig, path)


# ---------------------------------------------------------------------------------------------
# overviews


def plot_run(run: Run, path: _Path = None) -> Figure:
    """One run in one figure (the notebook entry): position errors and torques of every joint,
    the relative parameter error (or the estimates when the true parameters are unknown), and the
    Lyapunov function when the run has one.

    Parameters
    ----------
    run : Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    labels = _labels(run)
    t = run.t
    true = run.theta_true
    has_true = true is not None and true.size == run.theta_hat.shape[1]
    rows = 3 + (run.lyapunov is not None)
    fig = new_figure((9.5, 2.3 * rows + 0.8))
    axes = list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
    for i, label in enumerate(labels):
        axes[0].plot(t, (run.q - run.q_ref)[:, i], lw=1.1, label=label)
        axes[1].plot(t, run.tau[:, i], lw=1.1)
    axes[0].set_ylabel("e = q - q_d (rad)")
    axes[1].set_ylabel("tau (N m)")
    legend_outside(axes[0], title="joint", title_fontsize=7)
    if has_true:
        assert true is not None
        total, _, _ = _relative_errors(run, true)
        axes[2].semilogy(t, _positive(total), "k", lw=1.5)
        _log_limits(axes[2], [(t, total)], _after(run))
        axes[2].set_ylabel("|theta^ - theta| / |theta|")
        axes[2].set_title(f"relative parameter error {_error_basis_text(run)}".strip(), fontsize=9)
    else:
        axes[2].plot(t, run.theta_hat, lw=1.0)
        axes[2].set_ylabel("theta^")
    if run.lyapunov is not None:
        axes[3].plot(t, run.lyapunov, lw=1.3)
        axes[3].set_ylabel("V (Lyapunov)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("t (s)")
    info = run.info
    status = run.status + (f" at t = {run.stop_time:g} s ({run.stop_reason})" if run.status == "stopped" else "")
    axes[0].set_title(f"{run.name}: {info['controller']} + {info['adaptation']}, {info['mode']}, {status}")
    return _finish(fig, path)


def plot_error_norm(runs: Run | Mapping[str, Run], path: _Path = None) -> Figure:
    """The position error norm ``|e(t)|`` of each run on a log scale scaled to the data (from
    half the smallest value after the transient to twice the largest, at most 12 decades;
    ``e(0) = 0`` and the first instants do not set the scale).

    Parameters
    ----------
    runs : Run or mapping of label to Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    rs = _runs(runs)
    fig = new_figure((8.0, 4.0))
    ax = fig.subplots()
    series = []
    for k, r in rs.items():
        norm = np.linalg.norm(r.q - r.q_ref, axis=1)
        ax.semilogy(r.t, _positive(norm), lw=1.2, label=k)
        series.append((r.t, norm))
    _log_limits(ax, series, min(_after(r) for r in rs.values()))
    ax.set_title("Position error norm |e(t)|")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|e| (rad)")
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax, fontsize=8)
    return _finish(fig, path)


def plot_compare(runs: Mapping[str, Run], path: _Path = None) -> Figure:
    """Several runs of one case in one figure: the position error norm, the torque norm and,
    for runs with known true parameters, the relative parameter error.

    Parameters
    ----------
    runs : mapping of label to Run
    path : str or os.PathLike, optional

    Returns
    -------
    Figure
    """
    rs = dict(runs)
    fig = new_figure((9.5, 8.0))
    axes = fig.subplots(3, 1, sharex=True)
    err, par = [], []
    for k, r in rs.items():
        e = np.linalg.norm(r.q - r.q_ref, axis=1)
        axes[0].semilogy(r.t, _positive(e), lw=1.1, label=k)
        err.append((r.t, e))
        axes[1].plot(r.t, np.linalg.norm(r.tau, axis=1), lw=1.1)
        true = r.theta_true
        if true is not None and true.size == r.theta_hat.shape[1]:
            total, _, _ = _relative_errors(r, true)
            axes[2].semilogy(r.t, _positive(total), lw=1.1, color=axes[0].lines[-1].get_color())
            par.append((r.t, total))
    after = min(_after(r) for r in rs.values())
    _log_limits(axes[0], err, after)
    if par:
        _log_limits(axes[2], par, after)
    axes[0].set_ylabel("|e| (rad)")
    axes[1].set_ylabel("|tau| (N m)")
    axes[2].set_ylabel("|theta^ - theta| / |theta|")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    legend_outside(axes[0], fontsize=8)
    axes[0].set_title("Position error, torque and relative parameter error")
    return _finish(fig, path)


# ---------------------------------------------------------------------------------------------
# the files of the command line


def run_figures(run: Run, out: _Dir, *, prefix: str = "") -> list[Path]:
    """Writes one run's figures: ``positions``, ``position_errors``, ``velocity_errors``,
    ``torques``, ``parameter_estimates`` and, when the run has one, ``certificate`` (PNG, each
    name after `prefix`); returns their paths.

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
    files = []
    for name, plot in (
        ("positions", plot_positions),
        ("position_errors", plot_position_errors),
        ("velocity_errors", plot_velocity_errors),
        ("torques", plot_torques),
        ("parameter_estimates", plot_parameters),
    ):
        plot(run, d / f"{prefix}{name}.png")
        files.append(d / f"{prefix}{name}.png")
    if run.certificate is not None and run.h2_supply is not None:
        plot_certificate(run, d / f"{prefix}certificate.png")
        files.append(d / f"{prefix}certificate.png")
    return files


def compare_figures(runs: Mapping[str, Run], out: _Dir, *, prefix: str = "compare_") -> list[Path]:
    """Writes the figures of several runs of one case overlaid: ``position_errors``,
    ``velocity_errors``, ``torques`` (one axes per joint) and ``error_norm`` (`plot_error_norm`);
    returns their paths.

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
    rs = dict(runs)
    files = [d / f"{prefix}{name}.png" for name in ("position_errors", "velocity_errors", "torques", "error_norm")]
    plot_joints(rs, {k: r.q - r.q_ref for k, r in rs.items()}, "Position errors e = q - q_d", "e (rad)", zero_line=True, path=files[0])
    plot_joints(rs, {k: r.qd - r.qd_ref for k, r in rs.items()}, "Velocity errors e' = q' - q'_d", "e' (rad/s)", zero_line=True, path=files[1])
    plot_joints(rs, {k: r.tau for k, r in rs.items()}, "Applied torques", "tau (N m)", zero_line=True, path=files[2])
    plot_error_norm(rs, files[3])
    return files


# ---------------------------------------------------------------------------------------------
# sweeps: a table of many runs (adaptarm.sweeps), one row a run


def _completed_metric(table: Any, metric: str) -> np.ndarray:
    """The metric of each row as floats, NaN where the run did not complete."""
    values = np.asarray(table[metric], dtype=float).copy()
    values[np.asarray(table["status"] != "completed")] = np.nan
    return values


def _spans_decades(values: np.ndarray, ratio: float = 20.0) -> bool:
    """Whether positive values span enough for a log axis."""
    v = values[np.isfinite(values)]
    return bool(v.size and np.all(v > 0) and v.max() / v.min() > ratio)


def _metric_label(table: Any, metric: str) -> str:
    return f"{metric} (largest over the joints)" if f"{metric}[0]" in table.columns else metric


def _axis_values(table: Any, column: str) -> tuple[list[Any], bool]:
    """The distinct values of a column in order (sorted when numeric), and whether numeric."""
    col = table[column]
    numeric = bool(np.issubdtype(col.dtype, np.number))
    uniq = list(dict.fromkeys(col.tolist()))
    return (sorted(uniq) if numeric else uniq), numeric


def _tick(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, (float, np.floating)) else str(v)


def plot_sweep_lines(
    table: Any, field: str, metric: str = "peak_error_after", path: _Path = None, *, log_x: bool | None = None
) -> Figure:
    """A metric against one swept field: the median over the runs at each value (other fields,
    seeds), the band from their smallest to their largest, each joint's median, where runs
    stopped early, and the best run.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep table (`adaptarm.sweep`).
    field : str
        The column swept (numbers, or names drawn as categories).
    metric : str, optional
        A metric column; its per-joint columns ``metric[i]``, when there, are drawn thin.
    path : str or os.PathLike, optional
    log_x : bool, optional
        Log scale along the field (default: when the values span more than a factor 20).

    Returns
    -------
    Figure
    """
    xs, numeric = _axis_values(table, field)
    pos = np.array(xs, dtype=float) if numeric else np.arange(len(xs), dtype=float)
    m = _completed_metric(table, metric)
    col = table[field].tolist()
    groups = [np.array([j for j, v in enumerate(col) if v == x]) for x in xs]
    joints = [c for c in table.columns if c.startswith(f"{metric}[") and c.endswith("]")]
    fig = new_figure((8.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)

    def stat(values: np.ndarray, f: Any) -> np.ndarray:
        out = np.full(len(groups), np.nan)
        for k, g in enumerate(groups):
            v = values[g]
            v = v[np.isfinite(v)]
            if v.size:
                out[k] = f(v)
        return out

    med, lo, hi = stat(m, np.median), stat(m, np.min), stat(m, np.max)
    per_value = max(len(g) for g in groups) if groups else 1
    for c in joints:
        jm = np.asarray(table[c], dtype=float).copy()
        jm[np.isnan(m)] = np.nan
        ax.plot(pos, stat(jm, np.median), lw=0.9, alpha=0.7, label=f"{c}" + (" (median)" if per_value > 1 else ""))
    ax.plot(pos, med, "o-", color="k", lw=1.8, label=metric + (f" (median of {per_value} runs)" if per_value > 1 else ""))
    if per_value > 1:
        ax.fill_between(pos, lo, hi, color="k", alpha=0.12, label="smallest to largest")
    stopped = [pos[k] for k, g in enumerate(groups) if np.any(np.asarray(table["status"])[g] != "completed")]
    if stopped:
        ax.plot(stopped, [0.02] * len(stopped), "x", color="tab:red", ms=8, mew=2, transform=ax.get_xaxis_transform(), label="a run stopped early", clip_on=False)
    if np.isfinite(m).any():
        b = int(np.nanargmin(m))
        bx = float(table[field].iloc[b]) if numeric else float(xs.index(table[field].iloc[b]))
        ax.plot([bx], [m[b]], "*", color="tab:red", ms=14, label=f"best: {m[b]:.3g}")
    if log_x if log_x is not None else (numeric and _spans_decades(pos)):
        ax.set_xscale("log")
    if _spans_decades(np.concatenate([lo, hi])):
        ax.set_yscale("log")
    if not numeric:
        ax.set_xticks(pos, [_tick(x) for x in xs], rotation=30 if len(xs) > 4 else 0)
    ax.set_xlabel(field)
    ax.set_ylabel(_metric_label(table, metric))
    ax.set_title(f"{metric} against {field} ({len(table)} runs)")
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    return _finish(fig, path)


def plot_sweep_heatmap(
    table: Any,
    x: str,
    y: str,
    metric: str = "peak_error_after",
    path: _Path = None,
    *,
    reduce: str = "mean",
) -> Figure:
    """A metric over two swept fields as a heatmap, one cell per pair of values; cells where a
    run stopped early (``reduce="mean"``) or none completed are grey, the best cell is framed.

    Parameters
    ----------
    table : pandas.DataFrame
    x, y : str
        The columns along the horizontal and the vertical axis.
    metric : str, optional
    path : str or os.PathLike, optional
    reduce : {"mean", "min"}, optional
        How the runs of a cell combine: their mean (over seeds; a stopped run makes the cell
        grey) or their smallest (the best over the other fields).

    Returns
    -------
    Figure
    """
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Rectangle

    if reduce not in ("mean", "min"):
        raise ValueError(f"reduce must be 'mean' or 'min', not {reduce!r}")
    xs, _ = _axis_values(table, x)
    ys, _ = _axis_values(table, y)
    m = _completed_metric(table, metric)
    z = np.full((len(ys), len(xs)), np.nan)
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    cells: dict[tuple[int, int], list[float]] = {}
    for xv, yv, mv in zip(table[x].tolist(), table[y].tolist(), m):
        cells.setdefault((iy[yv], ix[xv]), []).append(mv)
    per_cell = max((len(v) for v in cells.values()), default=1)
    for (i, j), vals in cells.items():
        v = np.array(vals)
        if reduce == "mean":
            z[i, j] = v.mean()
        elif np.isfinite(v).any():
            z[i, j] = np.nanmin(v)
    fig = new_figure((1.6 + min(10.0, max(4.5, 0.55 * len(xs))), 1.4 + min(7.0, max(3.5, 0.4 * len(ys)))))
    ax = fig.add_subplot(1, 1, 1)
    import matplotlib

    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="lightgrey")
    norm = LogNorm(vmin=np.nanmin(z), vmax=np.nanmax(z)) if _spans_decades(z.ravel()) else None
    image = ax.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap, norm=norm, interpolation="nearest")
    how = "" if per_cell == 1 else (f"\n(mean of {per_cell} runs a cell)" if reduce == "mean" else f"\n(best of {per_cell} runs a cell)")
    fig.colorbar(image, ax=ax, label=_metric_label(table, metric) + how)
    kx, ky = max(1, math.ceil(len(xs) / 15)), max(1, math.ceil(len(ys) / 15))  # at most 15 labels an axis
    ax.set_xticks(range(0, len(xs), kx), [_tick(v) for v in xs[::kx]], rotation=45 if len(xs) > 6 else 0, ha="right" if len(xs) > 6 else "center")
    ax.set_yticks(range(0, len(ys), ky), [_tick(v) for v in ys[::ky]])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if z.size <= 150:
        finite = z[np.isfinite(z)]
        mid = np.sqrt(finite.min() * finite.max()) if norm is not None and finite.size else (np.median(finite) if finite.size else 0.0)
        for i in range(len(ys)):
            for j in range(len(xs)):
                text = "stopped" if not np.isfinite(z[i, j]) else f"{z[i, j]:.2g}"
                ax.text(j, i, text, ha="center", va="center", fontsize=7, color="k" if not np.isfinite(z[i, j]) or z[i, j] > mid else "w")
    if np.isfinite(z).any():
        bi, bj = (int(k) for k in np.unravel_index(int(np.nanargmin(z)), z.shape))
        ax.add_patch(Rectangle((bj - 0.5, bi - 0.5), 1, 1, fill=False, edgecolor="tab:red", lw=2.5))
    grey = "; grey: " + ("a run stopped early" if reduce == "mean" else "no run completed") if not np.isfinite(z).all() else ""
    ax.set_title(f"{metric}, {len(table)} runs{grey}", fontsize=10)
    return _finish(fig, path)


def plot_sweep_histogram(table: Any, metric: str = "peak_error_after", path: _Path = None, *, bins: int | None = None) -> Figure:
    """The distribution of a metric over a sweep's runs (random draws, seeds): a histogram (log
    bins when the values span decades), its median and the best run.

    Parameters
    ----------
    table : pandas.DataFrame
    metric : str, optional
    path : str or os.PathLike, optional
    bins : int, optional
        Number of bins (default: about the square root of the runs, 5 to 50).

    Returns
    -------
    Figure
    """
    m = _completed_metric(table, metric)
    v = m[np.isfinite(m)]
    fig = new_figure((7.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    n = bins or int(np.clip(np.sqrt(max(v.size, 1)), 5, 50))
    if v.size:
        if _spans_decades(v):
            edges = np.geomspace(v.min(), v.max(), n + 1)
            ax.set_xscale("log")
        else:
            edges = np.linspace(v.min(), v.max() if v.max() > v.min() else v.min() + 1e-12, n + 1)
        ax.hist(v, bins=list(edges), color="tab:blue", alpha=0.75)
        ax.axvline(float(np.median(v)), color="k", ls="--", label=f"median {np.median(v):.3g}")
        ax.axvline(float(v.min()), color="tab:red", label=f"best {v.min():.3g}")
        legend_outside(ax)
    stopped = int(np.sum(np.isnan(m)))
    ax.set_xlabel(_metric_label(table, metric))
    ax.set_ylabel("runs")
    ax.set_title(f"{metric} over {v.size} completed runs" + (f"; {stopped} not shown (stopped early or no value)" if stopped else ""))
    ax.grid(alpha=0.3)
    return _finish(fig, path)


def plot_sweep_scatter(
    table: Any, fields: Sequence[str], metric: str = "peak_error_after", path: _Path = None, *, log_fields: Sequence[str] = ()
) -> Figure:
    """A metric against each randomly drawn field, one point per run; runs that stopped early
    are marked along the top, the best run with a star.

    Parameters
    ----------
    table : pandas.DataFrame
    fields : sequence of str
        Numeric columns.
    metric : str, optional
    path : str or os.PathLike, optional
    log_fields : sequence of str, optional
        Fields drawn on a log axis (drawn log-uniformly).

    Returns
    -------
    Figure
    """
    k = max(1, len(fields))
    cols = min(k, 3)
    rows = math.ceil(k / cols)
    fig = new_figure((3.6 * cols + 1.0, 3.2 * rows + 0.6))
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharey=True)).ravel()
    m = _completed_metric(table, metric)
    ok = np.isfinite(m)
    best = int(np.nanargmin(m)) if ok.any() else None
    for ax, f in zip(axes, fields):
        x = np.asarray(table[f], dtype=float)
        ax.scatter(x[ok], m[ok], s=10, alpha=0.6, color="tab:blue")
        if (~ok).any():
            ax.plot(x[~ok], [0.98] * int((~ok).sum()), "x", color="tab:red", transform=ax.get_xaxis_transform(), clip_on=False, label="stopped early")
        if best is not None:
            ax.plot([x[best]], [m[best]], "*", color="tab:red", ms=13, label=f"best: {m[best]:.3g}")
        if f in log_fields:
            ax.set_xscale("log")
        if _spans_decades(m):
            ax.set_yscale("log")
        ax.set_xlabel(f)
        ax.grid(alpha=0.3, which="both")
    for ax in axes[len(fields) :]:
        ax.set_visible(False)
    axes[0].set_ylabel(_metric_label(table, metric))
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{metric} against the drawn fields ({len(table)} runs)")
    return _finish(fig, path)


def _file_part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def sweep_figures(
    table: Any,
    out: _Dir,
    *,
    grid: Sequence[str] = (),
    random: Sequence[str] = (),
    seeds: int = 1,
    metric: str = "peak_error_after",
    log_fields: Sequence[str] = (),
) -> list[Path]:
    """Writes a sweep's figures and returns their paths: ``lines_FIELD.png`` for one grid field
    (and for each of three or more), ``heatmap_X_Y.png`` for two (the first two of more, the
    best over the others), and over random draws ``histogram_METRIC.png`` and
    ``scatter_METRIC.png`` (the histogram also over seeds alone).

    Parameters
    ----------
    table : pandas.DataFrame
    out : str or os.PathLike
    grid : sequence of str
        The columns of the grid fields, in order.
    random : sequence of str
        The columns of the randomly drawn fields.
    seeds : int, optional
        Repeats of each point.
    metric : str, optional
    log_fields : sequence of str, optional
        Columns drawn on a log axis.

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    if len(grid) == 1 or len(grid) >= 3:
        for f in grid:
            files.append(d / f"lines_{_file_part(f)}.png")
            plot_sweep_lines(table, f, metric, files[-1], log_x=True if f in log_fields else None)
    if len(grid) >= 2:
        files.append(d / f"heatmap_{_file_part(grid[0])}_{_file_part(grid[1])}.png")
        plot_sweep_heatmap(table, grid[0], grid[1], metric, files[-1], reduce="mean" if len(grid) == 2 else "min")
    if random or (seeds > 1 and not grid):
        files.append(d / f"histogram_{_file_part(metric)}.png")
        plot_sweep_histogram(table, metric, files[-1])
    if random:
        files.append(d / f"scatter_{_file_part(metric)}.png")
        plot_sweep_scatter(table, random, metric, files[-1], log_fields=[f for f in random if f in log_fields])
    return files
