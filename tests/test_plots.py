"""The plots: every plot function returns its Figure (a notebook shows it), the parameter plot shows
the relative parameter error in the parameters the controller adapts and stays readable with the
UR5's 36 base parameters, and the error-norm plot scales to the data."""

from __future__ import annotations

import base64
import importlib.util
import warnings

import numpy as np
import pytest

import adaptarm
from adaptarm import plots

matplotlib = pytest.importorskip("matplotlib")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

UR5_Q0 = [0.0, -1.2, 1.5, -1.0, -1.5, 0.0]


def ur5_scenario(urdf, parameterisation: str = "base") -> adaptarm.Scenario:
    """The UR5 of example-robot-data on a sinusoid about a bent pose, its model 30 % off,
    Slotine-Li with gradient adaptation."""
    return adaptarm.Scenario.from_dict(
        {
            "name": f"ur5_{parameterisation}",
            "duration": 1.0,
            "robot": {"kind": "urdf", "urdf": str(urdf)},
            "model": {"parameterisation": parameterisation, "parameter_scale": 1.3},
            "controller": {"kind": "slotine_li", "lambda": 10.0, "kd": [20.0, 20.0, 10.0, 2.0, 2.0, 0.5]},
            "adaptation": {"kind": "gradient", "gamma": 0.05},
            "trajectory": {"kind": "sinusoid", "offset": UR5_Q0, "amplitude": 0.3, "frequency": 0.5, "phase": 1.5707963267948966},
            "sampling": {"period": 0.001},
            "output": {"decimation": 10, "metrics_after": 0.5},
        }
    )


@pytest.fixture(scope="module")
def ur5_runs(robot_files) -> dict[str, adaptarm.Run]:
    return {p: adaptarm.simulate(ur5_scenario(robot_files["ur5"], p)) for p in ("base", "standard")}


@pytest.fixture(scope="module")
def kco89_run() -> adaptarm.Run:
    return adaptarm.simulate(adaptarm.scenarios.load("kco89"))


def _boxes(fig: Figure):
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_the_ur5_parameter_plot_lays_out_without_a_warning_and_keeps_names_off_the_axes(ur5_runs):
    run = ur5_runs["base"]
    assert run.theta_hat.shape[1] == 36 and max(len(n) for n in run.parameter_names) > 100
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plots.plot_parameters(run)
        fig.tight_layout()
    assert isinstance(fig, Figure)
    renderer = _boxes(fig)
    data_axes = [ax for ax in fig.axes if ax.axison]
    table_axes = [ax for ax in fig.axes if not ax.axison]
    assert len(data_axes) == 2 and table_axes
    names = [t for ax in table_axes for t in ax.texts]
    assert len(names) == 36
    figure_box = fig.bbox
    for text in names:
        box = text.get_window_extent(renderer)
        assert figure_box.x0 <= box.x0 and box.x1 <= figure_box.x1 + 1 and figure_box.y0 <= box.y0 and box.y1 <= figure_box.y1 + 1, text.get_text()
        for ax in data_axes:
            assert not _overlap(box, ax.get_window_extent(renderer)), text.get_text()
    # numbered, shortened, in order; each a parameter's leading term
    for j, text in enumerate(names):
        label = text.get_text()
        assert label.lstrip().startswith(f"{j + 1}:") and len(label) < 60
    # the error axes: the relative parameter error over time, in the base parameters
    err_ax = data_axes[0]
    assert "base parameters" in err_ax.get_title()
    total = np.linalg.norm(run.theta_hat - run.theta_true, axis=1) / np.linalg.norm(run.theta_true)
    thick = max(err_ax.lines, key=lambda line: line.get_linewidth())
    np.testing.assert_allclose(thick.get_ydata(), total, rtol=1e-12)
    assert len(err_ax.lines) == 36 + 1
    assert total[0] == pytest.approx(0.3, rel=1e-9)  # the model starts 30 % off


def test_a_standard_parameter_run_says_so(ur5_runs):
    run = ur5_runs["standard"]
    assert run.theta_hat.shape[1] == 60
    assert plots.parameter_basis(run) == "standard"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plots.plot_parameters(run)
    err_ax, est_ax = [ax for ax in fig.axes if ax.axison][:2]
    # the estimates are in standard parameters, and say so ...
    assert "standard parameters" in est_ax.get_title() and "no motion identifies" in est_ax.get_title()
    # ... and the error is read in the identifiable combinations, B (theta^ - theta)
    assert "base parameters" in err_ax.get_title()
    b = np.asarray(run.info["identifiable"]["map"])
    assert b.shape == (36, 60)
    total = np.linalg.norm((run.theta_hat - run.theta_true) @ b.T, axis=1) / np.linalg.norm(b @ run.theta_true)
    thick = max(err_ax.lines, key=lambda line: line.get_linewidth())
    np.testing.assert_allclose(thick.get_ydata(), total, rtol=1e-12)
    m = run.metrics
    assert m["parameter_error_base_relative"] == pytest.approx(total[-1], rel=1e-9)
    assert m["parameter_error_base"] < m["parameter_error"]


