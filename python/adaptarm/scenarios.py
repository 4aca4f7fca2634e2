"""Scenario files that ship with the package: the reference cases of the source papers.

They are compiled into the core from the repository's ``scenarios/`` folder when the package is
built, so an installed package always carries the same files as the source tree it came from
(``tests/test_sim_api.py`` checks that they are equal).

Examples
--------
>>> from adaptarm import scenarios
>>> scenarios.names()
['kco89', 'pt01', 'pt01_passivity']
>>> s = scenarios.load("kelly1989")   # an alias of "kco89"
>>> s.get("controller.kind"), s.get("sampling.period")
('kco89', 0.001)
"""

from __future__ import annotations

import os
from pathlib import Path

from ._core import Scenario, builtin_scenario_text, builtin_scenarios

__all__ = ["ALIASES", "load", "names", "text", "write"]

ALIASES = {"kelly1989": "kco89", "kco89-sim": "kco89", "pagilla2001": "pt01", "pt01-exp": "pt01"}
"""Other names of the built-in scenarios (the paper's short name, the SPEC's case name)."""


def _resolve(name: str) -> str:
    return ALIASES.get(name, name)


def names() -> list[str]:
    """The names of the built-in scenarios.

    Returns
    -------
    list of str
    """
    return builtin_scenarios()


def text(name: str) -> str:
    """The TOML text of a built-in scenario.

    Parameters
    ----------
    name : str
        A name from `names()` or an alias from `ALIASES`.

    Returns
    -------
    str

    Raises
    ------
    KeyError
        An unknown name.

    Examples
    --------
    >>> "[controller]" in text("kco89")
    True
    """
    return builtin_scenario_text(_resolve(name))


def load(name: str, *, base_dir: str | os.PathLike[str] | None = None) -> Scenario:
    """A built-in scenario, validated.

    Parameters
    ----------
    name : str
        A name from `names()` or an alias from `ALIASES`.
    base_dir : str or os.PathLike, optional
        The directory relative paths (its output file) resolve against; default the current one.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> load("kco89").duration
    2.0
    """
    return Scenario.from_toml(text(name), base_dir=base_dir)


def write(name: str, path: str | os.PathLike[str]) -> Path:
    """Writes a built-in scenario's file to ``path`` (to copy and edit); returns the path.

    Parameters
    ----------
    name : str
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text(name))
    return out
