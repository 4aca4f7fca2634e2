"""The examples in the docstrings run: the Python modules' and the compiled module's (numpydoc
`Examples` sections written in the Rust doc comments)."""

from __future__ import annotations

import doctest
import inspect

import numpy as np
import pytest

import adaptarm
import adaptarm.cli
import adaptarm.compare
import adaptarm.docs
import adaptarm.kinds
import adaptarm.plots
import adaptarm.report
import adaptarm.reproduce
import adaptarm.reproduce.kelly1989
import adaptarm.robots
import adaptarm.scenarios
import adaptarm.templates
from adaptarm import _core

MODULES = [
    adaptarm.robots,
    adaptarm.cli,
    adaptarm.compare,
    adaptarm.docs,
    adaptarm.kinds,
    adaptarm.scenarios,
    adaptarm.templates,
    adaptarm.plots,
    adaptarm.report,
    adaptarm.reproduce,
    adaptarm.reproduce.kelly1989,
]

GLOBS = {"np": np, "adaptarm": adaptarm}
FLAGS = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS


def core_docstrings():
    yield "_core", _core.__doc__ or ""
    for name in _core.__all__:
        obj = getattr(_core, name)
        yield name, getattr(obj, "__doc__", "") or ""
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for member, value in vars(obj).items():
                if not member.startswith("_"):
                    yield f"{name}.{member}", getattr(value, "__doc__", "") or ""


@pytest.mark.parametrize("module", [adaptarm, *MODULES])
def test_python_module_examples(module):
    result = doctest.testmod(module, extraglobs=GLOBS, optionflags=FLAGS, verbose=False)
    assert result.failed == 0
    assert result.attempted > 0


def test_compiled_module_examples():
    parser, runner = doctest.DocTestParser(), doctest.DocTestRunner(optionflags=FLAGS, verbose=False)
    examples = 0
    for name, doc in core_docstrings():
        test = parser.get_doctest(doc, dict(GLOBS), name, None, 0)
        examples += len(test.examples)
        runner.run(test)
    assert runner.failures == 0
    assert examples >= 8


def test_every_public_item_has_a_docstring():
    for name, doc in core_docstrings():
        assert doc.strip(), f"{name} has no docstring"
    for module in MODULES:
        for name in module.__all__:
            assert (getattr(module, name).__doc__ or "").strip(), f"{module.__name__}.{name}"
