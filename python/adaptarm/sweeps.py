"""Sweeps: many runs of one scenario over grids of values, random draws and noise seeds, as a table.

A sweep is a base scenario and what varies in it:

* grids, ``FIELD=VALUES``, whose product is taken: a list (``controller.lambda=10,20,30``; values
  are TOML, so ``controller.kd=[1,2],[3,4]`` sweeps a per-joint field), a linear range
  (``lin:START:STOP:COUNT``) or a logarithmic one (``log:START:STOP:COUNT``), ranges of arrays
  elementwise (``lin:[1,1]:[5,9]:3``); ``controller.kp[1]=...`` sweeps one element of a vector
  field and keeps the others at the base scenario's values;
* ``random`` draws over ranges, ``FIELD=uniform:LOW:HIGH`` or ``FIELD=loguniform:LOW:HIGH``
  (arrays elementwise), seeded by ``seed``: the same draws for every grid point;
* ``seeds`` repeats of each point with the scenario's noise ``seed`` = 0 .. K-1.

A cooperative scenario (several arms carrying an object, ``[[arms]]``) sweeps the same way, a
field of an arm by the arm's name or index as ``--set`` takes it (``arms.arm1.kd=4,8,16``,
``arms.1.gamma=1,2``, ``arms[1].gamma=1,2``, ``load.squeeze=0,5,10``; the table's column names
the arm by name, ``arms.arm2.gamma``); its runs go through `adaptarm.simulate` over this
machine's cores.

Each run is named by a stable hash of its scenario's TOML (and of the URDF file it names): that
is what a folder keeps and what resuming looks up. Runs go in chunks through the engine's batch
(`adaptarm.simulate_batch`) on this machine or, with ``backend="ray"``, as Ray tasks on a cluster;
each finished chunk is written to the sweep folder at once, so an interruption (Ctrl-C) loses no
finished run and the same call again runs only what is missing.

The table has one row a run: ``run`` (its place in the sweep), ``id`` (its hash), the swept
values (a vector value as one column per element, ``controller.kd[0]``), ``seed``, ``status``
(``completed`` or ``stopped``), ``stop_reason``, ``stop_time`` and every metric of the run,
per joint (``rms_error_after[1]``) and as the largest over the joints (``rms_error_after``),
then ``certificate`` (``held``, ``failed``, ``not applicable`` or ``none``) and
``certificate_failed`` (which inequalities failed). A settling time of a joint that never
settled is ``inf``.

Examples
--------
>>> import adaptarm
>>> s = adaptarm.scenarios.load("kco89").with_values({"duration": 0.6})
>>> table = adaptarm.sweep(s, grid={"controller.lambda": [10, 30]}, progress=False)
>>> list(table["controller.lambda"]), list(table["status"])
([10, 30], ['completed', 'completed'])
>>> bool(table["peak_error_after"].iloc[1] == max(table["peak_error_after[0]"].iloc[1], table["peak_error_after[1]"].iloc[1]))
True
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import shutil
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ._core import AdaptarmError, CooperativeScenario, Run, Scenario, ScenarioError, SimulationError, __version__, load_scenario, simulate, simulate_batch

AnyScenario = Scenario | CooperativeScenario
"""A single-arm or a cooperative scenario: what a sweep varies."""
from ._progress import Progress

if TYPE_CHECKING:
    import pandas as pd  # type: ignore[import-untyped, import-not-found, unused-ignore]

__all__ = [
    "DEFAULT_METRIC",
    "Axis",
    "BackendError",
    "LocalBackend",
    "Outcome",
    "Range",
    "RayBackend",
    "Sweep",
    "SweepError",
    "best_run",
    "load_table",
    "metric_columns",
    "parse_grid",
    "parse_range",
    "run_chunk",
    "run_identity",
    "run_row",
    "sweep",
]

DEFAULT_METRIC = "peak_error_after"
"""The metric the best run is chosen by unless told: the largest peak position error over the
joints after ``output.metrics_after`` (smaller is better)."""

COOPERATIVE_DEFAULT_METRIC = "object_position_error_max_after"
"""What `DEFAULT_METRIC` stands for in a sweep of a cooperative scenario: the largest position
error of the object after ``output.metrics_after`` (smaller is better)."""

# a dotted path (a part may be an index, ``arms.0.kd`` or ``arms[0].kd``: a cooperative
# scenario's arm), then optionally ``[k]``, one element of a vector field
_PATH = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.(?:[A-Za-z_][A-Za-z0-9_]*|\d+)|\[\d+\](?=[.\[]))*)(?:\[(\d+)\])?$")
_RESULT_HEAD = ("status", "stop_reason", "stop_time")


class SweepError(AdaptarmError):
    """A sweep that cannot be defined or run: a bad grid or range (the message names the token),
    a point whose scenario has mistakes, a folder holding another sweep, an unknown metric."""


class BackendError(SweepError):
    """A backend that failed: Ray not installed or not reachable, a Ray task that failed after
    its retries, workers with another adaptarm or other files."""


# ---------------------------------------------------------------------------------------------
# what varies: grids and random ranges


@dataclass(frozen=True)
class Axis:
    """One swept field of a grid: a dotted path (``controller.kp``, or one element of a vector
    field, ``controller.kp[1]``) and its values, in order.

    Attributes
    ----------
    path : str
        The field, as given.
    values : tuple
        Its values (numbers, strings or tuples of numbers for a vector field).
    spacing : {"list", "lin", "log"}
        How the values were given (``log`` draws its plots on a log axis).
    text : str
        The grid as written (``controller.lambda=log:1:100:5``).
    """

    path: str
    values: tuple[Any, ...]
    spacing: str = "list"
    text: str = ""


@dataclass(frozen=True)
class Range:
    """One field drawn at random: ``uniform`` or ``loguniform`` between ``low`` and ``high``
    (arrays of the same length elementwise, each element drawn on its own).

    Attributes
    ----------
    path : str
    distribution : {"uniform", "loguniform"}
    low, high : float or tuple of float
    text : str
        The range as written (``adaptation.gamma=loguniform:0.01:1``).
    """

    path: str
    distribution: str
    low: float | tuple[float, ...]
    high: float | tuple[float, ...]
    text: str = ""


def _split_top(text: str) -> list[str]:
    """Splits at commas outside brackets and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for i, c in enumerate(text):
        if quote:
            if c == quote:
                quote = ""
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _split_colons(text: str) -> list[str]:
    """Splits at colons outside brackets."""
    parts, depth, start = [], 0, 0
    for i, c in enumerate(text):
        if c == "[":
            depth += 1
        elif c == "]":
            depth -= 1
        elif c == ":" and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _toml_value(text: str) -> Any:
    """A value written as TOML (``20``, ``[1, 2]``, ``"rk4"``), else the text itself as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _plain(value: Any) -> Any:
    """Lists as tuples (hashable, comparable), everything else as it is."""
    if isinstance(value, list):
        return tuple(_plain(v) for v in value)
    return value


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _numbers(text: str, what: str, where: str, form: str) -> tuple[np.ndarray, bool, bool]:
    """A number or an array of numbers: (values as a 1-D array, whether it was an array, whether
    every entry was written as a whole number)."""
    value = _toml_value(text) if text else text
    items = value if isinstance(value, list) else [value]
    if not items or not all(_is_number(v) for v in items):
        raise SweepError(f"{where}: {what} {text!r} is not a number (or a [..] array of numbers); {form}")
    return np.array(items, dtype=float), isinstance(value, list), all(isinstance(v, int) for v in items)


def _tidy(x: float) -> float:
    """A computed grid value rounded to 12 significant digits (``0.1``, not ``0.10000000000000002``)."""
    return float(f"{x:.12g}")


def _spaced(kind: str, parts: list[str], where: str) -> list[Any]:
    form = f"{kind}:START:STOP:COUNT, e.g. {'lin:10:50:5' if kind == 'lin' else 'log:0.01:1:5'} (START and STOP numbers or [..] arrays, COUNT a whole number >= 1)"
    if len(parts) != 4:
        raise SweepError(f"{where}: {':'.join(parts)!r} has {len(parts) - 1} parts after '{kind}'; {form}")
    a, a_vec, a_int = _numbers(parts[1], "START", where, form)
    b, b_vec, b_int = _numbers(parts[2], "STOP", where, form)
    count = _toml_value(parts[3])
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise SweepError(f"{where}: COUNT {parts[3]!r} is not a whole number >= 1; {form}")
    if a_vec != b_vec or a.size != b.size:
        raise SweepError(f"{where}: START {parts[1]!r} and STOP {parts[2]!r} are not the same shape; {form}")
    if kind == "log" and (np.any(a <= 0) or np.any(b <= 0)):
        raise SweepError(f"{where}: log ranges need START and STOP > 0, given {parts[1]!r} and {parts[2]!r}; {form}")
    rows = []
    for i in range(count):
        f = i / (count - 1) if count > 1 else 0.0
        if i == count - 1 and count > 1:
            rows.append(b.copy())
        elif i == 0:
            rows.append(a.copy())
        elif kind == "lin":
            rows.append(np.array([_tidy(x) for x in a + f * (b - a)]))
        else:
            rows.append(np.array([_tidy(x) for x in a * (b / a) ** f]))
    whole = a_int and b_int and kind == "lin" and all(np.all(r == np.round(r)) for r in rows)
    out: list[Any] = []
    for r in rows:
        vals: list[Any] = [int(x) for x in r] if whole else [float(x) for x in r]
        out.append(tuple(vals) if a_vec else vals[0])
    return out


def _check_path(path: str, where: str) -> None:
    if not _PATH.match(path):
        raise SweepError(f"{where}: {path!r} is not a field path; give a dotted path such as controller.lambda, one element of a vector field, controller.kp[1], or a field of a cooperative scenario's arm, arms.arm1.kd (arms.0.kd, arms[0].kd)")


def parse_grid(text: str) -> Axis:
    """One grid, ``FIELD=VALUES``, as an `Axis`.

    VALUES are comma-separated items, each a TOML value (``10``, ``[1, 2]``, ``"rk4"``; bare
    words are strings) or a range: ``lin:START:STOP:COUNT`` (evenly spaced, ends included; whole
    numbers stay whole when every value is), ``log:START:STOP:COUNT`` (a geometric sequence;
    START, STOP > 0). START and STOP may be arrays of one length, spaced elementwise. Computed
    values are rounded to 12 significant digits.

    Parameters
    ----------
    text : str
        For example ``controller.lambda=10,20,30``, ``adaptation.gamma=log:0.01:1:5``,
        ``controller.kd=[1,2],[3,4]``, ``controller.kp[0]=lin:100:900:3``.

    Returns
    -------
    Axis

    Raises
    ------
    SweepError
        No ``=``, no values, a bad field path or a bad range; the message names the token.

    Examples
    --------
    >>> parse_grid("controller.lambda=log:1:100:3").values
    (1.0, 10.0, 100.0)
    >>> parse_grid("controller.kd=[1,2],[3,4]").values
    ((1, 2), (3, 4))
    >>> parse_grid("sampling.substeps=lin:1:4:4").values
    (1, 2, 3, 4)
    """
    where = f"grid {text!r}"
    if "=" not in text:
        raise SweepError(f"{where}: give FIELD=VALUES, e.g. controller.lambda=10,20,30 or adaptation.gamma=log:0.01:1:5")
    path, spec = (s.strip() for s in text.split("=", 1))
    _check_path(path, where)
    if not spec:
        raise SweepError(f"{where}: no values after '='; give e.g. {path}=1,2,3 or {path}=lin:1:3:3")
    values: list[Any] = []
    items = _split_top(spec)
    spacing = "list"
    for item in items:
        if not item:
            raise SweepError(f"{where}: an empty value between commas in {spec!r}")
        head = item.split(":", 1)[0]
        if head in ("lin", "log") and ":" in item:
            values += _spaced(head, _split_colons(item), where)
            spacing = head if len(items) == 1 else "list"
        else:
            values.append(_plain(_toml_value(item)))
    return Axis(path, tuple(values), spacing, text)


def parse_range(text: str) -> Range:
    """One random range, ``FIELD=uniform:LOW:HIGH`` or ``FIELD=loguniform:LOW:HIGH``, as a
    `Range` (LOW and HIGH numbers or arrays of one length, drawn elementwise; loguniform needs
    LOW, HIGH > 0).

    Parameters
    ----------
    text : str

    Returns
    -------
    Range

    Raises
    ------
    SweepError
        The message names the token that is wrong.

    Examples
    --------
    >>> parse_range("adaptation.gamma=loguniform:0.01:1")
    Range(path='adaptation.gamma', distribution='loguniform', low=0.01, high=1.0, text='adaptation.gamma=loguniform:0.01:1')
    """
    where = f"range {text!r}"
    form = "give FIELD=uniform:LOW:HIGH or FIELD=loguniform:LOW:HIGH (LOW and HIGH numbers or [..] arrays of one length)"
    if "=" not in text:
        raise SweepError(f"{where}: {form}")
    path, spec = (s.strip() for s in text.split("=", 1))
    _check_path(path, where)
    parts = _split_colons(spec)
    if parts[0] not in ("uniform", "loguniform"):
        raise SweepError(f"{where}: unknown distribution {parts[0]!r}; allowed: uniform, loguniform; {form}")
    if len(parts) != 3:
        raise SweepError(f"{where}: {spec!r} has {len(parts) - 1} parts after '{parts[0]}'; {form}")
    lo, lo_vec, _ = _numbers(parts[1], "LOW", where, form)
    hi, hi_vec, _ = _numbers(parts[2], "HIGH", where, form)
    if lo_vec != hi_vec or lo.size != hi.size:
        raise SweepError(f"{where}: LOW {parts[1]!r} and HIGH {parts[2]!r} are not the same shape; {form}")
    if np.any(hi < lo):
        raise SweepError(f"{where}: HIGH {parts[2]!r} is below LOW {parts[1]!r}")
    if parts[0] == "loguniform" and np.any(lo <= 0):
        raise SweepError(f"{where}: loguniform needs LOW > 0, given {parts[1]!r}")
    low: float | tuple[float, ...] = tuple(float(x) for x in lo) if lo_vec else float(lo[0])
    high: float | tuple[float, ...] = tuple(float(x) for x in hi) if hi_vec else float(hi[0])
    return Range(path, parts[0], low, high, text)


def _axis_of(path: str, values: Any) -> Axis:
    """A grid given in Python: a list of values, or the text of VALUES (``"log:1:100:5"``)."""
    if isinstance(values, Axis):
        return values
    if isinstance(values, str):
        return parse_grid(f"{path}={values}")
    _check_path(path, f"grid {path!r}")
    if isinstance(values, np.ndarray):
        values = values.tolist()
    items = tuple(_plain(v.tolist() if isinstance(v, np.ndarray) else v.item() if isinstance(v, np.generic) else v) for v in values)
    if not items:
        raise SweepError(f"grid {path!r}: no values")
    return Axis(path, items, "list", f"{path}={','.join(str(v) for v in items)}")


def _range_of(path: str, spec: Any) -> Range:
    if isinstance(spec, Range):
        return spec
    if isinstance(spec, str):
        return parse_range(f"{path}={spec}")
    if isinstance(spec, (tuple, list)) and len(spec) == 3 and isinstance(spec[0], str):
        return parse_range(f"{path}={spec[0]}:{json.dumps(_listify(spec[1]))}:{json.dumps(_listify(spec[2]))}")
    raise SweepError(f"range {path!r}: give 'uniform:LOW:HIGH', 'loguniform:LOW:HIGH' or (distribution, low, high), not {spec!r}")


def _listify(x: Any) -> Any:
    return [float(v) for v in x] if isinstance(x, (list, tuple, np.ndarray)) else float(x)


def _base_of(field_path: str) -> tuple[str, int | None]:
    m = _PATH.match(field_path)
    assert m is not None
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


def _arm_path(base: CooperativeScenario, path: str, where: str) -> str:
    """The one spelling of a swept field of a cooperative scenario: its arm by name, as
    `CooperativeScenario.field_path` (the reader of ``--set`` and `with_values`) gives it
    (``arms.0.kd``, ``arms[0].kd`` -> ``arms.arm1.kd``), and the element index, if any, kept."""
    name, index = _base_of(path)
    try:
        canonical = base.field_path(name)
    except ScenarioError as e:
        raise SweepError(f"{where}: {e}") from None
    return canonical if index is None else f"{canonical}[{index}]"


def _columns_of(path: str, value: Any) -> dict[str, Any]:
    """The table columns of one swept value: one column, or one per element of a vector."""
    if isinstance(value, tuple):
        return {f"{path}[{i}]": v for i, v in enumerate(value)}
    return {path: value}


def _urdf_digest(scenario: AnyScenario, cache: dict[str, str]) -> str:
    """sha256 of the URDF file a scenario's robot names, or of its arms' URDF files one after
    another ('' for closed-form arms)."""
    if isinstance(scenario, CooperativeScenario):
        urdfs = [scenario.get(f"arms.{name}.urdf") for name in scenario.arm_names]
    else:
        urdfs = [scenario.get("robot.urdf")]
    digests = []
    for urdf in urdfs:
        if not urdf:
            continue
        path = Path(urdf)
        if not path.is_absolute():
            path = Path(scenario.base_dir) / path
        key = str(path)
        if key not in cache:
            try:
                cache[key] = hashlib.sha256(path.read_bytes()).hexdigest()
            except OSError:
                cache[key] = "missing"
        digests.append(cache[key])
    return ",".join(digests)


def run_identity(text: str, urdf_digest: str = "") -> str:
    """The identity of a run: the first 16 hex digits of the sha256 of its scenario's TOML text
    (`Scenario.to_toml`, every default filled in) and of the URDF file its robot names.

    Parameters
    ----------
    text : str
        The scenario's TOML.
    urdf_digest : str, optional
        sha256 of the URDF file ('' for a closed-form arm).

    Returns
    -------
    str

    Examples
    --------
    >>> a = run_identity(adaptarm.scenarios.load("kco89").to_toml())
    >>> len(a), a == run_identity(adaptarm.scenarios.load("kco89").to_toml())
    (16, True)
    """
    h = hashlib.sha256(text.encode())
    if urdf_digest:
        h.update(b"\0urdf:" + urdf_digest.encode())
    return h.hexdigest()[:16]


@dataclass
class _Point:
    """One run of a sweep: its table columns, the changes to the base scenario, and once built,
    its scenario, TOML and identity."""

    columns: dict[str, Any]
    changes: dict[str, Any]
    scenario: AnyScenario | None = None
    text: str = ""
    id: str = ""


@dataclass
class Sweep:
    """A sweep's definition: the base scenario, its grids (a product), random ranges and draws,
    noise-seed repeats.

    Runs are ordered with the first grid slowest, then the random draws, then the seeds.

    Attributes
    ----------
    base : Scenario or CooperativeScenario
    grid : list of Axis
    ranges : list of Range
    draws : int
        Number of random draws (0: none).
    seeds : int
        Repeats of each point with ``seed`` = 0 .. seeds-1 (1: the base scenario's seed).
    seed : int
        Seed of the random draws.

    Examples
    --------
    >>> s = adaptarm.scenarios.load("kco89")
    >>> sw = Sweep.define(s, grid={"controller.lambda": [10, 20], "adaptation.gamma": "log:0.1:1:3"}, seeds=2)
    >>> len(sw.points()), sw.fields
    (12, ['controller.lambda', 'adaptation.gamma', 'seed'])
    """

    base: AnyScenario
    grid: list[Axis] = field(default_factory=list)
    ranges: list[Range] = field(default_factory=list)
    draws: int = 0
    seeds: int = 1
    seed: int = 0
    _built: list[_Point] | None = field(default=None, init=False, repr=False)

    @classmethod
    def define(
        cls,
        scenario: AnyScenario | str | os.PathLike[str] | Mapping[str, Any],
        grid: Mapping[str, Any] | Sequence[str | Axis] | None = None,
        *,
        random: int = 0,
        ranges: Mapping[str, Any] | Sequence[str | Range] | None = None,
        seeds: int = 1,
        seed: int = 0,
    ) -> Sweep:
        """A sweep from Python values or command-line texts.

        Parameters
        ----------
        scenario : Scenario, CooperativeScenario, path, built-in name or dict
            The base scenario (a file or dict with ``[[arms]]``: a cooperative one).
        grid : mapping of field to values, or sequence of ``FIELD=VALUES`` texts, optional
            Values are a list (``[10, 20]``, ``[[1, 2], [3, 4]]`` for a vector field) or the
            text of VALUES (``"log:0.01:1:5"``, see `parse_grid`).
        random : int, optional
            Number of random draws over `ranges`.
        ranges : mapping of field to range, or sequence of ``FIELD=DIST:LOW:HIGH`` texts, optional
            A range is ``"uniform:LOW:HIGH"``, ``"loguniform:LOW:HIGH"`` or
            ``("uniform", low, high)`` (see `parse_range`).
        seeds : int, optional
        seed : int, optional

        Returns
        -------
        Sweep

        Raises
        ------
        SweepError
            A bad grid or range, a field given twice, ranges without draws or draws without
            ranges, ``seeds`` < 1.
        """
        base = _scenario(scenario)
        axes = [parse_grid(g) if isinstance(g, str) else g for g in grid] if isinstance(grid, Sequence) else [_axis_of(k, v) for k, v in (grid or {}).items()]
        rs = [parse_range(r) if isinstance(r, str) else r for r in ranges] if isinstance(ranges, Sequence) else [_range_of(k, v) for k, v in (ranges or {}).items()]
        if isinstance(base, CooperativeScenario):
            axes = [replace(a, path=_arm_path(base, a.path, f"grid {a.text or a.path!r}")) for a in axes]
            rs = [replace(r, path=_arm_path(base, r.path, f"range {r.text or r.path!r}")) for r in rs]
        out = cls(base, axes, rs, int(random), int(seeds), int(seed))
        out._check()
        return out

    def _check(self) -> None:
        if isinstance(self.seeds, bool) or self.seeds < 1:
            raise SweepError(f"seeds must be a whole number >= 1 (the repeats of each point), given {self.seeds!r}")
        if self.draws < 0:
            raise SweepError(f"random must be a whole number >= 0 (the number of draws), given {self.draws!r}")
        if self.draws and not self.ranges:
            raise SweepError(f"{self.draws} random draws but no ranges to draw from: give ranges such as adaptation.gamma=loguniform:0.01:1")
        if self.ranges and not self.draws:
            raise SweepError("ranges given but no random draws: give the number of draws (random=N, --random N)")
        given = [(a.path, f"grid {a.path!r}") for a in self.grid] + [(r.path, f"range {r.path!r}") for r in self.ranges]
        if self.seeds > 1:
            given.append(("seed", "seeds (the repeats)"))
        whole: dict[str, str] = {}  # field -> what sweeps all of it
        elements: dict[str, str] = {}  # field -> what sweeps one of its elements
        exact: dict[str, str] = {}
        for path, source in given:
            name, index = _base_of(path)
            other = whole.get(name) or (elements.get(name) if index is None else exact.get(path))
            if other is not None:
                raise SweepError(f"{path!r} is swept twice: by {other} and by {source}; a field takes one grid, one range or the seeds")
            exact[path] = source
            if index is None:
                whole[name] = source
            else:
                elements.setdefault(name, source)

    @property
    def fields(self) -> list[str]:
        """The swept fields as given (grids, then ranges, then ``seed`` when repeated)."""
        return [a.path for a in self.grid] + [r.path for r in self.ranges] + (["seed"] if self.seeds > 1 else [])

    def _draws(self) -> list[dict[str, Any]]:
        """The random draws: one mapping of field to value per draw, reproducible by `seed`."""
        if not self.draws:
            return [{}]
        rng = np.random.default_rng(self.seed)
        columns: dict[str, list[Any]] = {}
        for r in self.ranges:
            lo, hi = np.atleast_1d(np.asarray(r.low, dtype=float)), np.atleast_1d(np.asarray(r.high, dtype=float))
            if r.distribution == "uniform":
                x = rng.uniform(lo, hi, size=(self.draws, lo.size))
            else:
                x = np.exp(rng.uniform(np.log(lo), np.log(hi), size=(self.draws, lo.size)))
            columns[r.path] = [tuple(float(v) for v in row) if isinstance(r.low, tuple) else float(row[0]) for row in x]
        return [{p: columns[p][i] for p in columns} for i in range(self.draws)]

    def points(self) -> list[_Point]:
        """Every run of the sweep, in order, with its table columns and its changes to the base
        (not yet validated: see `build`)."""
        base_values: dict[str, Any] = {}
        out = []
        for combo in itertools.product(*[a.values for a in self.grid]):
            for draw in self._draws():
                for k in range(self.seeds):
                    assigned: list[tuple[str, Any]] = [(a.path, v) for a, v in zip(self.grid, combo)] + list(draw.items())
                    columns: dict[str, Any] = {}
                    changes: dict[str, Any] = {}
                    for path, value in assigned:
                        columns.update(_columns_of(path, value))
                        name, index = _base_of(path)
                        plain = list(value) if isinstance(value, tuple) else value
                        if index is None:
                            changes[name] = plain
                            continue
                        if name not in changes:
                            if name not in base_values:
                                base_values[name] = self.base.get(name)
                            current = base_values[name]
                            if not isinstance(current, list):
                                raise SweepError(
                                    f"{path!r}: the base scenario's {name} is {current!r}, not a list to take element {index} of; "
                                    f"sweep the whole field ({name}=[..],[..]) or write it as a list in the scenario"
                                )
                            changes[name] = list(current)
                        if index >= len(changes[name]):
                            raise SweepError(f"{path!r}: the base scenario's {name} has {len(changes[name])} elements, no element {index}")
                        changes[name][index] = plain
                    if self.seeds > 1:
                        changes["seed"] = k
                    columns["seed"] = k if self.seeds > 1 else self.base.seed
                    out.append(_Point(columns, changes))
        return out

    def build(self) -> list[_Point]:
        """Every run's validated scenario, TOML and identity (computed once and kept).

        Raises
        ------
        SweepError
            A point whose scenario has mistakes (the message names the point, its values and
            every mistake, and how many points are wrong).
        """
        if self._built is not None:
            return self._built
        points = self.points()
        bad: list[tuple[_Point, ScenarioError]] = []
        digests: dict[str, str] = {}
        for p in points:
            try:
                p.scenario = self.base.with_values(p.changes) if p.changes else self.base
            except ScenarioError as e:
                bad.append((p, e))
                continue
            p.text = p.scenario.to_toml()
            p.id = run_identity(p.text, _urdf_digest(p.scenario, digests))
        if bad:
            first, mistake = bad[0]
            values = ", ".join(f"{k} = {v}" for k, v in first.columns.items())
            raise SweepError(f"{len(bad)} of {len(points)} sweep points are not valid scenarios; the first ({values}): {mistake}")
        self._built = points
        return points

    def base_identity(self) -> str:
        """The identity (`run_identity`) of the base scenario."""
        return run_identity(self.base.to_toml(), _urdf_digest(self.base, {}))

    def describe(self) -> list[str]:
        """What is swept, one line each (for the report and the command line)."""
        lines = []
        for a in self.grid:
            shown = ", ".join(_fmt(v) for v in a.values[:8]) + (f", ... ({len(a.values)} values)" if len(a.values) > 8 else "")
            lines.append(f"{a.path} = {shown}" + (f" ({a.spacing} spaced)" if a.spacing != "list" else ""))
        for r in self.ranges:
            lines.append(f"{r.path} ~ {r.distribution}({_fmt(r.low)}, {_fmt(r.high)}), {self.draws} draws (seed {self.seed})")
        if self.seeds > 1:
            lines.append(f"seed = 0 .. {self.seeds - 1} (the scenario's noise seed; {self.seeds} repeats of each point)")
        return lines or ["nothing (one run of the base scenario)"]

    def to_json(self) -> dict[str, Any]:
        """The definition as plain data (what ``sweep.json`` holds)."""
        return {
            "grid": [{"path": a.path, "values": [list(v) if isinstance(v, tuple) else v for v in a.values], "spacing": a.spacing, "text": a.text} for a in self.grid],
            "ranges": [{"path": r.path, "distribution": r.distribution, "low": r.low, "high": r.high, "text": r.text} for r in self.ranges],
            "draws": self.draws,
            "seeds": self.seeds,
            "seed": self.seed,
        }

    def value_columns(self) -> list[str]:
        """The table's columns of swept values (a vector field one per element), then ``seed``."""
        pts = self._built if self._built is not None else self.points()
        return list(pts[0].columns) if pts else ["seed"]


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _scenario(s: AnyScenario | str | os.PathLike[str] | Mapping[str, Any]) -> AnyScenario:
    if isinstance(s, (Scenario, CooperativeScenario)):
        return s
    if isinstance(s, Mapping):
        return CooperativeScenario.from_dict(s) if "arms" in s else Scenario.from_dict(s)
    from . import scenarios

    path = Path(s)
    if not path.exists() and isinstance(s, str) and (s in scenarios.names() or s in scenarios.ALIASES):
        return scenarios.load(s)
    if is_cooperative_file(path):
        return CooperativeScenario.from_file(path)
    return load_scenario(path)


def is_cooperative_file(path: str | os.PathLike[str]) -> bool:
    """Whether `path` is a scenario file of several arms carrying an object (``[[arms]]``).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bool
    """
    p = Path(path)
    if not p.is_file():
        return False
    try:
        return "arms" in tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError):
        return False


