"""Fuzzing the URDF loader across the Python boundary.

Real URDF documents (Panda, UR5, the built-in demo arm, the KCO89 arm) are mutated by hypothesis:
slices deleted, duplicated or truncated, junk inserted, numbers replaced by NaN, infinities,
negatives, huge or empty values, joint types and tag names swapped, bytes flipped (invalid UTF-8).
Each mutant is written to a file and loaded with `Robot.from_urdf`. The loader may accept it or
raise, but only a ValueError subclass (an adaptarm error): never a panic (which PyO3 would raise as
`PanicException`, a BaseException), a crash or another exception type. When a mutant loads, the
dynamics are exercised on it under the same rule.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import adaptarm
from urdf_text import kco89_urdf


def _sources() -> dict[str, str]:
    from conftest import ROBOT_FILES, robots_dir

    base = robots_dir()
    texts = {name: (base / rel).read_text() for name, rel in ROBOT_FILES.items()}
    texts["demo"] = adaptarm.robots.demo_urdf_path().read_text()
    texts["kco89"] = kco89_urdf()
    return texts


SOURCES = _sources()
# More examples for a long hunt: ADAPTARM_FUZZ_EXAMPLES=100000 pytest tests/test_fuzz_urdf.py
EXAMPLES = int(os.environ.get("ADAPTARM_FUZZ_EXAMPLES", "1000"))
NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
WORDS = [
    "revolute", "continuous", "prismatic", "fixed", "floating", "planar", "parent", "child", "link",
    "joint", "inertia", "inertial", "mass", "origin", "axis", "mimic", "robot", "limit", "name",
]
NUMBERS = ["nan", "NaN", "inf", "-inf", "-1", "0", "-0", "1e308", "1e-320", "1e400", "", "x", "1 2", "0 0 0"]
JUNK = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12) | st.sampled_from(
    ["<", ">", "/>", "</joint>", "<link name=\"a\"/>", "\"", "=", "<joint name=\"j\" type=\"revolute\">", "&amp;", "&bad;"]
)


@st.composite
def mutation(draw, text: str) -> str:
    kind = draw(st.sampled_from(["delete", "duplicate", "truncate", "insert", "number", "word"]))
    n = len(text)
    if kind in ("delete", "duplicate"):
        i = draw(st.integers(0, n))
        j = draw(st.integers(i, min(n, i + 400)))
        return text[:i] + text[j:] if kind == "delete" else text[:j] + text[i:j] + text[j:]
    if kind == "truncate":
        return text[: draw(st.integers(0, n))]
    if kind == "insert":
        i = draw(st.integers(0, n))
        return text[:i] + draw(JUNK) + text[i:]
    if kind == "number":
        spans = [m.span() for m in NUMBER.finditer(text)]
        if not spans:
            return text
        a, b = spans[draw(st.integers(0, len(spans) - 1))]
        return text[:a] + draw(st.sampled_from(NUMBERS)) + text[b:]
    old, new = draw(st.sampled_from(WORDS)), draw(st.sampled_from(WORDS))
    spans = [m.span() for m in re.finditer(re.escape(old), text)]
    if not spans:
        return text
    a, b = spans[draw(st.integers(0, len(spans) - 1))]
    return text[:a] + new + text[b:]


@st.composite
def mutants(draw) -> bytes:
    text = SOURCES[draw(st.sampled_from(sorted(SOURCES)))]
    for _ in range(draw(st.integers(1, 4))):
        text = draw(mutation(text))
    data = bytearray(text.encode("utf-8"))
    if data and draw(st.booleans()) and draw(st.integers(0, 9)) == 0:  # sometimes break the encoding
        data[draw(st.integers(0, len(data) - 1))] = draw(st.sampled_from([0x80, 0xFF, 0xC3, 0x00]))
    return bytes(data)


def exercise(arm: adaptarm.Robot) -> None:
    n = arm.dof
    rng = np.random.default_rng(0)
    q, qd = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    for call in (
        lambda: arm.rnea(q, qd, qd),
        lambda: arm.mass_matrix(q),
        lambda: arm.coriolis_matrix(q, qd),
        lambda: arm.forward_dynamics(q, qd, qd),
        lambda: arm.regressor(q, qd, qd, qd),
        lambda: arm.kinetic_energy(q, qd) + arm.potential_energy(q),
        lambda: arm.parameters(),
    ):
        try:
            call()
        except ValueError:
            pass
    if n <= 4:
        try:
            arm.base_parameters()
        except ValueError:
            pass


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def test_sources_load_unmutated():
    for name, text in SOURCES.items():
        assert adaptarm.Robot.from_urdf_string(text).dof >= 2, name


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=mutants())
def test_loader_only_raises_value_errors(fuzz_dir, data):
    path = fuzz_dir / "mutant.urdf"
    path.write_bytes(data)
    try:
        arm = adaptarm.Robot.from_urdf(path)
    except ValueError as e:
        assert isinstance(e, adaptarm.UrdfError), f"{type(e).__name__}: {e}"
        assert str(e)
        event(f"rejected: {type(e).__name__}")
        return
    event("loaded")
    exercise(arm)


@settings(max_examples=max(1, EXAMPLES // 6), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=mutants())
def test_string_loader_only_raises_value_errors(data):
    text = data.decode("utf-8", errors="replace")
    try:
        arm = adaptarm.Robot.from_urdf_string(text)
    except ValueError as e:
        assert isinstance(e, adaptarm.UrdfError), f"{type(e).__name__}: {e}"
        return
    exercise(arm)
