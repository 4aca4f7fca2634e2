"""docs/scenario-format.md cannot drift: it is what `adaptarm.docs.scenario_format` writes from the
registry of kinds and the field table, and the field table is held to the scenario reader (every
field the reader accepts is documented and no other, each documented default is the one validation
fills in, each example validates, every kind validates with the fields the registry requires)."""

from __future__ import annotations

import copy
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import adaptarm
from adaptarm import docs, kinds

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "scenario-format.md"


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with the demo arm as ``arm.urdf`` (the robot.urdf example)."""
    d = tmp_path_factory.mktemp("scenario_docs")
    shutil.copy(adaptarm.robots.demo_urdf_path(), d / "arm.urdf")
    return d


def base() -> dict[str, Any]:
    """A valid scenario on the 4-joint demo arm, sampled, every optional section absent."""
    return {
        "duration": 0.02,
        "robot": {"kind": "urdf", "urdf": "arm.urdf"},
        "controller": {"kind": "slotine_li", "lambda": 5.0, "kd": 2.0},
        "adaptation": {"kind": "gradient", "gamma": 0.1},
        "trajectory": {"kind": "sinusoid", "amplitude": 0.2, "frequency": 0.5},
        "sampling": {"mode": "sampled", "period": 0.001},
    }


# the least a sub-table needs to be read (so that a field of it can be looked at)
SUBTABLES = {"plant.payload": {"time": 0.01, "mass": 0.5}, "plant.disturbance": {"constant": 0.1}, "adaptation.robust": {}}


def set_path(d: dict[str, Any], path: str, value: Any) -> None:
    *head, last = path.split(".")
    for part in head:
        d = d.setdefault(part, {})
    d[last] = copy.deepcopy(value)


def get_table(d: dict[str, Any], path: str) -> dict[str, Any]:
    for part in [p for p in path.split(".") if p]:
        d = d.setdefault(part, {})
    return d


def example(section: str, key: str) -> Any:
    (f,) = [f for f in docs.section_fields(section) if f.key == key]
    assert f.has_example, f"{f.path} has no example"
    return f.example


def with_kind(d: dict[str, Any], kind_path: str, kind: str) -> dict[str, Any]:
    """`d` with `kind_path` set to `kind`, the section's fields other kinds use removed, the
    kind's required fields set to their documented examples, and what the kind needs elsewhere."""
    section = kind_path.rpartition(".")[0]
    table = get_table(d, section)
    entries = {k["name"]: k for k in kinds.registry()[kind_path]}
    chosen = entries[kind]
    used = set(chosen["required"]) | set(chosen["optional"])
    others = {f for k in entries.values() for f in (*k["required"], *k["optional"])}
    for key in list(table):
        if key in others and key not in used:
            del table[key]
    table[kind_path.rpartition(".")[2]] = kind
    for key in chosen["required"]:
        table.setdefault(key, copy.deepcopy(example(section, key)))
    if kind_path == "controller.kind" and not chosen["adaptive"]:
        d["adaptation"] = {"kind": "none"}
    if kind_path == "adaptation.kind" and kind == "none":
        table.clear()
        table["kind"] = "none"
    if kind_path == "trajectory.kind" or (kind_path == "controller.kind" and kind == "pt01"):
        d["robot"] = {"kind": "pt01"}  # the 2-joint arm the circle (and PT01's own law) is for
    if kind_path == "observer.kind" and kind in ("pt01",):
        d["controller"] = {"kind": "pt01", "kv": 20.0, "kp": 100.0, "a": 20.0}
        d["robot"] = {"kind": "pt01"}
    return d


def validate(d: dict[str, Any], folder: Path) -> adaptarm.Scenario:
    try:
        return adaptarm.Scenario.from_dict(d, base_dir=folder)
    except adaptarm.ScenarioError as e:
        raise AssertionError(f"{d}\n{e}") from None


def test_the_checked_in_doc_is_what_the_generator_writes() -> None:
    assert DOC.exists(), "docs/scenario-format.md missing: python -m adaptarm.docs --write docs/scenario-format.md"
    assert DOC.read_text() == docs.scenario_format(), "docs/scenario-format.md drifted: python -m adaptarm.docs --write docs/scenario-format.md"


