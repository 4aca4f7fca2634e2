"""The C interface (crates/capi, include/adaptarm.h) from C and from ctypes.

examples/c/track.c, compiled with `cc` against the cdylib, runs the Panda Slotine-Li case (and the
KCO89 arm with RK4 sub-steps) through the C interface against the plant's forward dynamics, and its
run equals `adaptarm.simulate` of the same scenario in sampled mode to 1e-12; every function of
the header is exported by the library; bad input (NULL pointers, wrong lengths, NaN, time going
backwards, a missing velocity, an invalid scenario) gives the documented status and a message
naming what was wrong.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import adaptarm
from sim_cases import panda_scenario

ROOT = Path(__file__).resolve().parents[1]
HEADER = ROOT / "include" / "adaptarm.h"


def _target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


@pytest.fixture(scope="module")
def library() -> Path:
    """libadaptarm.so of this checkout, built in release (a no-op when .ci/run built it already)."""
    if shutil.which("cargo") is None:
        pytest.skip("cargo not found")
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "adaptarm-capi"], cwd=ROOT, check=True)
    lib = _target_dir() / "release" / "libadaptarm.so"
    assert lib.exists(), lib
    return lib


@pytest.fixture(scope="module")
def track(library: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """examples/c/track.c compiled with cc against the library (warnings are errors)."""
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) found")
    exe = tmp_path_factory.mktemp("track") / "track"
    libdir = str(library.parent)
    cmd = [cc, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", f"-I{ROOT / 'include'}", str(ROOT / "examples" / "c" / "track.c"), f"-L{libdir}", "-ladaptarm", f"-Wl,-rpath,{libdir}", "-lm", "-o", str(exe)]
    subprocess.run(cmd, check=True)
    return exe


@pytest.fixture(scope="module")
def lib(library: Path) -> ctypes.CDLL:
    L = ctypes.CDLL(str(library))
    P, D, S = ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t
    sigs = {
        "adaptarm_controller_from_toml": [ctypes.c_char_p, ctypes.c_char_p, ctypes.POINTER(P)],
        "adaptarm_controller_from_file": [ctypes.c_char_p, ctypes.POINTER(P)],
        "adaptarm_controller_free": [P],
        "adaptarm_controller_dof": [P, ctypes.POINTER(S)],
        "adaptarm_controller_num_parameters": [P, ctypes.POINTER(S)],
        "adaptarm_controller_state_len": [P, ctypes.POINTER(S)],
        "adaptarm_controller_step": [P, ctypes.c_double, D, D, S, D],
        "adaptarm_controller_reset": [P, ctypes.c_double, D, D, S],
        "adaptarm_controller_theta_hat": [P, D, S],
        "adaptarm_controller_state": [P, D, S],
        "adaptarm_controller_set_state": [P, D, S],
        "adaptarm_controller_parameter_name": [P, S, ctypes.c_char_p, S, ctypes.POINTER(S)],
        "adaptarm_plant_from_toml": [ctypes.c_char_p, ctypes.c_char_p, ctypes.POINTER(P)],
        "adaptarm_plant_free": [P],
    }
    for name, args in sigs.items():
        f = getattr(L, name)
        f.argtypes, f.restype = args, ctypes.c_int
    L.adaptarm_last_error.restype = ctypes.c_char_p
    L.adaptarm_last_error_length.restype = ctypes.c_size_t
    L.adaptarm_version.restype = ctypes.c_char_p
    L.adaptarm_status_name.argtypes, L.adaptarm_status_name.restype = [ctypes.c_int], ctypes.c_char_p
    return L


def _status() -> dict[str, int]:
    """The status codes as the header defines them."""
    return {m[0]: int(m[1]) for m in re.findall(r"ADAPTARM_STATUS_(\w+) = (\d+)", HEADER.read_text())}


def _arr(x: np.ndarray) -> ctypes._Pointer:  # type: ignore[type-arg]
    return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _panda(robot_files: dict) -> adaptarm.Scenario:
    return adaptarm.Scenario.from_dict(
        panda_scenario(robot_files["panda"], "slotine_li", duration=0.3, sampling={"mode": "sampled"}, output={"decimation": 1, "metrics_after": 0.1}, adaptation={"gamma": 0.05})
    )


def _run_track(track: Path, scenario_file: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(track), "--out", str(out), *extra, str(scenario_file)], check=True, capture_output=True, text=True)


def _compare(rows: np.ndarray, run: adaptarm.Run) -> None:
    n, p = run.q.shape[1], run.theta_hat.shape[1]
    assert rows.shape == (len(run.t), 1 + 3 * n + p)
    t, q, qd, tau, theta = rows[:, 0], rows[:, 1 : 1 + n], rows[:, 1 + n : 1 + 2 * n], rows[:, 1 + 2 * n : 1 + 3 * n], rows[:, 1 + 3 * n :]
    assert np.array_equal(t, run.t)
    assert np.max(np.abs(q - run.q)) <= 1e-12
    assert np.max(np.abs(qd - run.qd)) <= 1e-12
    assert np.max(np.abs(tau - run.tau)) <= 1e-12 * max(1.0, float(np.max(np.abs(run.tau))))
    assert np.max(np.abs(theta - run.theta_hat)) <= 1e-12 * max(1.0, float(np.max(np.abs(run.theta_hat))))


def test_track_c_reproduces_the_engines_sampled_panda_run(track: Path, robot_files: dict, tmp_path: Path) -> None:
    s = _panda(robot_files)
    # the URDF given relative to the scenario file's folder: the C interface resolves it there
    d = s.to_dict()
    d["robot"]["urdf"] = os.path.relpath(robot_files["panda"], tmp_path)
    text = adaptarm.Scenario.from_dict(d, base_dir=tmp_path).to_toml()
    assert f'urdf = "{d["robot"]["urdf"]}"' in text
    (tmp_path / "panda.toml").write_text(text)
    run = adaptarm.simulate(s)
    proc = _run_track(track, tmp_path / "panda.toml", tmp_path / "run.txt", "--time", "3")
    assert "7 joints" in proc.stderr and "control steps" in proc.stderr
    assert re.search(r"adaptarm_controller_step: best [0-9.]+ us, median [0-9.]+ us per step", proc.stdout), proc.stdout
    rows = np.loadtxt(tmp_path / "run.txt")
    _compare(rows, run)
    # the controller really adapts and tracks: theta_hat moves, the error stays small
    assert np.max(np.abs(rows[-1, 22:] - rows[0, 22:])) > 1e-3
    assert np.max(np.abs(run.q - run.q_ref)) < 0.1


def test_track_c_reproduces_rk4_substeps_on_the_kco89_arm(track: Path, tmp_path: Path) -> None:
    s = adaptarm.scenarios.load("kco89").with_values({"sampling.mode": "sampled", "sampling.substeps": 3, "duration": 0.6005, "output.metrics_after": 0.3})
    (tmp_path / "kco89.toml").write_text(s.to_toml())
    run = adaptarm.simulate(s)
    _run_track(track, tmp_path / "kco89.toml", tmp_path / "run.txt")
    rows = np.loadtxt(tmp_path / "run.txt")
    # a duration that is not a whole number of periods: the last, shorter period as the engine's
    assert rows[-1, 0] == 0.6005 and len(rows) == 602
    _compare(rows, run)


def test_every_function_of_the_header_is_exported(lib: ctypes.CDLL, library: Path) -> None:
    names = set(re.findall(r"\b(adaptarm_\w+)\(", HEADER.read_text()))
    assert len(names) >= 25, names
    for name in names:
        assert hasattr(lib, name), name
    if shutil.which("nm"):
        # and the library exports nothing of adaptarm's that the header does not declare
        out = subprocess.run(["nm", "-D", "--defined-only", str(library)], check=True, capture_output=True, text=True).stdout
        exported = {line.split()[-1] for line in out.splitlines() if line.split() and line.split()[-1].startswith("adaptarm_")}
        assert exported == names, exported ^ names
    assert lib.adaptarm_version().decode() == adaptarm.__version__
    for name, code in _status().items():
        assert lib.adaptarm_status_name(code).decode() == f"ADAPTARM_STATUS_{name}"


def test_bad_input_gives_the_documented_status_and_message(lib: ctypes.CDLL, robot_files: dict) -> None:
    st = _status()
    text = _panda(robot_files).to_toml().encode()
    h = ctypes.c_void_p()
    assert lib.adaptarm_controller_from_toml(text, None, ctypes.byref(h)) == st["OK"], lib.adaptarm_last_error()
    n, p, ls = ctypes.c_size_t(), ctypes.c_size_t(), ctypes.c_size_t()
    lib.adaptarm_controller_dof(h, ctypes.byref(n))
    lib.adaptarm_controller_num_parameters(h, ctypes.byref(p))
    lib.adaptarm_controller_state_len(h, ctypes.byref(ls))
    assert (n.value, p.value) == (7, 43)

    def err() -> str:
        msg = lib.adaptarm_last_error().decode()
        assert lib.adaptarm_last_error_length() == len(msg)
        return msg

    q, qd, tau = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]), np.zeros(7), np.zeros(7)
    assert lib.adaptarm_controller_step(h, 0.0, _arr(q), _arr(qd), 7, _arr(tau)) == st["OK"]
    assert np.all(np.isfinite(tau)) and np.any(tau != 0.0)
    state = np.zeros(ls.value)
    assert lib.adaptarm_controller_state(h, _arr(state), ls.value) == st["OK"]

    assert lib.adaptarm_controller_step(None, 1e-3, _arr(q), _arr(qd), 7, _arr(tau)) == st["INVALID_ARGUMENT"]
    assert err() == "adaptarm_controller_step: controller is NULL; allowed: a controller made by adaptarm_controller_from_toml or adaptarm_controller_from_file"
    assert lib.adaptarm_controller_step(h, 1e-3, None, _arr(qd), 7, _arr(tau)) == st["INVALID_ARGUMENT"]
    assert "q is NULL" in err()
    assert lib.adaptarm_controller_step(h, 1e-3, _arr(q), _arr(qd), 6, _arr(tau)) == st["INVALID_ARGUMENT"]
    assert err() == "adaptarm_controller_step: q has length 6; expected 7"
    bad = q.copy()
    bad[3] = np.nan
    assert lib.adaptarm_controller_step(h, 1e-3, _arr(bad), _arr(qd), 7, _arr(tau)) == st["NON_FINITE"]
    assert err() == "adaptarm_controller_step: q[3] = NaN; allowed: finite numbers"
    assert lib.adaptarm_controller_step(h, -1e-3, _arr(q), _arr(qd), 7, _arr(tau)) == st["TIME_NOT_INCREASING"]
    assert "t = -0.001 is not after the previous step's t = 0" in err()
    assert lib.adaptarm_controller_step(h, 1e-3, _arr(q), None, 7, _arr(tau)) == st["MISSING_VELOCITY"]
    assert "qd is missing" in err()
    theta = np.zeros(p.value)
    assert lib.adaptarm_controller_theta_hat(h, _arr(theta), 42) == st["INVALID_ARGUMENT"]
    assert "out has length 42; expected 43" in err()
    # none of that changed the controller
    after = np.zeros(ls.value)
    assert lib.adaptarm_controller_state(h, _arr(after), ls.value) == st["OK"]
    assert after.tobytes() == state.tobytes()
    # a name too long for its buffer: the length comes back, the buffer is untouched
    length = ctypes.c_size_t()
    buf = ctypes.create_string_buffer(b"x" * 4, 4)
    assert lib.adaptarm_controller_parameter_name(h, 0, buf, 4, ctypes.byref(length)) == st["BUFFER_TOO_SMALL"]
    assert buf.raw == b"xxxx" and length.value >= 4
    buf = ctypes.create_string_buffer(length.value + 1)
    assert lib.adaptarm_controller_parameter_name(h, 0, buf, length.value + 1, None) == st["OK"]
    assert len(buf.value) == length.value
    assert lib.adaptarm_controller_free(h) == st["OK"]
    assert lib.adaptarm_controller_free(None) == st["OK"]


def test_an_invalid_scenario_lists_every_mistake(lib: ctypes.CDLL, tmp_path: Path) -> None:
    st = _status()
    text = b'duration = -1.0\n[robot]\nkind = "kco89"\n[controller]\nkind = "slotine"\nlambda = 1.0\n[adaptation]\nkind = "gradient"\ngamma = -1.0\n[trajectory]\nkind = "kco89"\n'
    h = ctypes.c_void_p(1)
    assert lib.adaptarm_controller_from_toml(text, None, ctypes.byref(h)) == st["INVALID_SCENARIO"]
    assert h.value is None
    msg = lib.adaptarm_last_error().decode()
    assert msg.startswith("adaptarm_controller_from_toml: the scenario has 3 mistakes:"), msg
    for field in ("duration", "controller.kind", "adaptation.gamma"):
        assert field in msg
    for kind in adaptarm.kinds.registry()["controller.kind"]:
        assert f'"{kind["name"]}"' in msg
    assert lib.adaptarm_plant_from_toml(b"not = = toml", None, ctypes.byref(h)) == st["INVALID_SCENARIO"]
    assert "is not valid TOML" in lib.adaptarm_last_error().decode()
    assert lib.adaptarm_controller_from_file(str(tmp_path / "missing.toml").encode(), ctypes.byref(h)) == st["IO"]
    assert "missing.toml" in lib.adaptarm_last_error().decode()
    # a relative URDF in TOML text resolves against the base directory given
    urdf_text = b'duration = 1.0\n[robot]\nkind = "urdf"\nurdf = "missing-arm.urdf"\n[controller]\nkind = "pd_gravity"\nkp = 1.0\nkd = 1.0\n[adaptation]\nkind = "none"\n[trajectory]\nkind = "kco89"\n'
    assert lib.adaptarm_controller_from_toml(urdf_text, str(tmp_path).encode(), ctypes.byref(h)) != st["OK"]
    assert str(tmp_path / "missing-arm.urdf") in lib.adaptarm_last_error().decode()


def test_the_readme_c_example_compiles_and_runs(library: Path, robot_files: dict, tmp_path: Path) -> None:
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) found")
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"### From C.*?```c\n(.*?)```", readme, re.S)
    assert block is not None
    body = block.group(1).replace('#include "adaptarm.h"\n', "")
    # the example's robot: the model itself at rest (the measurement stays at q_d(0), qd_d(0))
    prelude = (
        '#include <stdio.h>\n#include "adaptarm.h"\n'
        "static int steps = 0;\n#define running (steps < 50)\n"
        "static void read_joints(double *q, double *qd) { const double q0[7] = {0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8};"
        " for (int i = 0; i < 7; i++) { q[i] = q0[i]; qd[i] = 0.0; } }\n"
        "static void send_torques(const double *tau) { steps++; if (steps == 50) printf(\"tau0 %.6f\\n\", tau[0]); }\n"
        "int main(void) {\n"
    )
    src = tmp_path / "readme.c"
    src.write_text(prelude + body + "return 0;\n}\n")
    exe = tmp_path / "readme"
    libdir = str(library.parent)
    subprocess.run([cc, "-std=c99", "-Wall", "-Werror", f"-I{ROOT / 'include'}", str(src), f"-L{libdir}", "-ladaptarm", f"-Wl,-rpath,{libdir}", "-o", str(exe)], check=True)
    (tmp_path / "panda.toml").write_text(_panda(robot_files).to_toml())
    out = subprocess.run([str(exe)], cwd=tmp_path, check=True, capture_output=True, text=True)
    assert out.stdout.startswith("tau0 "), (out.stdout, out.stderr)
