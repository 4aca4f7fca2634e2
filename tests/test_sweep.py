"""Sweeps (`adaptarm.sweep`, `adaptarm sweep`): grids, random draws and seeds; the table, its
Parquet and CSV files, plots and the best run; interruption and resuming; a changed base
scenario; the Ray backend on a local cluster, bit for bit the local one, with a worker that dies."""

from __future__ import annotations

import doctest
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import adaptarm
from adaptarm import plots, sweeps
from adaptarm.cli import main
from adaptarm.sweeps import Sweep, SweepError, parse_grid, parse_range

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

REPO = Path(__file__).resolve().parent.parent
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def short() -> adaptarm.Scenario:
    """The KCO89 case for 0.6 s (metrics after 0.3 s): a fraction of a millisecond a run."""
    return adaptarm.scenarios.load("kco89").with_values({"duration": 0.6, "output.metrics_after": 0.3})


@pytest.fixture(scope="module")
def noisy(short) -> adaptarm.Scenario:
    """Sampled at 1 kHz with seeded encoder noise: the seed changes the run."""
    return short.with_values({"sampling.mode": "sampled", "sensor.noise_std": 1e-4})


def metric_bytes(table, columns=None) -> dict[str, bytes]:
    cols = columns or sweeps.metric_columns(table) + ["stop_time"]
    return {c: np.asarray(table[c], dtype=float).tobytes() for c in cols}


# ---------------------------------------------------------------------------------------------
# the definition: grids, ranges, the product, draws, seeds


@pytest.mark.parametrize(
    "text, values, spacing",
    [
        ("controller.lambda=10,20,30", (10, 20, 30), "list"),
        ("controller.lambda=1.5, 2.5", (1.5, 2.5), "list"),
        ("sampling.integrator=rk4,dop853", ("rk4", "dop853"), "list"),
        ("controller.lambda=lin:0:1:5", (0.0, 0.25, 0.5, 0.75, 1.0), "lin"),
        ("sampling.substeps=lin:1:4:4", (1, 2, 3, 4), "lin"),
        ("controller.lambda=lin:1:3:1", (1,), "lin"),
        ("adaptation.gamma=log:1:100:3", (1.0, 10.0, 100.0), "log"),
        ("adaptation.gamma=log:0.01:1:5", (0.01, 0.0316227766017, 0.1, 0.316227766017, 1.0), "log"),
        ("controller.kd=[1,2],[3,4]", ((1, 2), (3, 4)), "list"),
        ("controller.kv=lin:[10,20]:[30,60]:3", ((10, 20), (20, 40), (30, 60)), "lin"),
        ("controller.kp[1]=100,200", (100, 200), "list"),
        ("controller.lambda=5,lin:10:30:3", (5, 10, 20, 30), "list"),
    ],
)
def test_grids_parse_lists_ranges_and_vectors(text, values, spacing):
    axis = parse_grid(text)
    assert axis.path == text.split("=")[0]
    assert axis.values == values
    assert [type(v) for v in axis.values] == [type(v) for v in values]
    assert axis.spacing == spacing


@pytest.mark.parametrize(
    "text, named",
    [
        ("controller.lambda", "FIELD=VALUES"),
        ("controller.lambda=", "no values"),
        ("controller.lambda=1,,2", "empty value"),
        ("controller.lambda=lin:1:x:5", "STOP 'x' is not a number"),
        ("controller.lambda=lin:1:5", "'lin:1:5' has 2 parts"),
        ("controller.lambda=lin:1:5:0", "COUNT '0' is not a whole number"),
        ("controller.lambda=lin:1:5:2.5", "COUNT '2.5'"),
        ("controller.lambda=log:0:1:3", "START and STOP > 0"),
        ("controller.kd=lin:[1,2]:3:3", "not the same shape"),
        ("controller.kd=lin:[1,2]:[3,4,5]:3", "not the same shape"),
        ("3x.lambda=1,2", "'3x.lambda' is not a field path"),
        ("controller.kp[a]=1", "is not a field path"),
    ],
)
def test_bad_grids_name_the_token(text, named):
    with pytest.raises(SweepError) as info:
        parse_grid(text)
    assert named in str(info.value)
    assert text in str(info.value)
    assert isinstance(info.value, ValueError)


