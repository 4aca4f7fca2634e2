"""Cooperative scenarios (several arms carrying one object, ``[[arms]]``) have the face of single-arm
ones: ``--set`` overrides (a field of an arm by its name or index), the registry's kinds (listed by
``adaptarm kinds`` and `adaptarm.kinds.cooperative_registry`, the same lists the reader validates
against), sensor models of the joints and of the grasps' force/torque sensors (seeded), the
generated reference of the format (held to the reader: its fields, defaults and examples), and
sweeps."""

from __future__ import annotations

import copy
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import adaptarm
from adaptarm import docs, kinds
from adaptarm.reproduce import zribi1991

SHORT = {"duration": 0.05, "output.decimation": 1}


@pytest.fixture(scope="module")
def base() -> adaptarm.CooperativeScenario:
    """The ZA91-coop file, 50 ms."""
    return adaptarm.CooperativeScenario.from_file(zribi1991.SCENARIO_FILE).with_values(SHORT)


def short_file(tmp_path: Path, duration: float = 0.05) -> Path:
    text = zribi1991.SCENARIO_FILE.read_text().replace("duration = 20.0", f"duration = {duration}").replace("decimation = 10", "decimation = 1")
    f = tmp_path / "coop.toml"
    f.write_text(text)
    return f


def mistakes(e: pytest.ExceptionInfo[adaptarm.ScenarioError]) -> dict[str, adaptarm.Mistake]:
    return {m.path: m for m in e.value.mistakes}


# ---- --set / with_values -------------------------------------------------------------------------


def test_with_values_reaches_a_field_of_an_arm_by_name_and_by_index(base: adaptarm.CooperativeScenario) -> None:
    s = base.with_values({"arms.arm1.kd": 12.0, "arms.1.gamma": 3.0, "arms[1].lambda": [4.0, 5.0, 6.0], "load.squeeze": 10.0})
    assert s.get("arms.arm1.kd") == 12.0 and s.get("arms.0.kd") == 12.0 and s.get("arms[1].kd") == 8.0
    assert s.get("arms.arm2.gamma") == 3.0 and s.get("arms.arm2.lambda") == [4.0, 5.0, 6.0]
    assert s.get("load.squeeze") == 10.0 and base.get("load.squeeze") == 5.0
    assert s.arm_names == ["arm1", "arm2"]
    # None removes a field: its default comes back
    assert base.with_values({"load.squeeze": None}).get("load.squeeze") == 0.0


def test_set_changes_the_run(base: adaptarm.CooperativeScenario) -> None:
    a = adaptarm.simulate(base)
    b = adaptarm.simulate(base.with_values({"load.squeeze": 15.0}))
    c = adaptarm.simulate(base.with_values({"arms.arm1.kd": 30.0}))
    assert not np.array_equal(a.tau, b.tau) and not np.array_equal(a.tau, c.tau)
    # the squeeze shows in the desired internal wrench
    assert np.abs(b["internal_wrench_desired"]).max() > 2 * np.abs(a["internal_wrench_desired"]).max()
    # arm 1's gain changes arm 1's torque first
    assert np.abs(c.tau[:, :3] - a.tau[:, :3]).max() > 0


def test_a_wrong_path_names_the_arms_or_the_fields_that_exist(base: adaptarm.CooperativeScenario) -> None:
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"arms.arm3.kd": 1.0, "arms.9.kd": 1.0})
    m = mistakes(e)
    assert set(m) == {"arms.arm3", "arms.9"}
    assert '"arm1", "arm2"' in m["arms.arm3"].allowed and "no such arm" in m["arms.arm3"].given
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"arms.arm2.kdd": 1.0, "load.sqeeze": 1.0, "object.trajectory.kind": "spiral"})
    m = mistakes(e)
    assert "the fields name, kind, base" in m["arms[1].kdd"].allowed
    assert "squeeze" in m["load.sqeeze"].allowed
    assert '"circle_tilt", "hold", "waypoints"' in m["object.trajectory.kind"].allowed


