"""Scenario files that ship with the package: the reference cases of the source papers.

The single-arm ones are compiled into the core from the repository's ``scenarios/`` folder when
the package is built, so an installed package always carries the same files as the source tree it
came from (``tests/test_sim_api.py`` checks that they are equal). The cooperative ones (several
arms carrying an object, ``[[arms]]``) are the package's ``adaptarm/data/*.toml`` files, named by
their file names; they read the URDF files they name from that folder. `load` gives a `Scenario`
or a `CooperativeScenario`, and ``adaptarm run NAME`` / ``adaptarm sweep NAME`` take either.

Examples
--------
>>> from adaptarm import scenarios
>>> scenarios.names()
['kco89', 'pt01', 'pt01_passivity', 'two_panda_box', 'za91_coop']
>>> s = scenarios.load("kelly1989")   # an alias of "kco89"
>>> s.get("controller.kind"), s.get("sampling.period")
('kco89', 0.001)
>>> c = scenarios.load("zribi1991")   # an alias of "za91_coop": a cooperative scenario
>>> c.arm_names, scenarios.is_cooperative("zribi1991")
(['arm1', 'arm2'], True)
"""

from __future__ import annotations

import os
import shutil
import tomllib
from pathlib import Path
from typing import Literal, overload

from ._core import CooperativeScenario, Scenario, builtin_scenario_text, builtin_scenarios

__all__ = ["ALIASES", "data_file", "is_cooperative", "load", "names", "text", "write"]

ALIASES = {
    "kelly1989": "kco89",
    "kco89-sim": "kco89",
    "pagilla2001": "pt01",
    "pt01-exp": "pt01",
    "zribi1991": "za91_coop",
    "za91-coop": "za91_coop",
    "two-panda-box": "two_panda_box",
}
"""Other names of the built-in scenarios (the paper's short name, the SPEC's case name, the file's ``name``)."""

_DATA = Path(__file__).resolve().parent / "data"

SINGLE_ARM_NAMES = Literal["kco89", "pt01", "pt01_passivity", "kelly1989", "kco89-sim", "pagilla2001", "pt01-exp"]
"""The names and aliases of the single-arm built-ins, for type checkers (`load` gives a `Scenario`)."""

COOPERATIVE_NAMES = Literal["two_panda_box", "za91_coop", "zribi1991", "za91-coop", "two-panda-box"]
"""The names and aliases of the cooperative built-ins, for type checkers (`load` gives a
`CooperativeScenario`); ``tests/test_cooperative_scenarios.py`` holds both lists to `names`."""


def _resolve(name: str) -> str:
    return ALIASES.get(name, name)


def _cooperative() -> dict[str, Path]:
    """The cooperative scenario files of the package's data folder, by name (the file's stem)."""
    out = {}
    for f in sorted(_DATA.glob("*.toml")):
        try:
            if "arms" in tomllib.loads(f.read_text()):
                out[f.stem] = f
        except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError):
            continue
    return out


def names() -> list[str]:
    """The names of the built-in scenarios: the single-arm ones, then the cooperative ones.

    Returns
    -------
    list of str
    """
    return builtin_scenarios() + list(_cooperative())


def is_cooperative(name: str) -> bool:
    """Whether the built-in scenario `name` (or alias) is a cooperative one (several arms, ``[[arms]]``).

    Parameters
    ----------
    name : str

    Returns
    -------
    bool

    Raises
    ------
    KeyError
        An unknown name (the message lists the names).
    """
    resolved = _resolve(name)
    if resolved in _cooperative():
        return True
    if resolved in builtin_scenarios():
        return False
    raise KeyError(_unknown(name))


def _unknown(name: str) -> str:
    return f"no built-in scenario '{name}'; there are: {', '.join(names())} (aliases: {', '.join(sorted(ALIASES))})"


def data_file(name: str) -> Path | None:
    """The file of a cooperative built-in scenario in the installed package (``None`` for a
    single-arm one, which is compiled into the core).

    Parameters
    ----------
    name : str

    Returns
    -------
    pathlib.Path or None

    Raises
    ------
    KeyError
        An unknown name.
    """
    return _cooperative()[_resolve(name)] if is_cooperative(name) else None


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
    >>> "[controller]" in text("kco89"), "[[arms]]" in text("za91_coop")
    (True, True)
    """
    file = data_file(name)
    return file.read_text() if file is not None else builtin_scenario_text(_resolve(name))


@overload
def load(name: SINGLE_ARM_NAMES, *, base_dir: str | os.PathLike[str] | None = None) -> Scenario: ...
@overload
def load(name: COOPERATIVE_NAMES, *, base_dir: str | os.PathLike[str] | None = None) -> CooperativeScenario: ...
@overload
def load(name: str, *, base_dir: str | os.PathLike[str] | None = None) -> Scenario | CooperativeScenario: ...
def load(name: str, *, base_dir: str | os.PathLike[str] | None = None) -> Scenario | CooperativeScenario:
    """A built-in scenario, validated: a `Scenario`, or a `CooperativeScenario` for a cooperative one.

    Parameters
    ----------
    name : str
        A name from `names()` or an alias from `ALIASES`.
    base_dir : str or os.PathLike, optional
        The directory relative paths resolve against: a single-arm scenario's output file
        (default the current directory), a cooperative one's URDF files (default the package's
        data folder, where its URDFs are).

    Returns
    -------
    Scenario or CooperativeScenario

    Raises
    ------
    KeyError
        An unknown name.

    Examples
    --------
    >>> load("kco89").duration
    2.0
    >>> load("za91_coop").get("arms.arm1.kd")
    8.0
    """
    file = data_file(name)
    if file is not None:
        return CooperativeScenario.from_toml(file.read_text(), base_dir=file.parent if base_dir is None else base_dir)
    return Scenario.from_toml(text(name), base_dir=base_dir)


def write(name: str, path: str | os.PathLike[str]) -> Path:
    """Writes a built-in scenario's file to ``path`` (to copy and edit); returns the path. A
    cooperative one's URDF files (named relative to it) are copied next to it, so the copy runs
    where it is.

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
    source = data_file(name)
    if source is not None:
        for arm in tomllib.loads(source.read_text()).get("arms", []):
            urdf = arm.get("urdf")
            if isinstance(urdf, str) and not Path(urdf).is_absolute() and (source.parent / urdf).is_file():
                target = out.parent / urdf
                if not target.exists():
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source.parent / urdf, target)
    return out
