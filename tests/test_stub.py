"""The typed stub `adaptarm/_core.pyi` matches the compiled module `adaptarm._core`.

Two checks: a self-contained one (every public name and every method's parameters, stub against
module and back, by `ast` and `inspect`) and, where mypy is installed, `mypy.stubtest`, which also
compares defaults and kinds of parameters.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import adaptarm
from adaptarm import _core

STUB = Path(adaptarm.__file__).with_name("_core.pyi")


def stub_tree() -> ast.Module:
    return ast.parse(STUB.read_text())


def public(name: str) -> bool:
    return not name.startswith("_") or name in ("__version__", "__len__")


def stub_module_names() -> set[str]:
    names = set()
    for node in stub_tree().body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return {n for n in names if public(n) and n != "__all__" and not n.startswith("_F") and n != "_Vector"}


def stub_classes() -> dict[str, ast.ClassDef]:
    return {n.name: n for n in stub_tree().body if isinstance(n, ast.ClassDef)}


def test_module_names_match():
    runtime = {n for n in dir(_core) if public(n)}
    assert stub_module_names() == runtime
    assert set(_core.__all__) == runtime


def test_the_stub_ships_in_the_package():
    assert STUB.is_file()
    assert STUB.with_name("py.typed").is_file()


def test_class_members_and_signatures_match():
    for name, cls in stub_classes().items():
        runtime_cls = getattr(_core, name)
        if issubclass(runtime_cls, BaseException):
            assert runtime_cls.__mro__[1].__name__ == cls.bases[0].id, name  # type: ignore[attr-defined]
            continue
        stub_members = {n.name: n for n in cls.body if isinstance(n, ast.FunctionDef) and public(n.name)}
        runtime_members = {m for m in vars(runtime_cls) if public(m)}
        assert set(stub_members) == runtime_members, name
        for mname, fn in stub_members.items():
            is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list)
            attr = inspect.getattr_static(runtime_cls, mname)
            if is_property:
                assert inspect.isdatadescriptor(attr), f"{name}.{mname} should be a property"
                continue
            runtime_sig = inspect.signature(getattr(runtime_cls, mname))
            stub_params = [a.arg for a in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs]
            runtime_params = list(runtime_sig.parameters)
            if stub_params and stub_params[0] == "self" and (not runtime_params or runtime_params[0] != "self"):
                stub_params = stub_params[1:]
            assert stub_params == runtime_params, f"{name}.{mname}: stub {stub_params}, module {runtime_params}"
            stub_kwonly = [a.arg for a in fn.args.kwonlyargs]
            runtime_kwonly = [p.name for p in runtime_sig.parameters.values() if p.kind is inspect.Parameter.KEYWORD_ONLY]
            assert stub_kwonly == runtime_kwonly, f"{name}.{mname}"


def test_module_functions_match():
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            stub_params = [a.arg for a in node.args.posonlyargs + node.args.args + node.args.kwonlyargs]
            assert stub_params == list(inspect.signature(getattr(_core, node.name)).parameters), node.name


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy not installed")
def test_mypy_stubtest(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "adaptarm._core"], capture_output=True, text=True, timeout=600, cwd=tmp_path
    )
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy not installed")
def test_package_type_checks(tmp_path):
    # by package name, as a user's type checker sees the installed package (py.typed, _core.pyi)
    out = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache"), "-p", "adaptarm"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )
    assert out.returncode == 0, out.stdout + out.stderr