def _is_cooperative_text(text: str) -> bool:
    try:
        return "arms" in tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return False


def simulate_many(scenarios: Sequence[AnyScenario], progress: Callable[[int, int], object] | None = None) -> list[Run | SimulationError]:
    """Runs scenarios, a failed run as its `SimulationError`: single-arm ones through the
    engine's batch (`simulate_batch`), cooperative ones through `simulate` on a thread per core
    (each run releases the GIL).

    Parameters
    ----------
    scenarios : sequence of Scenario or CooperativeScenario
    progress : callable, optional
        ``progress(done, total)`` as runs finish.

    Returns
    -------
    list of Run or SimulationError
        In input order.
    """
    if all(isinstance(x, Scenario) for x in scenarios):
        return list(simulate_batch(list(scenarios), progress=progress, errors="return"))

    def one(x: AnyScenario) -> Run | SimulationError:
        try:
            return simulate(x)
        except SimulationError as e:
            return e

    from concurrent.futures import ThreadPoolExecutor

    out: list[Run | SimulationError] = []
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for r in pool.map(one, scenarios):
            out.append(r)
            if progress is not None:
                progress(len(out), len(scenarios))
    return out


# ---------------------------------------------------------------------------------------------
# one run as a table row; one chunk of runs


def _number(x: Any, *, never: float = math.nan) -> float:
    return never if x is None else float(x)