def test_ranges_parse_and_bad_ones_name_the_token():
    r = parse_range("controller.kv=uniform:[10,20]:[30,40]")
    assert (r.distribution, r.low, r.high) == ("uniform", (10.0, 20.0), (30.0, 40.0))
    for text, named in [
        ("adaptation.gamma=normal:0:1", "unknown distribution 'normal'; allowed: uniform, loguniform"),
        ("adaptation.gamma=uniform:2:1", "HIGH '1' is below LOW '2'"),
        ("adaptation.gamma=loguniform:0:1", "loguniform needs LOW > 0"),
        ("adaptation.gamma=uniform:x:1", "LOW 'x' is not a number"),
        ("adaptation.gamma=uniform:1", "1 parts after 'uniform'"),
        ("adaptation.gamma", "FIELD=uniform:LOW:HIGH"),
    ]:
        with pytest.raises(SweepError, match=named):
            parse_range(text)


def test_two_grids_form_a_product_first_slowest(short):
    sw = Sweep.define(short, ["controller.lambda=10,20,30", "adaptation.gamma=0.1,0.2"])
    points = sw.build()
    assert len(points) == 6
    assert [(p.columns["controller.lambda"], p.columns["adaptation.gamma"]) for p in points] == [
        (10, 0.1), (10, 0.2), (20, 0.1), (20, 0.2), (30, 0.1), (30, 0.2)
    ]
    for p in points:
        assert p.scenario.get("controller.lambda") == p.columns["controller.lambda"]
        assert p.scenario.get("adaptation.gamma") == p.columns["adaptation.gamma"]
    assert len({p.id for p in points}) == 6
    # the identity is the hash of the scenario's TOML: the same point, the same id, in another sweep too
    assert points[2].id == sweeps.run_identity(short.with_values({"controller.lambda": 20, "adaptation.gamma": 0.1}).to_toml())
    assert Sweep.define(short, {"controller.lambda": [20], "adaptation.gamma": [0.1]}).build()[0].id == points[2].id


def test_one_element_of_a_vector_field_keeps_the_others(short):
    points = Sweep.define(short, {"controller.kp[1]": [100, 200], "controller.kp[0]": "lin:300:500:2"}).build()
    assert [p.scenario.get("controller.kp") for p in points] == [[300.0, 100.0], [500.0, 100.0], [300.0, 200.0], [500.0, 200.0]]
    with pytest.raises(SweepError, match="base scenario's adaptation.gamma is 0.2, not a list"):
        Sweep.define(short, {"adaptation.gamma[1]": [0.1]}).build()
    with pytest.raises(SweepError, match="has 2 elements, no element 5"):
        Sweep.define(short, {"controller.kp[5]": [1.0]}).build()


def test_random_draws_are_reproducible_by_seed_and_within_their_ranges(short):
    ranges = {"controller.lambda": "loguniform:5:50", "controller.kv": "uniform:[30,50]:[50,70]"}
    a = Sweep.define(short, random=40, ranges=ranges, seed=3).build()
    b = Sweep.define(short, random=40, ranges=ranges, seed=3).build()
    c = Sweep.define(short, random=40, ranges=ranges, seed=4).build()
    assert [p.columns for p in a] == [p.columns for p in b]
    assert [p.id for p in a] == [p.id for p in b]
    assert [p.columns for p in a] != [p.columns for p in c]
    lam = np.array([p.columns["controller.lambda"] for p in a])
    kv = np.array([[p.columns["controller.kv[0]"], p.columns["controller.kv[1]"]] for p in a])
    assert np.all((lam >= 5) & (lam <= 50)) and lam.min() < 10 < 25 < lam.max()  # spread over the decade
    assert np.all((kv[:, 0] >= 30) & (kv[:, 0] <= 50) & (kv[:, 1] >= 50) & (kv[:, 1] <= 70))
    assert not np.array_equal(kv[:, 0] - 30, kv[:, 1] - 50)  # each element drawn on its own
    assert a[5].scenario.get("controller.lambda") == lam[5]
    # with a grid: the same draws at every grid point
    g = Sweep.define(short, {"adaptation.gamma": [0.1, 0.2]}, random=5, ranges=ranges, seed=3).build()
    first, second = [p.columns["controller.lambda"] for p in g[:5]], [p.columns["controller.lambda"] for p in g[5:]]
    assert first == second == list(lam[:5])


