"""The source papers' simulations reproduced: one module per paper, one face for all.

``adaptarm reproduce NAME`` runs `main` with a name of `REGISTRY`. Each reproduction module
defines

* ``TITLE``: one line, shown by ``adaptarm reproduce --list`` and the command's help;
* ``VERDICT``: the last line printed when every check holds, and when one does not;
* ``reproduce(out, *, plots=True, progress=None, plant="adaptarm") -> Outcome``: runs the
  paper's cases, writes the report, tables, runs and figures into ``out`` and says whether the
  paper's facts hold (`progress` is an ``adaptarm._progress.Progress``: ``progress.run(fraction)``
  for one run, ``progress.batch(done, total)`` for a batch; ``plant = "mujoco"`` runs every case
  against MuJoCo, `plant_scenario`).

and draws its figures and writes its report with the shared helpers of `adaptarm.plots`
(`~adaptarm.plots.new_figure`, `~adaptarm.plots.joint_axes`, `~adaptarm.plots.save_figure`, the
``plot_*`` functions) and `adaptarm.report` (`~adaptarm.report.check_lines`,
`~adaptarm.report.write_texts`). Adding a paper is one module here and one line in `REGISTRY`.

Examples
--------
>>> from adaptarm import reproduce
>>> reproduce.names()
['kelly1989', 'pagilla2001', 'zribi1991']
>>> reproduce.module("kelly1989").TITLE  # doctest: +ELLIPSIS
'Kelly, Carelli & Ortega 1989...'
"""

from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from .. import plots as _plots
from .._progress import Progress

__all__ = ["REGISTRY", "Outcome", "main", "module", "names", "plant_scenario"]

REGISTRY: dict[str, str] = {
    "kelly1989": "kelly1989",
    "pagilla2001": "pagilla2001",
    "zribi1991": "zribi1991",
}
"""The reproductions: the name ``adaptarm reproduce`` takes, and its module in this package."""


@dataclass
class Outcome:
    """What a reproduction did.

    Attributes
    ----------
    text : str
        The report (printed, and written as ``report.md``).
    written : list of pathlib.Path
        The files written, in order.
    ok : bool
        Whether every check holds.
    stopped : str, optional
        Why a run of the reproduction stopped early (then nothing else is reported).
    """

    text: str = ""
    written: list[Path] = field(default_factory=list)
    ok: bool = False
    stopped: str | None = None


def names() -> list[str]:
    """The names of the reproductions, as ``adaptarm reproduce`` takes them.

    Returns
    -------
    list of str
    """
    return list(REGISTRY)


def module(name: str) -> ModuleType:
    """The module of reproduction `name`.

    Parameters
    ----------
    name : str

    Returns
    -------
    module

    Raises
    ------
    KeyError
        An unknown name (the message lists the known ones).
    """
    if name not in REGISTRY:
        raise KeyError(f"unknown reproduction '{name}'; known: {', '.join(REGISTRY)}")
    return importlib.import_module(f"{__name__}.{REGISTRY[name]}")


def plant_scenario(scenario: Any, plant: str) -> tuple[Any, list[str]]:
    """A reproduction's scenario with ``plant.engine = plant`` (unchanged for ``"adaptarm"``) and
    the notes on what else changed (`adaptarm.mujoco_plant.scenario_with_plant`).

    Parameters
    ----------
    scenario : Scenario
    plant : {"adaptarm", "mujoco"}

    Returns
    -------
    (Scenario, list of str)
    """
    if plant == "adaptarm":
        return scenario, []
    from ..mujoco_plant import scenario_with_plant

    return scenario_with_plant(scenario, plant)


def plant_lines(scenario: Any, notes: list[str]) -> list[str]:
    """The report's lines on the plant of a reproduction run against an outside engine (none for
    adaptarm's own plant)."""
    if scenario.get("plant.engine", "adaptarm") == "adaptarm":
        return []
    from ..mujoco_plant import describe

    return [f"Plant: {describe(scenario)}.", *[f"Note: {n}." for n in notes], ""]


def main(name: str, out: str | os.PathLike[str] | None = None, *, quiet: bool = False, plots: bool = True, plant: str = "adaptarm") -> int:
    """``adaptarm reproduce NAME [--out DIR] [--plant mujoco]``: runs the reproduction, prints its
    report, the files written and its verdict; returns the exit status (0 when every check holds,
    1 when one does not or a run stopped early).

    Parameters
    ----------
    name : str
        A name of `REGISTRY`.
    out : str or os.PathLike, optional
        The output directory (default ``out/<name>``).
    quiet : bool, optional
        No progress on stderr.
    plots : bool, optional
        Write the figures (skipped, with a message, when matplotlib is missing).
    plant : {"adaptarm", "mujoco"}, optional
        What integrates the arms (default adaptarm's own plant; the default output directory is
        then ``out/<name>_mujoco``).

    Returns
    -------
    int
    """
    mod = module(name)
    plants = getattr(mod, "PLANTS", ("adaptarm", "mujoco"))
    if plant not in plants:
        print(f"adaptarm reproduce: --plant {plant} is not available for {name}; allowed: {', '.join(plants)}", file=sys.stderr)
        return 2
    default = name if plant == "adaptarm" else f"{name}_{plant}"
    d = Path(out) if out is not None else Path("out") / default
    plots = plots and _plots.available("reproduce")
    progress = Progress(f"adaptarm reproduce {name}", quiet=quiet)
    try:
        outcome: Outcome = mod.reproduce(d, plots=plots, progress=progress, plant=plant)
    finally:
        progress.done()
    if outcome.stopped is not None:
        print(f"adaptarm reproduce: {outcome.stopped}", file=sys.stderr)
        return 1
    print(outcome.text)
    print()
    print("wrote: " + ", ".join(str(p) for p in outcome.written))
    print(mod.VERDICT[0] if outcome.ok else mod.VERDICT[1])
    return 0 if outcome.ok else 1
