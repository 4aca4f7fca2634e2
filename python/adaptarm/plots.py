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
    "plot_torques",
    "plot_velocity_errors",
    "run_figures",
    "save_figure",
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
    from IPython.core.pylabtools import select_figure_formats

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
    "closed form": "in the arm's parameters (a minimal set)",
    "unknown": "",
}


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


def _relative_errors(run: Run, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``|theta^ - theta| / |theta|`` over time, the per-parameter relative errors (each over
    ``max(|theta_j|, 0.01 max |theta|)``) and those scales."""
    err = run.theta_hat - true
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
        ax_err.semilogy(t, _positive(total), color="k", lw=2.0, label="|theta^ - theta| / |theta|")
        final = run.info.get("theta_true_final")
        if final is not None and not np.allclose(final, true):
            f = np.asarray(final, dtype=float)
            ax_err.semilogy(t, _positive(np.linalg.norm(th - f, axis=1) / np.linalg.norm(f)), "k--", lw=1.2, label="against the parameters after the payload change")
        _log_limits(ax_err, [(t, total)] + [(t, each[:, j]) for j in range(p)], _after(run))
        ax_err.set_title(f"Relative parameter error {basis}".strip(), fontsize=10)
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
    if not has_true and basis:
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
        axes[2].set_title(f"relative parameter error {_BASIS_TEXT[parameter_basis(run)]}".strip(), fontsize=9)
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