def test_seeds_repeat_each_point(noisy):
    points = Sweep.define(noisy, {"controller.lambda": [10, 20]}, seeds=3).build()
    assert [(p.columns["controller.lambda"], p.columns["seed"]) for p in points] == [(10, 0), (10, 1), (10, 2), (20, 0), (20, 1), (20, 2)]
    assert [p.scenario.seed for p in points] == [0, 1, 2, 0, 1, 2]
    table = adaptarm.sweep(noisy, grid={"controller.lambda": [10, 20]}, seeds=3, progress=False)
    assert list(table["seed"]) == [0, 1, 2, 0, 1, 2]
    # the noise is real: the seeds give different runs of one point
    assert table["rms_error_after[0]"].iloc[:3].nunique() == 3
    # without --seeds the file's seed stays
    assert Sweep.define(noisy.with_values({"seed": 7}), {"controller.lambda": [10]}).build()[0].columns["seed"] == 7


def test_definition_mistakes(short):
    for kwargs, named in [
        ({"grid": ["controller.lambda=1,2"], "ranges": ["controller.lambda=uniform:1:2"], "random": 3}, "swept twice: by grid 'controller.lambda' and by range"),
        ({"grid": ["controller.kp=[1,2]", "controller.kp[1]=3"]}, "'controller.kp[1]' is swept twice"),
        ({"grid": ["controller.kp[1]=3", "controller.kp=[1,2]"]}, "'controller.kp' is swept twice"),
        ({"grid": ["seed=1,2"], "seeds": 2}, "by seeds"),
        ({"random": 5}, "no ranges to draw from"),
        ({"ranges": ["adaptation.gamma=uniform:0.1:1"]}, "give the number of draws"),
        ({"seeds": 0}, "seeds must be a whole number >= 1"),
    ]:
        with pytest.raises(SweepError, match=named.replace("[", r"\[").replace("]", r"\]")):
            Sweep.define(short, **kwargs)
    with pytest.raises(SweepError) as info:
        Sweep.define(short, {"controller.lamda": [1, 2]}).build()
    assert "2 of 2 sweep points are not valid scenarios" in str(info.value)
    assert "controller.lamda: given 1 (an unknown field)" in str(info.value)
    with pytest.raises(SweepError, match=r"3 of 5 sweep points .*\(controller.lambda = -1, seed = 0\)"):
        Sweep.define(short, {"controller.lambda": [-1, 0, -3, 1, 2]}).build()


# ---------------------------------------------------------------------------------------------
# the table, its files, the plots, the best run


@pytest.fixture(scope="module")
def folder_sweep(tmp_path_factory, short):
    """Two grids with a row of diverging runs, into a folder."""
    out = tmp_path_factory.mktemp("sweep") / "two"
    outcome = sweeps.Outcome()
    table = adaptarm.sweep(
        short, grid={"controller.lambda": "log:5:80:3", "adaptation.gamma": [0.05, 0.3, 1000.0]}, folder=out, progress=False, outcome=outcome
    )
    return out, table, outcome


def test_the_table_has_one_row_a_run_and_every_metric(folder_sweep, short):
    _, table, _ = folder_sweep
    assert len(table) == 9
    cols = list(table.columns)
    assert cols[:8] == ["run", "id", "controller.lambda", "adaptation.gamma", "seed", "status", "stop_reason", "stop_time"]
    assert cols[-2:] == ["certificate", "certificate_failed"]
    assert list(table["run"]) == list(range(9))
    for name in ["rms_error_after", "peak_error_after", "settling_time", "torque_peak", "rms_velocity_error", "parameter_error_each"]:
        assert name in cols and f"{name}[0]" in cols
    assert "parameter_error_relative" in cols and "options" not in cols
    # each row is its run: against the point run alone
    row = table.iloc[4]
    run = adaptarm.simulate(short.with_values({"controller.lambda": row["controller.lambda"], "adaptation.gamma": row["adaptation.gamma"]}))
    for name, value in run.metrics.items():
        if isinstance(value, list):
            for i, v in enumerate(value):
                assert row[f"{name}[{i}]"] == (np.inf if v is None else v), (name, i)
            assert row[name] == max(np.inf if v is None else v for v in value)
        elif name != "options":
            assert row[name] == value
    assert row["status"] == "completed" and pd.isna(row["stop_reason"]) and np.isnan(row["stop_time"])
    assert row["certificate"] == "held"
    # the diverging runs are rows too
    stopped = table[table["adaptation.gamma"] == 1000.0]
    assert list(stopped["status"]) == ["stopped"] * 3 and list(stopped["stop_reason"]) == ["diverged"] * 3
    assert (stopped["stop_time"] > 0).all() and (stopped["stop_time"] < 0.3).all()
    assert stopped["peak_error_after"].isna().all()  # stopped before the metrics window
    assert (stopped["certificate"] == "failed").all()