def run_row(result: Run | SimulationError) -> dict[str, Any]:
    """A run (or a run that stopped early, as `simulate_batch` returns it) as one table row:
    status, stop reason and time, every metric per element and its largest element, the
    certificate's verdict.

    Parameters
    ----------
    result : Run or SimulationError

    Returns
    -------
    dict
        Plain Python values (str, float, None): what a Ray worker sends back.

    Examples
    --------
    >>> row = run_row(adaptarm.simulate(adaptarm.scenarios.load("kco89")))
    >>> row["status"], row["rms_error_after"] == max(row["rms_error_after[0]"], row["rms_error_after[1]"])
    ('completed', True)
    """
    run = result.run if isinstance(result, SimulationError) else result
    row: dict[str, Any] = {
        "status": run.status,
        "stop_reason": run.stop_reason or None,
        "stop_time": _number(run.stop_time),
    }
    for name, value in (run.metrics or {}).items():
        if name == "options":
            continue
        never = math.inf if name == "settling_time" else math.nan
        if isinstance(value, list):
            if not all(v is None or _is_number(v) for v in value):
                continue  # names (a cooperative run's `arms`), not numbers
            xs = [_number(v, never=never) for v in value]
            row[name] = math.nan if not xs or any(math.isnan(x) for x in xs) else max(xs)
            for i, x in enumerate(xs):
                row[f"{name}[{i}]"] = x
        elif value is None or _is_number(value):
            row[name] = _number(value, never=never)
    cert = run.certificate
    keys = ("h1_passive", "h2_output_strictly_passive", "v_l2_bound", "lyapunov_nonincreasing", "lyapunov_balance")
    if cert is None:
        row["certificate"], row["certificate_failed"] = "none", None
    else:
        checks = {k: cert[k] for k in keys if isinstance(cert.get(k), dict) and cert[k].get("applicable")}
        failed = [k for k, c in checks.items() if not c.get("held")]
        row["certificate"] = "not applicable" if not checks else "failed" if failed else "held"
        row["certificate_failed"] = ",".join(failed) or None
    return row