def test_adaptarm_run_takes_set_for_a_cooperative_file(tmp_path: Path) -> None:
    f = short_file(tmp_path, 0.03)
    run = [sys.executable, "-m", "adaptarm", "run", str(f)]
    ok = subprocess.run([*run, "--set", "arms.arm1.kd=12", "--set", "load.squeeze=10", "--out", str(tmp_path / "a")], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    saved = adaptarm.load_run(tmp_path / "a" / "coop.npz")
    plain = adaptarm.simulate(f)
    assert not np.array_equal(saved.tau, plain.tau)
    expected = adaptarm.simulate(adaptarm.CooperativeScenario.from_file(f).with_values({"arms.arm1.kd": 12, "load.squeeze": 10}))
    assert np.array_equal(saved.tau, expected.tau)
    bad = subprocess.run([*run, "--set", "arms.left.kd=12", "--out", str(tmp_path / "b")], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and '"arm1", "arm2"' in bad.stderr, bad.stderr
    bad = subprocess.run([*run, "--set", "load.sqeeze=1", "--out", str(tmp_path / "b")], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "load.sqeeze" in bad.stderr and "squeeze" in bad.stderr, bad.stderr


# ---- kinds -------------------------------------------------------------------------------------


def test_the_cooperative_kinds_are_listed_with_their_fields() -> None:
    reg = kinds.cooperative_registry()
    names = {field: [k["name"] for k in entries] for field, entries in reg.items()}
    assert names["controller.kind"] == ["za91", "none"]
    assert names["controller.reference"] == ["consistent", "joint"]
    assert names["object.trajectory.kind"] == ["circle_tilt", "hold", "waypoints"]
    assert names["arms.kind"] == ["planar_rods", "urdf"]
    assert names["adaptation.robust"] == ["none", "switching_sigma"]
    urdf = next(k for k in reg["arms.kind"] if k["name"] == "urdf")
    assert urdf["required"] == ["urdf", "frame"] and urdf["summary"]
    # the single-arm registry is unchanged
    assert "circle_tilt" not in [k["name"] for k in kinds.registry()["trajectory.kind"]]
    out = subprocess.run([sys.executable, "-m", "adaptarm", "kinds"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "cooperative scenarios" in out.stdout and "circle_tilt:" in out.stdout and "slotine_li:" in out.stdout
    assert "fields: start (required), radius (default 0.06)" in out.stdout and "substeps (default 1)" in out.stdout
    js = json.loads(subprocess.run([sys.executable, "-m", "adaptarm", "kinds", "--json"], capture_output=True, text=True, timeout=120).stdout)
    assert js["cooperative"] == reg


def test_the_reader_refuses_a_field_the_kind_does_not_use(base: adaptarm.CooperativeScenario) -> None:
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"object.trajectory.kind": "hold"})  # the circle's fields stay
    m = mistakes(e)
    assert "object.trajectory.tilt" in m and "kind, start" in m["object.trajectory.tilt"].allowed
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"controller.clik_gain": 5.0})  # only with reference = "joint"
    assert "joint" not in mistakes(e)["controller.clik_gain"].allowed.split("uses")[0] and "consistent" in mistakes(e)["controller.clik_gain"].allowed


# ---- sensors -------------------------------------------------------------------------------------


def sampled(base: adaptarm.CooperativeScenario, **more: Any) -> adaptarm.CooperativeScenario:
    return base.with_values({"duration": 0.03, "sampling.mode": "sampled", "load.force_gain": 0.5, **more})


NOISY = {"sensor.noise_std": 1e-4, "sensor.wrench_noise_std": [0.5, 0.5, 0.05], "sensor.wrench_bias": 0.2, "sensor.wrench_bandwidth": 300.0}


def test_sensors_change_the_measurements_reproducibly_by_seed(base: adaptarm.CooperativeScenario) -> None:
    ideal = adaptarm.simulate(sampled(base))
    assert np.array_equal(ideal["q_meas"], ideal.q)
    a = adaptarm.simulate(sampled(base, seed=1, **NOISY))
    b = adaptarm.simulate(sampled(base, seed=1, **NOISY))
    c = adaptarm.simulate(sampled(base, seed=2, **NOISY))
    err = np.abs(a["q_meas"] - a.q)
    assert 1e-6 < err.max() < 1e-3
    for name in ("q", "q_meas", "tau", "contact_wrench", "contact_wrench_measured", "theta_hat"):
        assert np.array_equal(a[name], b[name]), f"{name}: the same seed, the same run"
    assert not np.array_equal(a["q_meas"], c["q_meas"]) and not np.array_equal(a["contact_wrench_measured"], c["contact_wrench_measured"])
    # the measured wrenches: the exact ones plus about the bias, and the loop feeds them back
    off = (a["contact_wrench_measured"] - a["contact_wrench"]).reshape(len(a.t), -1)
    assert abs(off[len(a.t) // 2 :].mean() - 0.2) < 0.15
    assert not np.array_equal(a.tau, ideal.tau)


def test_ideal_sensors_measure_the_exact_wrench_and_sensors_need_a_sampled_loop(base: adaptarm.CooperativeScenario) -> None:
    run = adaptarm.simulate(base)
    assert np.array_equal(run["contact_wrench_measured"], run["contact_wrench"])
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.with_values({"sensor.noise_std": 1e-4, "sensor.wrench_bias": [1.0, 2.0]})
    m = mistakes(e)
    assert "sampled" in m["sensor.noise_std"].allowed
    assert any(x.path == "sensor.wrench_bias" and "one number, 3" in x.allowed for x in e.value.mistakes)


# ---- sweeps ------------------------------------------------------------------------------------


def test_a_sweep_over_a_cooperative_file(tmp_path: Path) -> None:
    f = short_file(tmp_path, 0.03)
    out = subprocess.run(
        [sys.executable, "-m", "adaptarm", "sweep", str(f), "--grid", "load.squeeze=0,10", "--grid", "arms.arm1.kd=4,16", "--out", str(tmp_path / "sw"), "--no-plots"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    import pandas as pd

    table = pd.read_csv(tmp_path / "sw" / "results.csv")
    assert len(table) == 4 and set(table["load.squeeze"]) == {0, 10} and set(table["arms.arm1.kd"]) == {4, 16}
    assert (table["status"] == "completed").all()
    # each row is the run of its values
    row = table[(table["load.squeeze"] == 10) & (table["arms.arm1.kd"] == 16)].iloc[0]
    expected = adaptarm.CooperativeScenario.from_file(f).with_values({"load.squeeze": 10, "arms.arm1.kd": 16})
    assert row["id"] == adaptarm.sweeps.run_identity(expected.to_toml(), "")
    assert len(set(table["id"])) == 4
    one = adaptarm.simulate(expected)
    metric_columns = [c for c in table.columns if c not in ("run", "id", "load.squeeze", "arms.arm1.kd", "seed", "status", "stop_reason", "stop_time", "certificate", "certificate_failed")]
    assert one.metrics and "object_position_error_max_after" in metric_columns, "the runs' metrics are columns"
    assert row["object_position_error_max_after"] == one.metrics["object_position_error_max_after"]
    assert row["arm_torque_rms[1]"] == one.metrics["arm_torque_rms"][1] and "arms" not in table.columns
    assert row["certificate"] in ("held", "failed", "not applicable")
    # the best run is the one of the smallest object position error (the cooperative default)
    report = (tmp_path / "sw" / "report.md").read_text()
    best = table.loc[table["object_position_error_max_after"].idxmin()]
    assert "object_position_error_max_after" in report and str(best["id"]) in report


# ---- the generated reference ---------------------------------------------------------------------

SUBTABLES = {"disturbance": {"constant": 0.1}, "sensor": {}}


def base_dict() -> dict[str, Any]:
    d = adaptarm.CooperativeScenario.from_file(zribi1991.SCENARIO_FILE).with_values(SHORT).to_dict()
    return d


def table_at(d: dict[str, Any], section: str) -> dict[str, Any]:
    if section == "arms":
        return d["arms"][0]
    for part in [p for p in section.split(".") if p]:
        d = d.setdefault(part, {})
    return d


def set_path(d: dict[str, Any], path: str, value: Any) -> None:
    *head, last = path.split(".")
    if head and head[0] == "arms":
        d = d["arms"][0]
        head = head[1:]
    for part in head:
        d = d.setdefault(part, {})
    d[last] = copy.deepcopy(value)


def get_path(s: adaptarm.CooperativeScenario, section: str, key: str) -> Any:
    return s.get(f"arms.0.{key}" if section == "arms" else (f"{section}.{key}" if section else key))


def coop_example(section: str, key: str) -> Any:
    (f,) = [f for f in docs.cooperative_fields(section) if f.key == key]
    assert f.has_example, f"{f.path} has no example"
    return f.example


def with_kind(d: dict[str, Any], kind_path: str, kind: str) -> dict[str, Any]:
    """`d` with the cooperative `kind_path` set to `kind`: the fields other kinds of the section use
    removed, the kind's required fields set to their documented examples."""
    if kind_path == "arms.kind" and kind == "urdf":
        pytest.skip("a URDF arm needs a case of its own (the reader's URDF checks: crates/sim/tests/cooperative_scenario.rs)")
    section, _, key = kind_path.rpartition(".")
    table = table_at(d, section)
    entries = {k["name"]: k for k in kinds.cooperative_registry()[kind_path]}
    chosen = entries[kind]
    used = set(chosen["required"]) | set(chosen["optional"])
    others = {f for k in entries.values() for f in (*k["required"], *k["optional"])}
    for field in list(table):
        if field in others and field not in used:
            del table[field]
    table[key] = kind
    for field in chosen["required"]:
        table.setdefault(field, copy.deepcopy(coop_example(section, field)))
    if kind_path == "adaptation.robust" and kind == "switching_sigma":
        table.update({"sigma0": 0.5, "m0": 2.0})
    return d


def validate(d: dict[str, Any]) -> adaptarm.CooperativeScenario:
    try:
        return adaptarm.CooperativeScenario.from_dict(d)
    except adaptarm.ScenarioError as e:
        raise AssertionError(f"{d}\n{e}") from None


def reader_fields(section: str) -> set[str]:
    d = base_dict()
    if section in SUBTABLES:
        set_path(d, section + ".x", 0)
        del table_at(d, section)["x"]
        table_at(d, section).update(SUBTABLES[section])
    table_at(d, section)["no_such_field"] = 1.0
    with pytest.raises(adaptarm.ScenarioError) as err:
        adaptarm.CooperativeScenario.from_dict(d)
    path = {"": "no_such_field", "arms": "arms[0].no_such_field"}.get(section, f"{section}.no_such_field")
    (mistake,) = [m for m in err.value.mistakes if m.path == path]
    match = re.fullmatch(r"the fields (.*)", mistake.allowed)
    assert match, mistake.allowed
    return set(match.group(1).split(", "))


@pytest.mark.parametrize("section", [s.path for s in docs.COOP_SECTIONS])
def test_every_field_the_cooperative_reader_accepts_is_documented_and_no_other(section: str) -> None:
    documented = [f.key for f in docs.cooperative_fields(section)]
    assert len(documented) == len(set(documented))
    accepted = reader_fields(section)
    if section == "object.trajectory":
        # the reader accepts the fields of the kind given (circle_tilt here); the others are each kind's
        union = {"kind"} | {f for k in kinds.cooperative_registry()["object.trajectory.kind"] for f in (*k["required"], *k["optional"])}
        assert set(documented) == union and accepted <= union
    else:
        assert set(documented) == accepted


def test_every_cooperative_kind_field_is_documented() -> None:
    for path, entries in kinds.cooperative_registry().items():
        section, _, key = path.rpartition(".")
        keys = {f.key for f in docs.cooperative_fields(section)}
        assert key in keys, path
        for entry in entries:
            for field in (*entry["required"], *entry["optional"]):
                assert field in keys, f"{path} = {entry['name']!r} uses {section}.{field}, not documented"


@pytest.mark.parametrize("kind_path", list(kinds.cooperative_registry()))
def test_every_cooperative_kind_validates_with_the_fields_it_requires(kind_path: str) -> None:
    for entry in kinds.cooperative_registry()[kind_path]:
        if (kind_path, entry["name"]) == ("arms.kind", "urdf"):
            continue  # two Pandas: tests/test_cooperative_pinocchio.py; a missing frame: crates/sim/tests/cooperative_scenario.rs
        d = with_kind(base_dict(), kind_path, entry["name"])
        s = validate(d)
        section, _, key = kind_path.rpartition(".")
        assert get_path(s, section, key) == entry["name"]


@pytest.mark.parametrize("field", [f for f in docs.COOP_FIELDS if f.has_example], ids=lambda f: f.path)
def test_every_cooperative_example_validates(field: docs.Field) -> None:
    d = base_dict()
    kind_path = f"{field.section}.{field.key}" if field.section else field.key
    users = docs.cooperative_used_by(field.section, field.key)
    if kind_path in kinds.cooperative_registry():
        d = with_kind(d, kind_path, field.example)
    elif users:
        path = next(p for p in kinds.cooperative_registry() if p.rpartition(".")[0] == field.section and any(k["name"] in users for k in kinds.cooperative_registry()[p]))
        d = with_kind(d, path, next(k["name"] for k in kinds.cooperative_registry()[path] if k["name"] in users))
    if field.section in SUBTABLES:
        table_at(d, field.section).update(SUBTABLES[field.section])
    for path, value in field.needs.items():
        set_path(d, path, value)
    set_path(d, kind_path if field.section != "arms" else f"arms.{field.key}", field.example)
    s = validate(d)
    if not isinstance(field.example, dict):
        assert get_path(s, field.section, field.key) == field.example


@pytest.mark.parametrize("field", [f for f in docs.COOP_FIELDS if f.has_value], ids=lambda f: f.path)
def test_every_cooperative_default_is_what_the_reader_fills_in(field: docs.Field) -> None:
    d = base_dict()
    users = docs.cooperative_used_by(field.section, field.key)
    if users:
        path = next(p for p in kinds.cooperative_registry() if p.rpartition(".")[0] == field.section and any(k["name"] in users for k in kinds.cooperative_registry()[p]))
        d = with_kind(d, path, next(k["name"] for k in kinds.cooperative_registry()[path] if k["name"] in users))
    # the dict carries every default filled in: leave this one out and read it back
    table = table_at(d, field.section)
    table.pop(field.key, None)
    s = validate(d)
    assert get_path(s, field.section, field.key) == field.value, (field.path, get_path(s, field.section, field.key), field.value)


def test_the_reference_has_the_cooperative_part_and_is_current() -> None:
    text = docs.scenario_format()
    assert docs.cooperative_format() in text
    for path, entries in kinds.cooperative_registry().items():
        for entry in entries:
            assert entry["summary"].replace("|", "\\|") in text
    for f in docs.COOP_FIELDS:
        assert f"| `{f.key}` |" in docs.cooperative_format()
    doc = Path(__file__).resolve().parent.parent / "docs" / "scenario-format.md"
    assert doc.read_text() == text, "docs/scenario-format.md drifted: python -m adaptarm.docs --write docs/scenario-format.md"


@pytest.mark.parametrize("spelling", ["arms[0].kd", "arms.0.kd", "arms.arm1.kd"])
def test_a_sweep_takes_an_arm_as_set_does(base: adaptarm.CooperativeScenario, spelling: str) -> None:
    # --set's reader (CooperativeScenario.field_path) reads the sweep's paths: every spelling of
    # an arm is the same field, its column named by the arm's name
    sw = adaptarm.sweeps.Sweep.define(base, [f"{spelling}=4,8"], random=2, ranges=["arms[1].gamma=uniform:1:2"])
    assert [a.path for a in sw.grid] == ["arms.arm1.kd"] and [r.path for r in sw.ranges] == ["arms.arm2.gamma"]
    points = sw.build()
    assert [p.scenario.get("arms.arm1.kd") for p in points] == [4, 4, 8, 8]
    assert points[2].id == adaptarm.sweeps.run_identity(base.with_values({spelling: 8, "arms.1.gamma": points[2].columns["arms.arm2.gamma"]}).to_toml(), "")
    assert set(points[0].columns) == {"arms.arm1.kd", "arms.arm2.gamma", "seed"}
    # one element of an arm's vector field
    listed = base.with_values({"arms.arm1.lambda": [10.0, 11.0, 12.0]})
    el = adaptarm.sweeps.Sweep.define(listed, [f"{spelling.replace('kd', 'lambda')}[2]=3,4"]).build()
    assert el[1].scenario.get("arms.arm1.lambda") == [10.0, 11.0, 4] and list(el[1].columns) == ["arms.arm1.lambda[2]", "seed"]
    # two spellings of one field are one field swept twice
    with pytest.raises(adaptarm.SweepError, match="swept twice"):
        adaptarm.sweeps.Sweep.define(base, [f"{spelling}=4,8", "arms.arm1.kd=1,2"])


def test_a_sweep_names_the_arms_for_a_wrong_arm(base: adaptarm.CooperativeScenario, tmp_path: Path) -> None:
    for grid in ("arms.left.kd=4,8", "arms[5].kd=4,8"):
        with pytest.raises(adaptarm.SweepError) as e:
            adaptarm.sweeps.Sweep.define(base, [grid])
        assert grid in str(e.value) and '"arm1", "arm2"' in str(e.value) and "0 to 1" in str(e.value), str(e.value)
    f = short_file(tmp_path, 0.03)
    sweep = [sys.executable, "-m", "adaptarm", "sweep", str(f), "--dry-run", "--out", str(tmp_path / "sw")]
    ok = subprocess.run([*sweep, "--grid", "arms[0].kd=4,8", "--random", "2", "--range", "arms[1].gamma=uniform:1:2"], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0 and "arms.arm1.kd = 4, 8" in ok.stdout and "arms.arm2.gamma ~ uniform" in ok.stdout, ok.stdout + ok.stderr
    bad = subprocess.run([*sweep, "--grid", "arms.left.kd=4,8"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and '"arm1", "arm2"' in bad.stderr, bad.stderr


def test_field_path_is_the_one_spelling_of_a_path(base: adaptarm.CooperativeScenario) -> None:
    assert base.field_path("arms[1].kd") == base.field_path("arms.1.kd") == base.field_path("arms.arm2.kd") == "arms.arm2.kd"
    assert base.field_path("load.squeeze") == "load.squeeze" and base.field_path("arms[0].lambda") == "arms.arm1.lambda"
    with pytest.raises(adaptarm.ScenarioError) as e:
        base.field_path("arms.arm3.kd")
    assert "arms.arm3" in mistakes(e) and '"arm1", "arm2"' in mistakes(e)["arms.arm3"].allowed


# ---- built-in cooperative scenarios --------------------------------------------------------------


def test_the_cooperative_data_files_are_built_in_scenarios(tmp_path: Path) -> None:
    from typing import get_args

    from adaptarm import scenarios

    data = Path(adaptarm.__file__).parent / "data"
    assert scenarios.names() == [*adaptarm._core.builtin_scenarios(), "two_panda_box", "za91_coop"]
    za = scenarios.load("za91_coop")
    assert isinstance(za, adaptarm.CooperativeScenario) and za.to_toml() == adaptarm.CooperativeScenario.from_file(zribi1991.SCENARIO_FILE).to_toml()
    assert scenarios.load("zribi1991").to_toml() == za.to_toml() and scenarios.text("za91-coop") == (data / "za91_coop.toml").read_text()
    assert scenarios.is_cooperative("two-panda-box") and not scenarios.is_cooperative("kco89")
    assert scenarios.data_file("kco89") is None and scenarios.data_file("zribi1991") == data / "za91_coop.toml"
    # the Pandas' URDF resolves next to the package's file, and next to a written copy
    pandas = scenarios.load("two_panda_box")
    assert isinstance(pandas, adaptarm.CooperativeScenario) and pandas.arm_names == ["panda1", "panda2"]
    copy_ = scenarios.write("two_panda_box", tmp_path / "edit" / "pandas.toml")
    assert (tmp_path / "edit" / "panda.urdf").read_bytes() == (data / "panda.urdf").read_bytes()
    assert adaptarm.CooperativeScenario.from_file(copy_).to_toml().replace(str(tmp_path / "edit"), "D") == pandas.to_toml().replace(str(data), "D")
    with pytest.raises(KeyError, match="za91_coop"):
        scenarios.load("za91")
    # the type checkers' lists of names are the names and aliases
    typed = {*get_args(scenarios.SINGLE_ARM_NAMES), *get_args(scenarios.COOPERATIVE_NAMES)}
    assert typed == {*scenarios.names(), *scenarios.ALIASES}
    assert all(scenarios.is_cooperative(n) for n in get_args(scenarios.COOPERATIVE_NAMES))
    assert not any(scenarios.is_cooperative(n) for n in get_args(scenarios.SINGLE_ARM_NAMES))


def test_adaptarm_run_and_sweep_take_a_cooperative_builtin_by_name(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "adaptarm", "run", "zribi1991", "--set", "duration=0.03", "--set", "arms[0].kd=12", "--out", str(tmp_path / "r")],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    saved = adaptarm.load_run(tmp_path / "r" / "zribi1991.npz")
    expected = adaptarm.simulate(adaptarm.scenarios.load("za91_coop").with_values({"duration": 0.03, "arms.arm1.kd": 12}))
    assert np.array_equal(saved.tau, expected.tau)
    sw = subprocess.run(
        [sys.executable, "-m", "adaptarm", "sweep", "za91_coop", "--grid", "arms.0.kd=4,8", "--dry-run", "--out", str(tmp_path / "s")],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert sw.returncode == 0 and "2 runs" in sw.stdout, sw.stdout + sw.stderr
    cmp_ = subprocess.run([sys.executable, "-m", "adaptarm", "compare", "za91_coop", "--controllers", "all"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert cmp_.returncode == 2 and "cooperative" in cmp_.stderr, cmp_.stderr


# ---- the registry's defaults ---------------------------------------------------------------------


def _kind_sections(reg: dict[str, list[dict[str, Any]]], scenario: Any) -> list[tuple[str, dict[str, Any]]]:
    """(section, kind entry) for every field of `reg` that names a kind in `scenario`'s sections."""
    out = []
    for field, entries in reg.items():
        section, _, key = field.rpartition(".")
        if not section or section == "arms":
            continue
        kind = scenario.get(field)
        out += [(section, k) for k in entries if k["name"] == kind]
    return out


@pytest.mark.parametrize("name", ["kco89", "pt01", "za91_coop"])
def test_the_registries_export_the_defaults_validation_fills_in(name: str) -> None:
    from adaptarm import scenarios

    single, coop = kinds.registry(), kinds.cooperative_registry()
    for reg in (single, coop):
        for entries in reg.values():
            for k in entries:
                assert set(k["defaults"]) <= set(k["optional"]), k
    assert next(k for k in single["sampling.integrator"] if k["name"] == "rk4")["defaults"] == {"substeps": 1}
    assert next(k for k in single["controller.kind"] if k["name"] == "pt01")["defaults"] == {"bounded_error": True}
    assert next(k for k in coop["controller.kind"] if k["name"] == "za91")["defaults"] == {"reference": "consistent", "damping": 0.0}
    assert kinds.defaults("sampling.integrator", "rk4") == {"substeps": 1} and kinds.defaults("controller.kind", "za91", cooperative=True)["damping"] == 0.0
    with pytest.raises(ValueError, match="rk4"):
        kinds.defaults("sampling.integrator", "euler")
    s = scenarios.load(name)
    given = tomllib.loads(scenarios.text(name))
    checked = 0
    for section, k in _kind_sections(coop if scenarios.is_cooperative(name) else single, s):
        raw = given
        for part in section.split("."):
            raw = raw.get(part, {})
        for field, value in k["defaults"].items():
            if field not in raw:
                assert s.get(f"{section}.{field}") == value, (section, field)
                checked += 1
    assert checked >= 1
