"""The simulation commands: `adaptarm reproduce kelly1989`, `adaptarm run FILE`, `adaptarm compare`,
and how every command behaves in a pipe."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import adaptarm
from adaptarm import kinds
from adaptarm.cli import main
from adaptarm.compare import derive_controller

REPO = Path(__file__).resolve().parent.parent
KCO89_FILE = REPO / "scenarios" / "kco89.toml"
FIGURES = [
    "fig5_desired_trajectory.png",
    "fig6_position_errors.png",
    "fig7_velocity_errors.png",
    "fig8_torques.png",
    "fig9_parameter_estimates.png",
]


def assert_png(path: Path) -> None:
    """A PNG with something drawn on it."""
    import matplotlib.image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = matplotlib.image.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 400
    assert img[..., :3].std() > 0.05, f"{path} looks blank"


def test_reproduce_kelly1989(tmp_path, capsys):
    out = tmp_path / "k"
    assert main(["reproduce", "kelly1989", "--out", str(out), "--quiet"]) == 0
    stdout = capsys.readouterr().out
    assert "the paper's facts and the certificate hold" in stdout
    assert "| q1_absolute |" in stdout and "did NOT hold" not in stdout
    for name in FIGURES + ["certificate.png"]:
        assert_png(out / name)
    assert "held" in (out / "certificate.txt").read_text()
    assert "RMS error" in (out / "metrics.md").read_text()
    report = (out / "report.md").read_text()
    assert report.count("* ok") == 4 and "FAIL" not in report
    assert (out / "scenario.toml").read_text() == KCO89_FILE.read_text()
    saved = adaptarm.load_run(out / "kelly1989.npz")
    fresh = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
    assert saved.q.tobytes() == fresh.q.tobytes()
    assert json.loads((out / "metrics.json").read_text()) == fresh.metrics


def test_reproduce_from_the_installed_package_in_an_empty_directory(tmp_path):
    """The scenario file ships with the package: no repository needed next to it."""
    out = subprocess.run(
        [sys.executable, "-m", "adaptarm", "reproduce", "kelly1989"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "out" / "kelly1989" / "fig9_parameter_estimates.png").is_file()


def test_run_a_scenario_file(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", str(KCO89_FILE), "--out", str(out), "--set", "controller.lambda=20", "-q"]) == 0
    stdout = capsys.readouterr().out
    assert "run 'kco89': completed" in stdout and "H1" in stdout
    run = adaptarm.load_run(out / "kco89.npz")
    assert adaptarm.Scenario.from_toml(run.scenario_toml).get("controller.lambda") == 20.0
    for name in ("positions", "position_errors", "velocity_errors", "torques", "parameter_estimates", "certificate"):
        assert_png(out / f"kco89_{name}.png")


def test_run_saves_where_the_scenario_says(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(KCO89_FILE), "--no-plots", "-q"]) == 0  # output.file = "out/kco89.npz"
    assert (tmp_path / "out" / "kco89.npz").is_file()
    assert not list((tmp_path / "out").glob("*.png"))


def test_run_that_diverges_saves_the_partial_run_and_exits_1(tmp_path, capsys):
    assert main(["run", str(KCO89_FILE), "--out", str(tmp_path), "--set", "adaptation.gamma=1000", "--no-plots", "-q"]) == 1
    assert "STOPPED EARLY" in capsys.readouterr().out
    run = adaptarm.load_run(tmp_path / "kco89.npz")
    assert run.status == "stopped" and run.stop_reason == "diverged" and len(run) > 10


def test_run_a_bad_scenario_exits_2_with_every_mistake(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(KCO89_FILE.read_text().replace("lambda = 30.0", "lambda = -30.0").replace("gamma = 0.2", "gamma = 'x'"))
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "controller.lambda" in err and "adaptation.gamma" in err and "2 mistakes" in err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2


def test_compare_controllers_on_the_kco89_case(tmp_path, capsys):
    chosen = ["slotine_li", "kco89", "computed_torque", "pd_gravity"]
    out = tmp_path / "c"
    rc = main(["compare", str(KCO89_FILE), "--controllers", ",".join(chosen), "--out", str(out), "--set", "slotine_li:controller.kd=[2.0, 1.0]", "-q"])
    assert rc == 0
    stdout = capsys.readouterr().out
    for k in chosen:
        assert f"| {k} | " in stdout
    assert "the same for every run (not in the table): status completed" in stdout
    assert "kd=[2.0, 1.0]" in stdout
    for name in ("position_errors", "velocity_errors", "torques", "error_norm"):
        assert_png(out / f"compare_{name}.png")
    runs = {k: adaptarm.load_run(out / f"{k}.npz") for k in chosen}
    assert adaptarm.Scenario.from_toml(runs["slotine_li"].scenario_toml).get("controller.kd") == [2.0, 1.0]
    assert runs["pd_gravity"].info["adaptation"] == "none"
    # the same case: one trajectory for all
    for r in runs.values():
        np.testing.assert_array_equal(r.q_ref, runs["kco89"].q_ref)
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == set(chosen)
    assert "| controller |" in (out / "compare.md").read_text()


def test_compare_rejects_unknown_controllers(tmp_path, capsys):
    assert main(["compare", str(KCO89_FILE), "--controllers", "slotine_li,lqr", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "lqr" in err and "pt01" in err and "or all" in err


@pytest.mark.parametrize("kind", kinds.controller_kinds())
def test_derived_gains_make_valid_scenarios_that_track(kind):
    s = adaptarm.scenarios.load("kco89")
    h = np.diag(s.model().mass_matrix([0.0, 1.745]))
    ctrl = derive_controller(kind, s.get("controller"), h)
    assert ctrl["kind"] == kind
    changes = {"controller": ctrl}
    if not kinds.is_adaptive(kind):
        changes.update({"adaptation": {"kind": "none"}, "initial.theta_hat": None})
    run = adaptarm.simulate(s.with_values(changes))
    assert max(run.metrics["peak_error_after"]) < 0.05, (kind, ctrl)


def test_ctrl_c_during_adaptarm_run_saves_the_partial_run(tmp_path):
    import signal

    # the KCO89 case for 20,000 s (several seconds of work), every 1000th row logged
    text = adaptarm.scenarios.load("kco89").with_values({"duration": 20000.0, "output.monitors": False, "output.decimation": 1000}).to_toml()
    (tmp_path / "long.toml").write_text(text)
    proc = subprocess.Popen(
        [sys.executable, "-m", "adaptarm", "run", str(tmp_path / "long.toml"), "--out", str(tmp_path / "out"), "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # the first progress line (after a second of running) says the run is under way
    assert proc.stderr is not None
    seen = []
    while not seen or "of the run done" not in seen[-1]:
        seen.append(proc.stderr.readline())
        assert seen[-1] and len(seen) < 50, seen
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted at t =" in err
    run = adaptarm.load_run(tmp_path / "out" / "kco89.npz")
    assert run.status == "stopped" and 0 < run.t.size < 20001


# ---------------------------------------------------------------------------------------------
# compare: fair gains, every kind, columns that separate the controllers


def _table(text: str) -> tuple[list[str], dict[str, list[str]]]:
    """The header and the rows (by controller) of the first Markdown table in `text`."""
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    cells = [[c.strip() for c in r.strip("|").split("|")] for r in rows]
    head, body = cells[0], [c for c in cells[2:]]
    return head, {c[0]: c for c in body}


def _controllers_of(out: Path, chosen) -> dict[str, dict]:
    return {k: adaptarm.Scenario.from_toml(adaptarm.load_run(out / f"{k}.npz").scenario_toml).get("controller") for k in chosen}


def _assert_fair_and_separating(out: Path, chosen, base_ctrl: dict) -> dict[str, list[str]]:
    ctrls = _controllers_of(out, chosen)
    assert {k: c["kind"] for k, c in ctrls.items()} == {k: k for k in chosen}
    pairs = 0
    for a in chosen:
        for b in chosen:
            for ga, gb in kinds.shared_gains(a, b).items():
                assert ctrls[a][ga] == ctrls[b][gb], (a, ga, b, gb)
                pairs += a != b
        # the file's own gains pass unchanged to every kind that shares them
        for ga, gb in kinds.shared_gains(a, base_ctrl["kind"]).items():
            assert ctrls[a][ga] == base_ctrl[gb], (a, ga)
    assert pairs >= 2
    head, rows = _table((out / "compare.md").read_text())
    assert head[0] == "controller" and head[-1] == "notes" and len(head) >= 5
    for j, column in enumerate(head[1:-1], start=1):
        assert len({r[j] for r in rows.values()}) > 1, f"column '{column}' is the same for every controller"
    assert any("after" in h for h in head), head
    return rows


def test_compare_all_on_the_kco89_case_is_fair_and_separates_the_controllers(tmp_path, capsys):
    out = tmp_path / "all"
    assert main(["compare", str(KCO89_FILE), "--controllers", "all", "--out", str(out), "--no-plots", "-q"]) == 0
    stdout = capsys.readouterr().out
    chosen = list(kinds.controller_kinds())
    assert "pt01" in chosen
    rows = _assert_fair_and_separating(out, chosen, adaptarm.scenarios.load("kco89").get("controller"))
    assert set(rows) == set(chosen)
    runs = {k: adaptarm.load_run(out / f"{k}.npz") for k in chosen}
    for k, r in runs.items():
        assert r.status == "completed" and r.info["controller"] == k
        assert (r.info["adaptation"] != "none") == kinds.is_adaptive(k)
    assert runs["pt01"].info["adaptation"] == "gradient"
    assert "What adaptation buys" in stdout and "slotine_li against passivity_based" in stdout


def test_compare_on_a_panda_case_gives_shared_gains_the_files_values(robot_files, tmp_path, capsys):
    from sim_cases import PANDA_KD, panda_scenario

    case = tmp_path / "panda.toml"
    case.write_text(adaptarm.Scenario.from_dict(panda_scenario(robot_files["panda"], "slotine_li")).to_toml())
    chosen = ["slotine_li", "passivity_based", "sadegh_horowitz", "pd_gravity", "pt01", "computed_torque"]
    out = tmp_path / "c"
    assert main(["compare", str(case), "--controllers", ",".join(chosen), "--out", str(out), "--no-plots", "-q"]) == 0
    stdout = capsys.readouterr().out
    _assert_fair_and_separating(out, chosen, {"kind": "slotine_li", "lambda": 10.0, "kd": PANDA_KD})
    ctrls = _controllers_of(out, chosen)
    assert ctrls["passivity_based"]["kd"] == PANDA_KD and ctrls["passivity_based"]["lambda"] == 10.0
    assert ctrls["sadegh_horowitz"]["kd"] == PANDA_KD
    assert ctrls["pd_gravity"]["kd"] == ctrls["pt01"]["kv"]
    # with the same gains, the table shows what adaptation buys on a model 30 % off
    a, b = (adaptarm.load_run(out / f"{k}.npz").metrics for k in ("slotine_li", "passivity_based"))
    ratio = max(a["rms_error_after"]) / max(b["rms_error_after"])
    assert ratio < 0.3, ratio
    assert f"is {ratio:.3g} x passivity_based's" in stdout


@pytest.mark.parametrize("base", ["slotine_li", "sadegh_horowitz", "kco89", "computed_torque", "pd_gravity", "passivity_based"])
def test_derived_gains_share_every_gain_of_the_same_role(base):
    from sim_cases import PANDA_CONTROLLERS

    base_ctrl = PANDA_CONTROLLERS[base][0]
    h = np.linspace(2.0, 0.01, 7)
    derived = {k: derive_controller(k, base_ctrl, h) for k in kinds.controller_kinds()}
    assert derived[base] == base_ctrl
    for a, ca in derived.items():
        assert set(ca) == {"kind", *kinds.controller_gains(a)} or a == base
        for b, cb in derived.items():
            for ga, gb in kinds.shared_gains(a, b).items():
                assert ca[ga] == cb[gb], (base, a, ga, b, gb)


def test_the_kinds_module_is_the_one_list_of_controller_kinds():
    """No other module of the package holds a list, tuple, set or dict of controller kinds in its
    code ("kco89" and "pt01" together are the papers' arms, listed as robots)."""
    import ast

    package = Path(adaptarm.__file__).parent
    known, robots = set(kinds.controller_kinds()), {"kco89", "pt01"}
    for path in package.rglob("*.py"):
        if path.name == "kinds.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            items = node.keys if isinstance(node, ast.Dict) else node.elts if isinstance(node, (ast.List, ast.Tuple, ast.Set)) else []
            names = {x.value for x in items if isinstance(x, ast.Constant) and isinstance(x.value, str)} & known
            assert len(names) < 2 or names <= robots, (path, node.lineno, sorted(names))


# ---------------------------------------------------------------------------------------------
# pipes and signals


def _clean(err: str) -> bool:
    return "Traceback" not in err and "BrokenPipeError" not in err and "Exception ignored" not in err


@pytest.mark.parametrize("unbuffered", ["1", ""])
@pytest.mark.parametrize("command", ["run", "info", "compare"])
def test_a_reader_that_goes_away_is_not_an_error(tmp_path, command, unbuffered):
    """stdout closed before the command writes: no traceback, the usual status, the files written."""
    args = {
        "run": ["run", str(KCO89_FILE), "--out", str(tmp_path), "--no-plots", "-q"],
        "info": ["info", "--samples", "3"],
        "compare": ["compare", str(KCO89_FILE), "--controllers", "slotine_li,kco89", "--out", str(tmp_path), "--no-plots", "-q"],
    }[command]
    env = {**__import__("os").environ, "PYTHONUNBUFFERED": unbuffered}
    proc = subprocess.Popen([sys.executable, "-m", "adaptarm", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 0, err
    assert _clean(err), err
    if command == "run":
        assert adaptarm.load_run(tmp_path / "kco89.npz").status == "completed"
    if command == "compare":
        assert (tmp_path / "compare.md").is_file()


def test_adaptarm_run_into_head(tmp_path):
    script = f'set -o pipefail; "{sys.executable}" -m adaptarm run "{KCO89_FILE}" --out "{tmp_path}" | head -3'
    out = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120, env={**__import__("os").environ, "PYTHONUNBUFFERED": "1"})
    assert out.returncode == 0, out.stderr
    assert _clean(out.stderr), out.stderr
    assert len(out.stdout.splitlines()) == 3 and out.stdout.startswith("run 'kco89': completed")
    assert_png(tmp_path / "kco89_parameter_estimates.png")  # the work went on after the reader left


def test_ctrl_c_outside_a_run_exits_130(monkeypatch, capsys):
    import adaptarm.cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(adaptarm.cli, "_info", interrupted)
    assert main(["info"]) == 130
    assert "interrupted" in capsys.readouterr().err


def test_reproduce_lists_the_registry(capsys):
    from adaptarm import reproduce

    assert main(["reproduce", "--list"]) == 0
    out = capsys.readouterr().out
    for name in reproduce.names():
        assert out.count(f"{name}: ") == 1
        mod = reproduce.module(name)  # the face every reproduction module offers
        assert isinstance(mod.TITLE, str) and out.count(mod.TITLE) == 1
        assert len(mod.VERDICT) == 2 and all(isinstance(v, str) for v in mod.VERDICT)
        assert callable(mod.reproduce)
    assert main(["reproduce"]) == 2
    with pytest.raises(KeyError, match="known: kelly1989"):
        reproduce.module("nope")


def test_without_matplotlib_the_commands_write_everything_but_the_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    assert main(["run", str(KCO89_FILE), "--out", str(tmp_path), "-q"]) == 0
    assert "matplotlib is not installed" in capsys.readouterr().err
    assert (tmp_path / "kco89.npz").is_file() and not list(tmp_path.glob("*.png"))