def run_chunk(texts: Sequence[str], base_dir: str | None = None) -> dict[str, Any]:
    """Runs scenarios given as TOML through `simulate_batch` (over this machine's cores) and
    returns their rows: what a Ray worker runs for one chunk.

    Parameters
    ----------
    texts : sequence of str
        Scenario TOML texts.
    base_dir : str, optional
        What relative paths in them (a URDF) are relative to.

    Returns
    -------
    dict
        ``adaptarm`` (this worker's version), ``ids`` (each run's `run_identity` as the worker
        sees it, URDF included) and ``rows`` (`run_row` of each run), in input order.
    """
    scenarios: list[AnyScenario] = [CooperativeScenario.from_toml(t, base_dir=base_dir) if _is_cooperative_text(t) else Scenario.from_toml(t, base_dir=base_dir) for t in texts]
    digests: dict[str, str] = {}
    ids = [run_identity(t, _urdf_digest(s, digests)) for t, s in zip(texts, scenarios)]
    results = simulate_many(scenarios)
    return {"adaptarm": __version__, "ids": ids, "rows": [run_row(r) for r in results]}


# ---------------------------------------------------------------------------------------------
# backends


@dataclass
class _Job:
    id: str
    text: str
    scenario: AnyScenario


class _Sink(Protocol):
    def __call__(self, ids: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None: ...


class LocalBackend:
    """Runs a sweep's chunks one after another through `simulate_batch` on this machine.

    Parameters
    ----------
    chunk : int, optional
        Runs per chunk. Default: sized from the first chunk so that a chunk takes about
        `target_seconds` (an interruption loses at most that much work) and its runs' logs
        together stay under `memory_bytes`; at least one run per core, at most 1000.
    target_seconds : float, optional
    memory_bytes : int, optional
    """

    name = "local"

    def __init__(self, chunk: int | None = None, *, target_seconds: float = 2.0, memory_bytes: int = 512 * 2**20) -> None:
        if chunk is not None and (isinstance(chunk, bool) or int(chunk) < 1):
            raise SweepError(f"chunk must be a whole number >= 1 (runs per chunk), given {chunk!r}")
        self.chunk = None if chunk is None else int(chunk)
        self.target_seconds = float(target_seconds)
        self.memory_bytes = int(memory_bytes)

    def run(self, jobs: Sequence[_Job], base_dir: str, sink: _Sink, in_flight: Callable[[int], None]) -> None:
        """Runs `jobs` in chunks; after each chunk calls ``sink(ids, rows)``; while a chunk runs
        calls ``in_flight(runs of the chunk done so far)``."""
        cores = os.cpu_count() or 1
        size = self.chunk or max(2 * cores, 8)
        per_run_bytes = 0
        i = 0
        while i < len(jobs):
            part = jobs[i : i + size]
            t0 = time.monotonic()
            try:
                results = simulate_many([j.scenario for j in part], progress=lambda done, total: in_flight(done))
            except KeyboardInterrupt as e:
                # the chunk's runs that finished before Ctrl-C are kept too (`simulate_batch`
                # attaches them as ``runs``); runs cancelled mid-way or never started are left
                # for the next call
                kept = [(j, r) for j, r in zip(part, getattr(e, "runs", None) or []) if _finished(r)]
                if kept:
                    sink([j.id for j, _ in kept], [run_row(r) for _, r in kept])
                raise
            seconds = time.monotonic() - t0
            if self.chunk is None and not per_run_bytes:
                first = results[0].run if isinstance(results[0], SimulationError) else results[0]
                per_run_bytes = max(1, sum(a.nbytes for a in first.arrays().values()))
            rows = [run_row(r) for r in results]
            del results
            sink([j.id for j in part], rows)
            i += len(part)
            if self.chunk is None:
                by_time = self.target_seconds * len(part) / max(seconds, 1e-6)
                by_memory = self.memory_bytes / per_run_bytes
                size = int(min(1000, by_memory, max(cores, by_time)))
                size = max(1, size - size % cores if size > cores else size)


def _finished(result: Run | SimulationError | None) -> bool:
    """Whether an interrupted batch's entry is a run's result (completed, or stopped by the run
    itself), not a run cut short by the interruption or never started."""
    return isinstance(result, Run) or (isinstance(result, SimulationError) and result.kind != "cancelled")


class RayBackend:
    """Runs a sweep's chunks as Ray tasks (`run_chunk`, each a `simulate_batch` on its worker),
    several at once over a cluster; a task whose worker dies is run again (``max_retries``).

    Parameters
    ----------
    address : str, optional
        The cluster: ``ray://HOST:10001`` (Ray Client), ``HOST:6379`` or ``auto`` on a node of
        it. Default: ``RAY_ADDRESS`` if set, else a Ray instance started on this machine. When
        Ray is already initialised in this process, that connection is used.
    chunk : int, optional
        Runs per task. Default: about four tasks per worker slot, at most 256 runs each.
    cpus_per_task : int, optional
        CPUs each task asks for; the engine's batch on the worker uses that many threads
        (``RAYON_NUM_THREADS``).
    max_retries : int, optional
        How often a task is run again when its worker dies.
    chunk_function : callable, optional
        What a task runs (default `run_chunk`); the same signature and result.
    init : mapping, optional
        Further arguments of ``ray.init`` when this backend starts Ray.
    """

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        *,
        chunk: int | None = None,
        cpus_per_task: int = 1,
        max_retries: int = 3,
        chunk_function: Callable[[Sequence[str], str | None], dict[str, Any]] | None = None,
        init: Mapping[str, Any] | None = None,
    ) -> None:
        if chunk is not None and (isinstance(chunk, bool) or int(chunk) < 1):
            raise SweepError(f"chunk must be a whole number >= 1 (runs per Ray task), given {chunk!r}")
        if int(cpus_per_task) < 1 or int(max_retries) < 0:
            raise SweepError(f"cpus_per_task must be >= 1 and max_retries >= 0, given {cpus_per_task!r} and {max_retries!r}")
        self.address = address
        self.chunk = None if chunk is None else int(chunk)
        self.cpus_per_task = int(cpus_per_task)
        self.max_retries = int(max_retries)
        self.chunk_function = chunk_function or run_chunk
        self.init = dict(init or {})
        self.started = False

    def _ray(self) -> Any:
        try:
            import ray  # type: ignore[import-untyped, import-not-found, unused-ignore]
        except ImportError as e:
            raise BackendError("the Ray backend needs Ray: pip install 'adaptarm[ray]' (or pip install ray)") from e
        if not ray.is_initialized():
            local = self.address is None and not os.environ.get("RAY_ADDRESS")
            opts: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False} if local else {}
            opts.update(self.init)
            try:
                ray.init(address=self.address, **opts)
            except Exception as e:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ValueError...
                where = self.address or os.environ.get("RAY_ADDRESS") or "a new local instance"
                raise BackendError(f"cannot start or reach Ray at {where}: {e}") from e
            self.started = True
        return ray

    def shutdown(self) -> None:
        """Stops the Ray instance this backend started (nothing if it joined one)."""
        if self.started:
            import ray  # type: ignore[import-untyped, import-not-found, unused-ignore]

            ray.shutdown()
            self.started = False

    def run(self, jobs: Sequence[_Job], base_dir: str, sink: _Sink, in_flight: Callable[[int], None]) -> None:
        """Sends `jobs` in chunks to Ray, keeps about twice the cluster's worker slots busy and
        calls ``sink(ids, rows)`` for each chunk as it completes (in any order)."""
        ray = self._ray()
        slots = max(1, int(ray.cluster_resources().get("CPU", 1)) // self.cpus_per_task)
        size = self.chunk or max(1, min(256, math.ceil(len(jobs) / (4 * slots))))
        chunks = [jobs[i : i + size] for i in range(0, len(jobs), size)]
        task = ray.remote(self.chunk_function).options(
            name="adaptarm-sweep-chunk",
            num_cpus=self.cpus_per_task,
            max_retries=self.max_retries,
            retry_exceptions=False,
            runtime_env={"env_vars": {"RAYON_NUM_THREADS": str(self.cpus_per_task)}},
        )
        pending: dict[Any, Sequence[_Job]] = {}
        queue = list(reversed(chunks))
        try:
            while queue or pending:
                while queue and len(pending) < 2 * slots:
                    part = queue.pop()
                    pending[task.remote([j.text for j in part], base_dir)] = part
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
                in_flight(0)
                for ref in ready:
                    part = pending.pop(ref)
                    try:
                        out = ray.get(ref)
                    except ray.exceptions.RayTaskError as e:
                        raise BackendError(f"a Ray task ({len(part)} runs, the first {part[0].id}) failed: {_plain_text(e)}") from e
                    except ray.exceptions.RayError as e:
                        raise BackendError(f"a Ray task ({len(part)} runs, the first {part[0].id}) failed after {self.max_retries} retries: {_plain_text(e)}") from e
                    if out.get("adaptarm") != __version__:
                        raise BackendError(
                            f"the Ray workers run adaptarm {out.get('adaptarm')}, this process {__version__}: their results would not be this "
                            "version's; install the same adaptarm on every node"
                        )
                    ids = [j.id for j in part]
                    if list(out["ids"]) != ids:
                        wrong = next(j for j, i in zip(part, out["ids"]) if i != j.id)
                        raise BackendError(
                            f"a Ray worker sees run {wrong.id} differently (robot file {wrong.scenario.get('robot.urdf')!r} not the same there?): "
                            "every node needs the same files at the same paths"
                        )
                    sink(ids, out["rows"])
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise


def _plain_text(e: BaseException) -> str:
    """An exception's text without terminal colour codes (Ray colours its task names)."""
    return re.sub(r"\x1b\[[0-9;]*m", "", str(e))


def _backend(backend: str | LocalBackend | RayBackend, address: str | None, chunk: int | None) -> LocalBackend | RayBackend:
    if isinstance(backend, (LocalBackend, RayBackend)):
        return backend
    if backend == "local":
        if address is not None:
            raise SweepError("address is for the Ray backend (backend='ray', --backend ray)")
        return LocalBackend(chunk)
    if backend == "ray":
        return RayBackend(address, chunk=chunk)
    raise SweepError(f"unknown backend {backend!r}; allowed: 'local', 'ray'")


# ---------------------------------------------------------------------------------------------
# the folder: definition, finished chunks, results


def _pandas() -> Any:
    try:
        import pandas  # type: ignore[import-untyped, unused-ignore]
    except ImportError as e:
        raise SweepError("sweeps need pandas and pyarrow: pip install 'adaptarm[sweep]'") from e
    return pandas


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def _differences(old_toml: str, new_toml: str) -> list[str]:
    a, b = _flat(tomllib.loads(old_toml)), _flat(tomllib.loads(new_toml))
    return [f"{k}: {a.get(k, '(none)')!r} -> {b.get(k, '(none)')!r}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


class _Store:
    """Where finished runs go: a sweep folder (``sweep.json``, ``base.toml``, ``chunks/``), or
    memory when there is no folder."""

    def __init__(self, folder: str | os.PathLike[str] | None) -> None:
        self.folder = Path(folder) if folder is not None else None
        self.memory: list[Any] = []
        self.count = 0

    @property
    def chunks(self) -> Path:
        assert self.folder is not None
        return self.folder / "chunks"

    def open(self, definition: Sweep, *, restart: bool, metric: str | None) -> None:
        """Checks that the folder holds this base scenario (or nothing), records the definition."""
        if self.folder is None:
            return
        meta_path = self.folder / "sweep.json"
        base_toml = definition.base.to_toml()
        base_id = definition.base_identity()
        if meta_path.exists() and not restart:
            try:
                old = json.loads(meta_path.read_text())
            except (OSError, ValueError) as e:
                raise SweepError(f"{meta_path} cannot be read ({e}); restart to start the sweep in {self.folder} again") from e
            if old.get("base_id") != base_id:
                changed = _differences(old.get("base_toml", ""), base_toml) or ["the URDF file the robot names"]
                version = f" (it was made by adaptarm {old.get('adaptarm')}, this is {__version__})" if old.get("adaptarm") != __version__ else ""
                done = len(list(self.chunks.glob("chunk-*.parquet"))) if self.chunks.is_dir() else 0
                raise SweepError(
                    f"{self.folder} holds a sweep of another base scenario{version}; changed: " + "; ".join(changed[:6])
                    + (f" and {len(changed) - 6} more" if len(changed) > 6 else "")
                    + f". Restart (--restart, restart=True) to discard its {done} finished chunks, or choose another folder (--out)"
                )
        if restart and self.folder.exists():
            for name in ("chunks",):
                shutil.rmtree(self.folder / name, ignore_errors=True)
            for name in ("sweep.json", "results.parquet", "results.csv", "report.md", "best.npz", "best.toml"):
                (self.folder / name).unlink(missing_ok=True)
        self.chunks.mkdir(parents=True, exist_ok=True)
        for tmp in self.chunks.glob("*.tmp"):
            tmp.unlink(missing_ok=True)
        meta = {"adaptarm": __version__, "base_id": base_id, "base_dir": str(definition.base.base_dir), "metric": metric, **definition.to_json(), "base_toml": base_toml}
        _atomic_text(meta_path, json.dumps(meta, indent=2))
        _atomic_text(self.folder / "base.toml", base_toml)

    def finished(self) -> Any:
        """The rows kept so far (``id`` and result columns), one per identity."""
        pd = _pandas()
        frames = list(self.memory)
        if self.folder is not None and self.chunks.is_dir():
            files = sorted(self.chunks.glob("chunk-*.parquet"))
            self.count = max([int(f.stem.split("-")[1]) + 1 for f in files], default=0)
            frames += [pd.read_parquet(f) for f in files]
        frames = [f for f in frames if len(f)]
        if not frames:
            return pd.DataFrame({"id": pd.Series([], dtype=str)})
        return pd.concat(frames, ignore_index=True).drop_duplicates("id", keep="first")

    def append(self, ids: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
        """Keeps one finished chunk (written atomically: a file is whole or absent)."""
        pd = _pandas()
        frame = pd.DataFrame([{"id": i, **r} for i, r in zip(ids, rows)])
        for c in ("stop_reason", "certificate_failed"):
            if c in frame:
                frame[c] = frame[c].astype(object).where(frame[c].notna(), None)
        if self.folder is None:
            self.memory.append(frame)
            return
        final = self.chunks / f"chunk-{self.count:05d}.parquet"
        tmp = final.with_suffix(".tmp")
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, final)
        self.count += 1


def _atomic_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text if text.endswith("\n") else text + "\n")
    os.replace(tmp, path)


def _table(definition: Sweep, finished: Any) -> Any:
    """The sweep's table: its points (in order) joined with the rows finished for them; points
    without a row are left out."""
    pd = _pandas()
    points = definition.build()
    cols: dict[str, list[Any]] = {"run": list(range(len(points))), "id": [p.id for p in points]}
    for name in definition.value_columns():
        values = [p.columns.get(name) for p in points]
        cols[name] = values
    frame = pd.DataFrame(cols)
    for name in definition.value_columns():
        vals = cols[name]
        if all(_is_number(v) for v in vals):
            frame[name] = frame[name].astype("int64" if all(isinstance(v, int) for v in vals) else "float64")
        else:
            frame[name] = frame[name].map(lambda v: _fmt(v) if not isinstance(v, str) else v).astype(str)
    table = frame.merge(finished, on="id", how="inner", sort=False)
    return table.sort_values("run", kind="stable").reset_index(drop=True)


def metric_columns(table: Any) -> list[str]:
    """The metric columns of a sweep table (every column after ``stop_time`` except the
    certificate's)."""
    cols = list(table.columns)
    start = cols.index("stop_time") + 1 if "stop_time" in cols else len(cols)
    return [c for c in cols[start:] if not c.startswith("certificate")]


def best_run(table: Any, metric: str = DEFAULT_METRIC, *, maximize: bool = False) -> Any:
    """The best completed run of a sweep table by `metric` (smallest, or largest with
    `maximize`), or None when no completed run has a finite value.

    Parameters
    ----------
    table : pandas.DataFrame
    metric : str, optional
        A column: a metric's largest element (``peak_error_after``), one element
        (``peak_error_after[1]``) or a scalar metric (``parameter_error_relative``).
    maximize : bool, optional

    Returns
    -------
    pandas.Series or None

    Raises
    ------
    SweepError
        `metric` is not a column of the table (the message lists them).
    """
    if metric not in table.columns:
        raise SweepError(f"unknown metric {metric!r}; the table has: {', '.join(metric_columns(table))}")
    ok = table[(table["status"] == "completed") & np.isfinite(table[metric].astype(float))]
    if not len(ok):
        return None
    i = ok[metric].idxmax() if maximize else ok[metric].idxmin()
    return table.loc[i]


def load_table(folder: str | os.PathLike[str]) -> Any:
    """A sweep folder's table (``results.parquet``), or a results file itself (``.parquet`` or
    ``.csv``) as a pandas DataFrame.

    Parameters
    ----------
    folder : str or os.PathLike

    Returns
    -------
    pandas.DataFrame
    """
    pd = _pandas()
    path = Path(folder)
    if path.is_dir():
        path = path / "results.parquet"
    if path.suffix == ".csv":
        # pandas 3 reads floats exactly by default; before, only the round-trip parser did
        exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        return pd.read_csv(path, **exact)
    return pd.read_parquet(path)


# ---------------------------------------------------------------------------------------------
# progress


class _Display:
    """Runs done of the whole sweep on stderr with a time estimate: tqdm on a terminal when it is
    installed, else the command line's own lines; and the caller's callback."""

    def __init__(self, total: int, done: int, show: bool, callback: Callable[[int, int], object] | None, label: str) -> None:
        self.total, self.done, self.callback = total, done, callback
        self.bar: Any = None
        self.plain: Progress | None = None
        self.start_done = done
        if show:
            try:
                if not sys.stderr.isatty():
                    raise ImportError
                from tqdm import tqdm  # type: ignore[import-untyped, import-not-found, unused-ignore]

                self.bar = tqdm(total=total, initial=done, unit="run", desc=label, file=sys.stderr, dynamic_ncols=True, smoothing=0.1)
            except ImportError:
                resumed = f" ({done} already done)" if done else ""
                self.plain = Progress(f"{label}{resumed}")
        self.shown = done

    def update(self, done: int) -> None:
        done = min(done, self.total)
        if done == self.shown:
            return
        if self.bar is not None:
            self.bar.update(done - self.shown)
        if self.plain is not None:
            self.plain.batch(done - self.start_done, self.total - self.start_done)
        self.shown = done
        if self.callback is not None:
            self.callback(done, self.total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        if self.plain is not None:
            self.plain.done()


# ---------------------------------------------------------------------------------------------
# the sweep


@dataclass
class Outcome:
    """What a sweep did, beside its table.

    Attributes
    ----------
    total : int
        Runs of the sweep.
    resumed : int
        Runs found finished in the folder.
    ran : int
        Runs run by this call (a run that two points share counts once).
    done : int
        Runs of the sweep finished now (found or run).
    seconds : float
    files : list of pathlib.Path
        What was written.
    best : pandas.Series or None
        The best run's row.
    report : str
        The text of ``report.md``.
    metric : str or None
        What the best run was chosen by (None: no metric, no best run).
    """

    total: int = 0
    resumed: int = 0
    ran: int = 0
    done: int = 0
    seconds: float = 0.0
    files: list[Path] = field(default_factory=list)
    best: Any = None
    report: str = ""
    metric: str | None = DEFAULT_METRIC


def sweep(
    scenario: Sweep | AnyScenario | str | os.PathLike[str] | Mapping[str, Any],
    grid: Mapping[str, Any] | Sequence[str] | None = None,
    *,
    random: int = 0,
    ranges: Mapping[str, Any] | Sequence[str] | None = None,
    seeds: int = 1,
    seed: int = 0,
    folder: str | os.PathLike[str] | None = None,
    backend: str | LocalBackend | RayBackend = "local",
    address: str | None = None,
    metric: str | None = DEFAULT_METRIC,
    chunk: int | None = None,
    restart: bool = False,
    plots: bool = True,
    progress: bool | Callable[[int, int], object] = True,
    outcome: Outcome | None = None,
) -> Any:
    """Runs a sweep of a scenario and returns its table (one row a run) as a pandas DataFrame.

    With a `folder` it keeps every finished chunk there as it completes and, at the end, writes
    ``results.parquet`` and ``results.csv`` (the table), plots (``lines_FIELD.png`` for a grid
    field, ``heatmap_X_Y.png`` for two, ``histogram_METRIC.png`` and ``scatter_METRIC.png`` over
    random draws or seeds), ``report.md`` naming the best run by `metric`, that run
    (``best.npz``, run again: the same run bit for bit) and its scenario (``best.toml``). A
    second call with the same folder runs only the runs not yet there; runs of a changed grid
    that are already there are reused.

    Parameters
    ----------
    scenario : Scenario, path, built-in name, dict or Sweep
        The base scenario (or a whole definition, `Sweep.define`).
    grid : mapping of field to values, or sequence of ``FIELD=VALUES`` texts, optional
        The grids, whose product is swept (see `Sweep.define`, `parse_grid`).
    random : int, optional
        Number of random draws over `ranges` (the same draws for every grid point).
    ranges : mapping or sequence, optional
        ``{"adaptation.gamma": "loguniform:0.01:1"}`` or ``["adaptation.gamma=loguniform:0.01:1"]``.
    seeds : int, optional
        Repeats of each point with ``seed`` = 0 .. seeds-1.
    seed : int, optional
        Seed of the random draws.
    folder : str or os.PathLike, optional
        The sweep folder (none: nothing written, nothing resumed).
    backend : {"local", "ray"} or a backend, optional
        ``"local"``: chunks through `simulate_batch` here; ``"ray"``: chunks as Ray tasks
        (`RayBackend`), the same results bit for bit.
    address : str, optional
        The Ray cluster (``ray://HOST:10001``); default ``RAY_ADDRESS``, else a local instance.
    metric : str or None, optional
        What the best run is chosen by, smaller better (default the largest
        ``peak_error_after`` over the joints). None: no best run (the table and the report
        only); a cooperative sweep whose runs have no `DEFAULT_METRIC` takes None when the default
        is left as it is.
    chunk : int, optional
        Runs per chunk (default: local, about 2 s of work; Ray, about four tasks per worker).
    restart : bool, optional
        Discard what the folder holds and start again.
    plots : bool, optional
        Write the plots (with a folder and matplotlib).
    progress : bool or callable, optional
        True: a progress bar with a time estimate on stderr; a callable: called as
        ``progress(done, total)`` (runs of the whole sweep, those found done included).
    outcome : Outcome, optional
        Filled in with what the sweep did (runs found done, run, files written).

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    SweepError
        A bad definition, a point with mistakes, a folder holding a sweep of another base
        scenario (unless `restart`), an unknown `metric`, a failed Ray task.
    KeyboardInterrupt
        Ctrl-C (or an exception from `progress`): the finished chunks stay in the folder, the
        table of the runs finished so far is written and attached as ``.table``.
    """
    t0 = time.monotonic()
    out = outcome if outcome is not None else Outcome()
    if isinstance(scenario, Sweep):
        if grid or random or ranges or seeds != 1 or seed != 0:
            raise SweepError("a Sweep already holds its grids, ranges and seeds: give them to Sweep.define, not again to sweep()")
        definition = scenario
    else:
        definition = Sweep.define(scenario, grid, random=random, ranges=ranges, seeds=seeds, seed=seed)
    engine = _backend(backend, address, chunk)
    points = definition.build()
    if metric == DEFAULT_METRIC and isinstance(definition.base, CooperativeScenario):
        metric = COOPERATIVE_DEFAULT_METRIC
    store = _Store(folder)
    store.open(definition, restart=restart, metric=metric)
    finished = store.finished()
    done_ids = set(finished["id"])
    jobs: list[_Job] = []
    queued: set[str] = set()
    for p in points:
        if p.id not in done_ids and p.id not in queued:
            assert p.scenario is not None
            jobs.append(_Job(p.id, p.text, p.scenario))
            queued.add(p.id)
    out.total = len(points)
    counts: dict[str, int] = {}
    for p in points:
        counts[p.id] = counts.get(p.id, 0) + 1
    out.resumed = sum(counts[i] for i in done_ids if i in counts)
    display = _Display(
        out.total,
        out.resumed,
        progress is True,
        progress if callable(progress) else None,
        f"adaptarm sweep {definition.base.name}",
    )
    sunk = [out.resumed]
    out.done = out.resumed
    # a cooperative run's metrics are its own: the default metric only where its runs have it
    optional_metric = metric == COOPERATIVE_DEFAULT_METRIC and isinstance(definition.base, CooperativeScenario)
    chosen: list[str | None] = [metric]
    if len(finished.columns) > 1:
        if optional_metric and metric not in finished.columns:
            chosen[0] = None
        _check_metric(finished.columns, chosen[0])

    def sink(ids: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
        store.append(ids, rows)
        sunk[0] += sum(counts[i] for i in ids)
        out.ran += len(ids)
        out.done = sunk[0]
        if optional_metric and rows and metric not in rows[0]:
            chosen[0] = None
        if rows:
            _check_metric(rows[0].keys(), chosen[0])
        display.update(sunk[0])

    def in_flight(n: int) -> None:
        display.update(sunk[0] + n)

    try:
        try:
            if jobs:
                engine.run(jobs, str(definition.base.base_dir), sink, in_flight)
        finally:
            display.close()
    except KeyboardInterrupt as e:
        table = _table(definition, store.finished())
        if store.folder is not None:
            out.files += _write_table(store.folder, table)
        e.table = table  # type: ignore[attr-defined]
        out.seconds = time.monotonic() - t0
        raise
    table = _table(definition, store.finished())
    metric = out.metric = chosen[0]
    best = best_run(table, metric) if len(table) and metric is not None else None
    out.best = best
    if store.folder is not None:
        out.files += _write_table(store.folder, table)
        out.seconds = time.monotonic() - t0
        out.files += _write_outputs(store.folder, definition, table, metric, best, out, plots)
    out.seconds = time.monotonic() - t0
    return table


def _check_metric(columns: Iterable[str], metric: str | None) -> None:
    cols = list(columns)
    if metric is not None and metric not in cols:
        metrics = [c for c in cols[cols.index("stop_time") + 1 :] if not c.startswith("certificate")] if "stop_time" in cols else cols
        raise SweepError(f"unknown metric {metric!r}; the runs have: {', '.join(metrics)} (the finished runs are kept)")


def _write_table(folder: Path, table: Any) -> list[Path]:
    files = [folder / "results.parquet", folder / "results.csv"]
    tmp = files[0].with_name("results.parquet.tmp")
    table.to_parquet(tmp, index=False)
    os.replace(tmp, files[0])
    tmp = files[1].with_name("results.csv.tmp")
    table.to_csv(tmp, index=False)
    os.replace(tmp, files[1])
    return files


def _shown_metrics(table: Any, metric: str) -> list[str]:
    wanted = [metric, "peak_error_after", "rms_error_after", "torque_peak", "settling_time", "parameter_error_relative"]
    return [m for i, m in enumerate(wanted) if m in table.columns and m not in wanted[:i]]


def _md_row(cells: Iterable[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _cell(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "-" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def _report(definition: Sweep, table: Any, metric: str | None, best: Any, out: Outcome, files: Sequence[str]) -> str:
    base = definition.base
    values = definition.value_columns()
    n = len(table)
    completed = int((table["status"] == "completed").sum())
    reasons = table.loc[table["status"] != "completed", "stop_reason"].fillna("?").value_counts()
    lines = [
        f"# Sweep of {base.name}: {n} runs",
        "",
        f"Base scenario: {base.name} (`base.toml`, identity {definition.base_identity()}), adaptarm {__version__}.",
        "",
        "Swept:",
        "",
        *[f"* {line}" for line in definition.describe()],
        "",
        f"Runs: {n}, {completed} completed"
        + ("".join(f", {c} stopped ({r})" for r, c in reasons.items()) if len(reasons) else "")
        + f"; {out.resumed} found in the folder, {out.ran} run now in {out.seconds:.1f} s.",
        "",
    ]
    if metric is None:
        metrics = metric_columns(table) if len(table) else []
        lines += [
            "No metric chosen (`--metric`, `metric=`): no best run. The runs' metrics are the table's columns" + (f": {', '.join(metrics)}." if metrics else "."),
            "",
            "Files: " + ", ".join(f"`{f}`" for f in files),
            "",
        ]
        return "\n".join(lines)
    explain = f"{metric} (the largest over the joints)" if f"{metric}[0]" in table.columns else metric
    if best is None:
        lines += [f"No completed run has a finite {explain}: no best run.", ""]
    else:
        chosen = ", ".join(f"{c} = {_cell(best[c])}" for c in values)
        lines += [
            "## Best run",
            "",
            f"By {explain}, smaller is better: run {int(best['run'])} (id {best['id']}), {chosen}: {metric} = {best[metric]:.6g}.",
            "Its run is `best.npz` (run again: the same run bit for bit) and its scenario `best.toml` (`adaptarm run best.toml`).",
            "",
        ]
    shown = _shown_metrics(table, metric)
    ok = table[(table["status"] == "completed") & np.isfinite(table[metric].astype(float))] if metric in table.columns else table.iloc[:0]
    top = ok.sort_values(metric, kind="stable").head(10)
    if len(top):
        head = ["rank", "run", *values, *shown, "certificate"]
        lines += [f"The ten best by {metric}:", "", _md_row(head), _md_row(["---"] * len(head))]
        for rank, (_, r) in enumerate(top.iterrows(), 1):
            lines.append(_md_row([str(rank), str(int(r["run"])), *[_cell(r[c]) for c in values], *[_cell(r[m]) for m in shown], str(r.get("certificate", ""))]))
        lines.append("")
    group = [c for c in values if c != "seed"]
    if definition.seeds > 1 and group and metric in table.columns:
        g = table.assign(_m=table[metric].where(table["status"] == "completed")).groupby(group, sort=False)["_m"]
        agg = (
            g.agg(mean=lambda s: s.mean(skipna=False), worst=lambda s: s.max(skipna=False), runs="size")
            .dropna(subset=["mean"])
            .sort_values("mean", kind="stable")
            .head(5)
        )
        if len(agg):
            lines += [
                f"Over the {definition.seeds} seeds (a point whose runs did not all complete is left out), the best points by the mean of {metric}:",
                "",
                _md_row([*group, "mean", "worst", "runs"]),
                _md_row(["---"] * (len(group) + 3)),
            ]
            for key, r in agg.iterrows():
                keys = key if isinstance(key, tuple) else (key,)
                lines.append(_md_row([*[_cell(k) for k in keys], _cell(r["mean"]), _cell(r["worst"]), str(int(r["runs"]))]))
            lines.append("")
    lines += ["Files: " + ", ".join(f"`{f}`" for f in files), ""]
    return "\n".join(lines)


def _write_outputs(folder: Path, definition: Sweep, table: Any, metric: str | None, best: Any, out: Outcome, want_plots: bool) -> list[Path]:
    files: list[Path] = []
    if best is not None:
        points = definition.build()
        point = points[int(best["run"])]
        assert point.scenario is not None
        run = simulate(point.scenario)
        run.save(folder / "best.npz")
        _atomic_text(folder / "best.toml", point.text)
        files += [folder / "best.npz", folder / "best.toml"]
    from . import plots

    if want_plots and metric is not None and len(table) and plots.available("sweep"):
        for pattern in ("lines_*.png", "heatmap_*.png", "histogram_*.png", "scatter_*.png"):  # of an earlier grid
            for stale in folder.glob(pattern):
                stale.unlink(missing_ok=True)
        grid_cols = [c for c in (_plot_column(table, a.path) for a in definition.grid) if c is not None]
        random_cols = [c for r in definition.ranges for c in _value_columns_of(table, r.path)]
        log_cols = {c for a in definition.grid if a.spacing == "log" for c in [_plot_column(table, a.path)] if c is not None}
        log_cols |= {c for r in definition.ranges if r.distribution == "loguniform" for c in _value_columns_of(table, r.path)}
        files += plots.sweep_figures(
            table,
            folder,
            grid=grid_cols,
            random=random_cols,
            seeds=definition.seeds,
            metric=metric,
            log_fields=sorted(log_cols),
        )
    names = [f.name for f in files] + ["results.parquet", "results.csv", "report.md"]
    out.report = _report(definition, table, metric, best, out, names)
    _atomic_text(folder / "report.md", out.report)
    files.append(folder / "report.md")
    return files


def _value_columns_of(table: Any, path: str) -> list[str]:
    if path in table.columns:
        return [path]
    return [c for c in table.columns if c.startswith(path + "[") and c[len(path) + 1 : -1].isdigit()]


def _plot_column(table: Any, path: str) -> str | None:
    """The column a grid field is plotted against: itself, or for a vector field its first
    element that varies."""
    cols = _value_columns_of(table, path)
    for c in cols:
        if table[c].nunique() > 1:
            return c
    return cols[0] if cols else None