def test_every_plot_function_returns_a_figure_and_saves_on_request(kco89_run, tmp_path):
    backend = matplotlib.get_backend()
    run = kco89_run
    two = {"a": run, "b": adaptarm.simulate(adaptarm.scenarios.load("kco89").with_values({"adaptation.gamma": 0.1}))}
    calls = {
        "plot_run": lambda p: plots.plot_run(run, p),
        "plot_positions": lambda p: plots.plot_positions(run, p),
        "plot_position_errors": lambda p: plots.plot_position_errors(run, p),
        "plot_velocity_errors": lambda p: plots.plot_velocity_errors(run, p),
        "plot_torques": lambda p: plots.plot_torques(run, p),
        "plot_parameters": lambda p: plots.plot_parameters(run, p),
        "plot_certificate": lambda p: plots.plot_certificate(run, p),
        "plot_error_norm": lambda p: plots.plot_error_norm(two, p),
        "plot_compare": lambda p: plots.plot_compare(two, p),
        "plot_joints": lambda p: plots.plot_joints(two, {k: r.tau for k, r in two.items()}, "torques", "tau", path=p),
    }
    expected = {n for n in plots.__all__ if n.startswith("plot_")}
    if importlib.util.find_spec("pandas") and importlib.util.find_spec("pyarrow"):
        # a sweep's table (adaptarm.sweep), with a row of runs that diverge
        short = adaptarm.scenarios.load("kco89").with_values({"duration": 0.6, "output.metrics_after": 0.3})
        table = adaptarm.sweep(short, grid={"controller.lambda": [10, 30], "adaptation.gamma": [0.1, 0.3, 1000.0]}, progress=False)
        calls.update(
            {
                "plot_sweep_lines": lambda p: plots.plot_sweep_lines(table, "adaptation.gamma", path=p),
                "plot_sweep_heatmap": lambda p: plots.plot_sweep_heatmap(table, "controller.lambda", "adaptation.gamma", path=p),
                "plot_sweep_histogram": lambda p: plots.plot_sweep_histogram(table, path=p),
                "plot_sweep_scatter": lambda p: plots.plot_sweep_scatter(table, ["controller.lambda", "adaptation.gamma"], path=p),
            }
        )
    else:
        expected = {n for n in expected if not n.startswith("plot_sweep_")}
    assert set(calls) == expected
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, call in calls.items():
            path = tmp_path / f"{name}.png"
            fig = call(path)
            assert isinstance(fig, Figure) and fig.axes, name
            assert path.read_bytes()[:4] == b"\x89PNG", name
    assert isinstance(plots.plot_torques(run), Figure)  # without a path: nothing written
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{n}.png" for n in calls)
    # no backend switched, no pyplot figure left open
    assert matplotlib.get_backend() == backend
    import matplotlib.pyplot as plt

    assert plt.get_fignums() == []


def test_plot_certificate_of_a_run_without_one_raises(kco89_run):
    run = adaptarm.simulate(adaptarm.scenarios.load("kco89").with_values({"output.monitors": False}))
    with pytest.raises(ValueError, match="no certificate"):
        plots.plot_certificate(run)


def _norms(run):
    return np.linalg.norm(run.q - run.q_ref, axis=1)


def test_the_error_norm_plot_scales_to_the_data_not_to_e0(ur5_runs, kco89_run):
    runs = dict(ur5_runs)
    for r in runs.values():
        assert _norms(r)[0] == 0.0  # e(0) = 0
    fig = plots.plot_error_norm(runs)
    lo, hi = fig.axes[0].get_ylim()
    late = min(float(_norms(r)[r.t >= 0.5].min()) for r in runs.values())
    peak = max(float(_norms(r).max()) for r in runs.values())
    assert lo == pytest.approx(0.5 * late) and hi == pytest.approx(2.0 * peak)
    assert lo > 1e-4
    # a run that converges to round-off is shown down to 12 decades below the peak, not to 0
    lo, hi = plots.plot_error_norm(kco89_run).axes[0].get_ylim()
    assert hi == pytest.approx(2.0 * _norms(kco89_run).max()) and lo == pytest.approx(hi * 1e-12)


def test_a_notebook_shows_the_figure():
    pytest.importorskip("IPython")
    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance()
    try:
        fig = plots.plot_run(adaptarm.simulate(adaptarm.scenarios.load("kco89")))
        data, _ = shell.display_formatter.format(fig)
        png = data["image/png"]
        assert (base64.b64decode(png) if isinstance(png, str) else png)[:4] == b"\x89PNG"
    finally:
        InteractiveShell.clear_instance()