def test_parquet_and_csv_hold_the_table(folder_sweep):
    out, table, _ = folder_sweep
    parquet = pd.read_parquet(out / "results.parquet")
    csv = pd.read_csv(out / "results.csv")
    pd.testing.assert_frame_equal(parquet, table)
    pd.testing.assert_frame_equal(csv, parquet, check_dtype=False)
    assert metric_bytes(csv) == metric_bytes(parquet)  # every float exactly
    pd.testing.assert_frame_equal(sweeps.load_table(out), table)
    pd.testing.assert_frame_equal(sweeps.load_table(out / "results.csv"), table, check_dtype=False)
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["adaptarm"] == adaptarm.__version__ and meta["grid"][0]["spacing"] == "log"
    assert adaptarm.Scenario.from_toml((out / "base.toml").read_text()) == adaptarm.Scenario.from_toml(meta["base_toml"])


def test_the_best_run_is_reported_and_saved(folder_sweep, short):
    out, table, outcome = folder_sweep
    completed = table[table["status"] == "completed"]
    best = completed.loc[completed["peak_error_after"].idxmin()]
    assert outcome.best["run"] == best["run"]
    report = (out / "report.md").read_text()
    assert f"run {best['run']} (id {best['id']})" in report
    assert "By peak_error_after (the largest over the joints), smaller is better" in report
    assert "Runs: 9, 6 completed, 3 stopped (diverged)" in report
    assert report == outcome.report
    run = adaptarm.load_run(out / "best.npz")
    for i in range(2):
        assert run.metrics["peak_error_after"][i] == best[f"peak_error_after[{i}]"]  # the same run, bit for bit
    saved = adaptarm.Scenario.from_toml((out / "best.toml").read_text())
    assert saved.get("controller.lambda") == best["controller.lambda"] and saved.get("adaptation.gamma") == best["adaptation.gamma"]
    # another metric, and a metric that is not a column
    by_joint = sweeps.best_run(table, "rms_error_after[1]")
    assert by_joint["rms_error_after[1]"] == completed["rms_error_after[1]"].min()
    assert sweeps.best_run(table, "torque_peak", maximize=True)["torque_peak"] == completed["torque_peak"].max()
    with pytest.raises(SweepError, match="unknown metric 'nope'; the table has: motion_size, parameter_error, "):
        sweeps.best_run(table, "nope")


def test_the_sweep_figures_are_written(folder_sweep, tmp_path, short):
    out, table, outcome = folder_sweep
    heatmap = out / "heatmap_controller.lambda_adaptation.gamma.png"
    assert heatmap in outcome.files and heatmap.read_bytes()[:8] == PNG
    assert not list(out.glob("lines_*.png"))  # two fields: the heatmap
    one = adaptarm.sweep(short, grid={"controller.lambda": "log:5:80:4"}, seeds=2, folder=tmp_path / "one", progress=False)
    assert (tmp_path / "one" / "lines_controller.lambda.png").read_bytes()[:8] == PNG
    drawn = adaptarm.sweep(short, random=12, ranges={"adaptation.gamma": "loguniform:0.02:0.5"}, folder=tmp_path / "random", progress=False)
    for name in ("histogram_peak_error_after.png", "scatter_peak_error_after.png"):
        assert (tmp_path / "random" / name).read_bytes()[:8] == PNG
    # each plot function returns its Figure, and saves it when given a path
    from matplotlib.figure import Figure

    for fig in (
        plots.plot_sweep_lines(one, "controller.lambda", "rms_error_after", tmp_path / "l.png"),
        plots.plot_sweep_heatmap(table, "controller.lambda", "adaptation.gamma", "torque_peak", tmp_path / "h.png", reduce="min"),
        plots.plot_sweep_histogram(drawn, "rms_error_after", tmp_path / "d.png"),
        plots.plot_sweep_scatter(drawn, ["adaptation.gamma"], "rms_error_after", tmp_path / "s.png", log_fields=["adaptation.gamma"]),
    ):
        assert isinstance(fig, Figure) and len(fig.axes) >= 1
    for name in "lhds":
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == PNG
    assert isinstance(plots.plot_sweep_lines(table, "adaptation.gamma"), Figure)  # no path: nothing written
    with pytest.raises(ValueError, match="reduce must be"):
        plots.plot_sweep_heatmap(table, "controller.lambda", "adaptation.gamma", reduce="median")