def test_python_m_adaptarm_docs_checks_and_writes(tmp_path: Path) -> None:
    ok = subprocess.run([sys.executable, "-m", "adaptarm.docs", "--check", str(DOC)], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    stale = tmp_path / "stale.md"
    stale.write_text(DOC.read_text().replace("| `kd` |", "| `k_d` |"))
    bad = subprocess.run([sys.executable, "-m", "adaptarm.docs", "--check", str(stale)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "--write" in bad.stderr
    written = tmp_path / "sub" / "format.md"
    assert subprocess.run([sys.executable, "-m", "adaptarm.docs", "--write", str(written)], timeout=120).returncode == 0
    assert written.read_text() == docs.scenario_format()
    printed = subprocess.run([sys.executable, "-m", "adaptarm", "scenario", "--format-doc"], capture_output=True, text=True, timeout=120)
    assert printed.returncode == 0 and printed.stdout == docs.scenario_format()


def reader_fields(section: str, folder: Path) -> set[str]:
    """The fields the scenario reader accepts in `section`, from the mistake it reports for an
    unknown one ("the fields a, b, c")."""
    d = base()
    if section in SUBTABLES:
        set_path(d, section, SUBTABLES[section])
    get_table(d, section)["no_such_field"] = 1.0
    with pytest.raises(adaptarm.ScenarioError) as err:
        adaptarm.Scenario.from_dict(d, base_dir=folder)
    path = f"{section}.no_such_field" if section else "no_such_field"
    (mistake,) = [m for m in err.value.mistakes if m.path == path]
    assert "unknown field" in mistake.given
    match = re.fullmatch(r"the fields (.*)", mistake.allowed)
    assert match, mistake.allowed
    return set(match.group(1).split(", "))


@pytest.mark.parametrize("section", [s.path for s in docs.SECTIONS])
def test_every_field_the_reader_accepts_is_documented_and_no_other(section: str, folder: Path) -> None:
    documented = [f.key for f in docs.section_fields(section)]
    assert len(documented) == len(set(documented)), f"a field of [{section}] is documented twice"
    assert set(documented) == reader_fields(section, folder)


def test_every_section_the_reader_has_is_documented(folder: Path) -> None:
    tables = {f.path for f in docs.FIELDS if f.allowed == "a table"}
    assert tables == {s.path for s in docs.SECTIONS if s.path}
    assert reader_fields("", folder) >= {t for t in tables if "." not in t}


def test_every_kind_field_of_the_registry_is_documented() -> None:
    for path, entries in kinds.registry().items():
        section, _, key = path.rpartition(".")
        keys = {f.key for f in docs.section_fields(section)}
        assert key in keys, path
        for entry in entries:
            for field in (*entry["required"], *entry["optional"]):
                assert field in keys, f"{path} = {entry['name']!r} uses {section}.{field}, which is not documented"


@pytest.mark.parametrize("kind_path", list(kinds.registry()))
def test_every_kind_validates_with_the_fields_it_requires(kind_path: str, folder: Path) -> None:
    for entry in kinds.registry()[kind_path]:
        d = with_kind(base(), kind_path, entry["name"])
        if kind_path == "plant.mujoco_integrator":
            d["plant"] = {"engine": "mujoco", "mujoco_integrator": entry["name"]}
        s = validate(d, folder)
        assert s.get(kind_path) == entry["name"]


@pytest.mark.parametrize("field", [f for f in docs.FIELDS if f.has_example], ids=lambda f: f.path)
def test_every_documented_example_validates(field: docs.Field, folder: Path) -> None:
    d = base()
    section = field.section
    if section in SUBTABLES:
        set_path(d, section, SUBTABLES[section])
    if field.path in kinds.registry():
        d = with_kind(d, field.path, field.example)
    else:
        users = docs.used_by(section, field.key)
        if users:
            kind_path = next(p for p in kinds.registry() if p.rpartition(".")[0] == section and any(k["name"] in users for k in kinds.registry()[p]))
            kind = next(k["name"] for k in kinds.registry()[kind_path] if k["name"] in users)
            d = with_kind(d, kind_path, kind)
    for path, value in field.needs.items():
        set_path(d, path, value)
    set_path(d, field.path, field.example)
    s = validate(d, folder)
    if not isinstance(field.example, dict):
        got = s.get(field.path)
        if isinstance(field.example, (int, float)) and not isinstance(field.example, bool) and isinstance(got, list):
            assert all(g == field.example for g in got)
        else:
            assert got == field.example, (field.path, got)


@pytest.mark.parametrize("field", [f for f in docs.FIELDS if f.has_value], ids=lambda f: f.path)
def test_every_documented_default_is_what_validation_fills_in(field: docs.Field, folder: Path) -> None:
    d = base()
    if field.path == "adaptation.kind":  # the law's default: no [adaptation] at all, for a fixed-parameter controller
        del d["adaptation"]
        d["controller"] = {"kind": "pd_gravity", "kp": 10.0, "kd": 1.0}
    if field.section in SUBTABLES:
        set_path(d, field.section, SUBTABLES[field.section])
    users = docs.used_by(field.section, field.key)
    if users:  # a default of a kind: a scenario with the first kind that uses the field
        kind_path = next(p for p in kinds.registry() if p.rpartition(".")[0] == field.section and any(k["name"] in users for k in kinds.registry()[p]))
        d = with_kind(d, kind_path, next(k["name"] for k in kinds.registry()[kind_path] if k["name"] in users))
    table = get_table(d, field.section)
    table.pop(field.key, None)
    s = validate(d, folder)
    assert s.get(field.path) == field.value, (field.path, s.get(field.path), field.value)


def test_the_doc_names_every_kind_with_its_summary_and_every_field() -> None:
    text = docs.scenario_format()
    for path, entries in kinds.registry().items():
        assert f"### `{path.rpartition('.')[2]}`" in text
        for entry in entries:
            assert f'| `"{entry["name"]}"` |' in text and entry["summary"].replace("|", "\\|") in text
    for f in docs.FIELDS:
        assert f"| `{f.key}` |" in text


def test_used_by_follows_the_registry() -> None:
    assert docs.used_by("controller", "a") == {"pt01": "required"}
    assert docs.used_by("trajectory", "t0") == {"quintic": "optional"}
    assert docs.used_by("sampling", "substeps") == {"rk4": "optional"}
    assert docs.used_by("output", "decimation") == {}