def test_without_a_folder_nothing_is_written_and_duplicates_run_once(short, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    outcome = sweeps.Outcome()
    table = adaptarm.sweep(short, grid={"controller.lambda": [10, 10, 20]}, progress=False, outcome=outcome)
    assert len(table) == 3 and outcome.ran == 2 and list(tmp_path.iterdir()) == []
    assert table.iloc[0]["id"] == table.iloc[1]["id"]
    assert metric_bytes(table.iloc[[0]]) == metric_bytes(table.iloc[[1]])


# ---------------------------------------------------------------------------------------------
# interruption and resuming


def test_an_interrupted_sweep_keeps_its_chunks_and_resumes_with_the_missing_runs(short, tmp_path):
    grid = {"controller.lambda": "lin:5:50:4", "adaptation.gamma": "log:0.05:0.5:3"}  # 12 runs
    out = tmp_path / "resume"
    seen: list[tuple[int, int]] = []

    def stop_after_the_first_chunk(done: int, total: int) -> None:
        """Ctrl-C as soon as the first chunk is kept."""
        seen.append((done, total))
        if list((out / "chunks").glob("chunk-*.parquet")):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt) as info:
        adaptarm.sweep(short, grid=grid, folder=out, chunk=4, progress=stop_after_the_first_chunk, plots=False)
    chunks = sorted((out / "chunks").glob("chunk-*.parquet"))
    assert seen[-1][1] == 12 and 4 < seen[-1][0] <= 8  # stopped within the second chunk
    partial = info.value.table
    # the first chunk, and (in a file of their own) those of the second chunk's runs that had
    # finished when the callback raised: at least one, since it raised at a report of done > 4
    kept = list(partial["run"])
    assert kept[:4] == [0, 1, 2, 3] and 4 < len(kept) <= 8 and set(kept[4:]) <= {4, 5, 6, 7} and len(chunks) == 2
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), partial)
    stamp = {c: (c.stat().st_mtime_ns, c.read_bytes()) for c in chunks}
    # the same call again runs only the missing runs
    seen.clear()
    outcome = sweeps.Outcome()
    table = adaptarm.sweep(short, grid=grid, folder=out, chunk=4, progress=lambda d, t: seen.append((d, t)), outcome=outcome, plots=False)
    assert (outcome.resumed, outcome.ran, outcome.total) == (len(kept), 12 - len(kept), 12)
    assert seen[0][0] > len(kept) and seen[-1] == (12, 12)
    assert {c: (c.stat().st_mtime_ns, c.read_bytes()) for c in chunks} == stamp  # untouched
    assert len(list((out / "chunks").glob("chunk-*.parquet"))) == 2 + -(-(12 - len(kept)) // 4)  # the missing runs in chunks of 4
    assert f"{len(kept)} found in the folder, {12 - len(kept)} run now" in outcome.report
    # and the result is the sweep run in one go
    whole = adaptarm.sweep(short, grid=grid, progress=False, plots=False)
    pd.testing.assert_frame_equal(table, whole)
    # a third call runs nothing
    again = sweeps.Outcome()
    adaptarm.sweep(short, grid=grid, folder=out, progress=False, plots=False, outcome=again)
    assert (again.resumed, again.ran) == (12, 0)


def test_a_grown_grid_reuses_the_runs_it_shares(short, tmp_path):
    out = tmp_path / "grow"
    adaptarm.sweep(short, grid={"controller.lambda": [10, 20]}, folder=out, progress=False, plots=False)
    outcome = sweeps.Outcome()
    table = adaptarm.sweep(short, grid={"controller.lambda": [10, 20, 30]}, folder=out, progress=False, plots=False, outcome=outcome)
    assert (outcome.resumed, outcome.ran) == (2, 1) and len(table) == 3
    smaller = adaptarm.sweep(short, grid={"controller.lambda": [30]}, folder=out, progress=False, plots=False)
    assert list(smaller["controller.lambda"]) == [30] and list(smaller["run"]) == [0]


def test_a_changed_base_scenario_is_refused_until_restart(short, tmp_path, capsys):
    out = tmp_path / "changed"
    adaptarm.sweep(short, grid={"controller.lambda": [10, 20]}, folder=out, progress=False, plots=False)
    changed = short.with_values({"controller.kp": [300.0, 900.0]})
    with pytest.raises(SweepError) as info:
        adaptarm.sweep(changed, grid={"controller.lambda": [10, 20]}, folder=out, progress=False, plots=False)
    message = str(info.value)
    assert "holds a sweep of another base scenario" in message
    assert "controller.kp: [400.0, 900.0] -> [300.0, 900.0]" in message
    assert "--restart" in message and "--out" in message
    outcome = sweeps.Outcome()
    table = adaptarm.sweep(changed, grid={"controller.lambda": [10, 20]}, folder=out, progress=False, plots=False, restart=True, outcome=outcome)
    assert (outcome.resumed, outcome.ran) == (0, 2) and len(list((out / "chunks").glob("*.parquet"))) == 1
    assert table.iloc[0]["id"] == sweeps.run_identity(changed.with_values({"controller.lambda": 10}).to_toml())
    # the command line says so with status 2
    (tmp_path / "base.toml").write_text(short.to_toml())
    args = ["sweep", str(tmp_path / "base.toml"), "--grid", "controller.lambda=10,20", "--out", str(out), "-q", "--no-plots"]
    assert main(args) == 2
    assert "holds a sweep of another base scenario; changed: controller.kp" in capsys.readouterr().err
    assert main([*args, "--restart"]) == 0


# ---------------------------------------------------------------------------------------------
# the command line


def test_adaptarm_sweep_writes_the_folder(tmp_path, capsys, short):
    (tmp_path / "s.toml").write_text(short.to_toml())
    out = tmp_path / "out"
    status = main(
        ["sweep", str(tmp_path / "s.toml"), "--grid", "controller.lambda=log:5:80:3", "--grid", "controller.kv=[40,60],[60,90]", "--out", str(out), "-q", "--metric", "rms_error_after"]
    )
    text = capsys.readouterr().out
    assert status == 0
    assert text.startswith(f"sweep of kco89: 6 runs into {out}, local backend\n  controller.lambda = 5, 20, 80 (log spaced)\n  controller.kv = [40, 60], [60, 90]\n")
    assert "By rms_error_after (the largest over the joints), smaller is better" in text
    table = sweeps.load_table(out)
    assert len(table) == 6 and {"controller.kv[0]", "controller.kv[1]"} <= set(table.columns)
    best = table.loc[table["rms_error_after"].idxmin()]
    assert f"run {best['run']} (id {best['id']})" in text
    for name in ("results.parquet", "results.csv", "report.md", "best.npz", "best.toml", "sweep.json", "base.toml", "heatmap_controller.lambda_controller.kv_0.png"):
        assert (out / name).is_file(), name
    assert "wrote: " in text


def test_adaptarm_sweep_usage_errors_exit_2(tmp_path, capsys):
    base = ["sweep", "kco89", "--out", str(tmp_path / "x"), "-q"]
    for extra, named in [
        (["--grid", "controller.lambda=lin:1:x:5"], "'x'"),
        (["--grid", "controller.lamda=1,2"], "controller.lamda: given 1 (an unknown field)"),
        (["--random", "3"], "no ranges to draw from"),
        (["--random", "3", "--range", "adaptation.gamma=normal:0:1"], "unknown distribution 'normal'"),
        (["--grid", "controller.lambda=10", "--address", "ray://localhost:10001"], "--address is for the Ray backend"),
        (["--grid", "controller.lambda=10", "--chunk", "0"], "chunk must be a whole number >= 1"),
        (["--set", "controller.lambda=-1"], "controller.lambda"),
    ]:
        assert main(base + extra) == 2, extra
        assert named in capsys.readouterr().err, extra
    assert not (tmp_path / "x").exists()
    # an unknown metric is found with the first chunk; what ran is kept
    assert main(["sweep", "kco89", "--set", "duration=0.6", "--grid", "controller.lambda=10,20", "--out", str(tmp_path / "m"), "-q", "--metric", "nope"]) == 2
    assert "unknown metric 'nope'; the runs have: motion_size, parameter_error, " in capsys.readouterr().err
    assert len(list((tmp_path / "m" / "chunks").glob("*.parquet"))) == 1


def test_adaptarm_sweep_dry_run_and_no_completed_run(tmp_path, capsys):
    assert main(["sweep", "kco89", "--grid", "controller.lambda=10,20", "--seeds", "3", "--dry-run", "--out", str(tmp_path / "d")]) == 0
    assert "sweep of kco89: 6 runs" in capsys.readouterr().out and not (tmp_path / "d").exists()
    # every run diverges: the table says so and the status is 1
    assert main(["sweep", "kco89", "--set", "duration=0.3", "--set", "output.metrics_after=0.1", "--grid", "adaptation.gamma=1000,2000", "--out", str(tmp_path / "bad"), "-q"]) == 1
    out = capsys.readouterr().out
    assert "No completed run has a finite peak_error_after" in out
    assert list(sweeps.load_table(tmp_path / "bad")["status"]) == ["stopped", "stopped"]


def test_ctrl_c_during_adaptarm_sweep_keeps_the_finished_chunks_and_the_same_command_resumes(tmp_path):
    # 200 runs of the KCO89 case for 10 s (every 100th row logged): about a second on two cores
    scenario = adaptarm.scenarios.load("kco89").with_values({"duration": 10.0, "output.monitors": False, "output.decimation": 100})
    (tmp_path / "long.toml").write_text(scenario.to_toml())
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "adaptarm", "sweep", str(tmp_path / "long.toml"), "--grid", "controller.lambda=lin:10:50:20", "--seeds", "10", "--chunk", "10", "--out", str(out), "--no-plots"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    seen = []
    while not seen or "runs done" not in seen[-1] or seen[-1].split("/")[0].split()[-1] == "0":
        seen.append(proc.stderr.readline())
        assert seen[-1] and len(seen) < 200, seen
    while not list((out / "chunks").glob("chunk-*.parquet")):
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "adaptarm sweep: interrupted;" in err and "the same command again runs only the" in err
    chunks = sorted((out / "chunks").glob("chunk-*.parquet"))
    kept = sum(len(pd.read_parquet(c)) for c in chunks)
    assert 0 < kept < 200
    assert len(pd.read_parquet(out / "results.parquet")) == kept
    stamp = {c: c.stat().st_mtime_ns for c in chunks}
    again = subprocess.run(cmd + ["-q"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"resumed: {kept} runs were already in {out}, {200 - kept} run now" in again.stdout
    assert {c: c.stat().st_mtime_ns for c in chunks} == stamp
    table = sweeps.load_table(out)
    assert len(table) == 200 and (table["status"] == "completed").all() and list(table["run"]) == list(range(200))


def test_adaptarm_sweep_into_a_closed_pipe(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "adaptarm", "sweep", "kco89", "--set", "duration=0.5", "--grid", "controller.lambda=10,20", "--out", str(tmp_path), "-q", "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err
    assert (tmp_path / "report.md").is_file()


def test_the_module_examples_run():
    result = doctest.testmod(sweeps, extraglobs={"adaptarm": adaptarm, "np": np}, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 8
    for name in sweeps.__all__:
        assert (getattr(sweeps, name).__doc__ or "").strip(), name


# ---------------------------------------------------------------------------------------------
# Ray: a local cluster of two CPUs


@pytest.fixture(scope="module")
def ray_cluster():
    """A Ray instance of two CPUs on this machine, its node on the loopback address so that all
    its traffic stays on 127.0.0.1 (Ray's single-machine switch, read when Ray is imported and
    inherited by the processes it starts), and no usage statistics sent anywhere."""
    switches = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}
    before = {k: os.environ.get(k) for k in switches}
    os.environ.update(switches)
    ray = pytest.importorskip("ray")
    from ray._private import ray_constants

    ray_constants.ENABLE_RAY_CLUSTER = False  # if ray was imported before the switch was set
    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, object_store_memory=150 * 2**20)
    assert ray.nodes()[0]["NodeManagerAddress"] == "127.0.0.1"
    yield ray
    ray.shutdown()
    for k, v in before.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(scope="module")
def ray_case(noisy):
    """A grid with a diverging row, random draws and noise seeds: 3 x 3 x 2 = 18 runs."""
    return {
        "scenario": noisy,
        "grid": {"adaptation.gamma": [0.1, 0.3, 1000.0]},
        "random": 3,
        "ranges": {"controller.lambda": "loguniform:5:50"},
        "seeds": 2,
    }


def test_ray_gives_the_local_table_bit_for_bit(ray_cluster, ray_case, tmp_path):
    local = adaptarm.sweep(**ray_case, progress=False)
    assert len(local) == 18 and (local["status"] == "stopped").sum() == 6
    outcome = sweeps.Outcome()
    remote = adaptarm.sweep(**ray_case, backend=sweeps.RayBackend(chunk=4), folder=tmp_path / "ray", progress=False, outcome=outcome)
    assert outcome.ran == 18 and len(list((tmp_path / "ray" / "chunks").glob("*.parquet"))) == 5
    pd.testing.assert_frame_equal(remote, local)
    assert metric_bytes(remote) == metric_bytes(local)
    assert (tmp_path / "ray" / "best.npz").is_file()
    # backend="ray" joins the running cluster (and leaves it running)
    again = adaptarm.sweep(**ray_case, backend="ray", chunk=7, progress=False)
    assert metric_bytes(again) == metric_bytes(local)
    assert ray_cluster.is_initialized()


def test_a_ray_worker_that_dies_has_its_chunk_run_again(ray_cluster, ray_case, tmp_path):
    points = Sweep.define(ray_case["scenario"], ray_case["grid"], random=ray_case["random"], ranges=ray_case["ranges"], seeds=ray_case["seeds"]).build()
    second = points[6].id  # the first run of the second chunk of six
    marker, attempts = tmp_path / "killed", tmp_path / "attempts"

    def dies_once(texts, base_dir, second=second, marker=str(marker), attempts=str(attempts)):
        """`run_chunk`, except that the first attempt at the second chunk kills its own worker."""
        import os as _os

        from adaptarm.sweeps import run_chunk, run_identity

        first = run_identity(texts[0])
        with open(attempts, "a") as f:
            f.write(f"{_os.getpid()} {first}\n")
        if first == second:
            try:
                _os.close(_os.open(marker, _os.O_CREAT | _os.O_EXCL | _os.O_WRONLY))
            except FileExistsError:
                pass
            else:
                _os.kill(_os.getpid(), signal.SIGKILL)
        return run_chunk(texts, base_dir)

    local = adaptarm.sweep(**ray_case, progress=False)
    remote = adaptarm.sweep(**ray_case, backend=sweeps.RayBackend(chunk=6, chunk_function=dies_once, max_retries=2), progress=False)
    assert marker.exists()
    lines = [line.split() for line in attempts.read_text().splitlines()]
    assert len(lines) == 4  # three chunks, one of them twice
    pids = [pid for pid, first in lines if first == second]
    assert len(pids) == 2 and pids[0] != pids[1]  # run again, by another worker process
    pd.testing.assert_frame_equal(remote, local)
    assert metric_bytes(remote) == metric_bytes(local)


def test_a_ray_task_that_keeps_failing_is_a_backend_error(ray_cluster, short):
    def fails(texts, base_dir):
        raise RuntimeError("this chunk cannot run")

    with pytest.raises(sweeps.BackendError, match=r"(?s)a Ray task \(2 runs, the first [0-9a-f]{16}\) failed: .*RuntimeError: this chunk cannot run"):
        adaptarm.sweep(short, grid={"controller.lambda": [10, 20]}, backend=sweeps.RayBackend(chunk=2, chunk_function=fails), progress=False)


def test_adaptarm_sweep_backend_ray_on_the_running_cluster(ray_cluster, tmp_path, capsys, short):
    (tmp_path / "s.toml").write_text(short.to_toml())
    args = ["sweep", str(tmp_path / "s.toml"), "--grid", "controller.lambda=10,20,40", "-q", "--no-plots"]
    assert main([*args, "--out", str(tmp_path / "ray"), "--backend", "ray", "--chunk", "1"]) == 0
    assert "3 runs into" in capsys.readouterr().out and ray_cluster.is_initialized()
    assert main([*args, "--out", str(tmp_path / "local")]) == 0
    a, b = sweeps.load_table(tmp_path / "ray"), sweeps.load_table(tmp_path / "local")
    pd.testing.assert_frame_equal(a, b)


def test_the_readme_sweep_example_runs(tmp_path, monkeypatch):
    readme = (REPO / "README.md").read_text()
    section = readme.split("### Sweeps", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "kco89.toml").write_text((REPO / "scenarios" / "kco89.toml").read_text())
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    table = scope["table"]
    assert len(table) == 8 * 3 * 3 and (tmp_path / "out" / "tune" / "report.md").is_file()
    pd.testing.assert_frame_equal(sweeps.load_table(tmp_path / "out" / "tune"), table)


def test_a_changed_urdf_file_is_a_changed_base(tmp_path, robot_files):
    from sim_cases import panda_scenario

    urdf = tmp_path / "panda.urdf"
    urdf.write_text(robot_files["panda"].read_text())
    s = adaptarm.Scenario.from_dict(panda_scenario(urdf, "slotine_li", duration=0.05, output={"metrics_after": 0.0}))
    out = tmp_path / "panda"
    table = adaptarm.sweep(s, grid={"controller.lambda": [5, 10]}, folder=out, progress=False, plots=False)
    assert (table["status"] == "completed").all()
    urdf.write_text(urdf.read_text() + "<!-- edited -->\n")  # the scenario's text is the same, its robot file is not
    with pytest.raises(SweepError, match="another base scenario; changed: the URDF file the robot names"):
        adaptarm.sweep(s, grid={"controller.lambda": [5, 10]}, folder=out, progress=False, plots=False)
    # and the runs' identities change with it
    assert Sweep.define(s, {"controller.lambda": [5]}).build()[0].id != table.iloc[0]["id"]
