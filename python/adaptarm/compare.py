"""The same case with several controllers, on fair terms: ``adaptarm compare`` from Python.

`derive_controller` gives a controller kind the scenario file does not name gains comparable with
the file's: the same error bandwidth per joint, and every gain that has the same meaning in both
kinds (`adaptarm.kinds.gain_roles`) the same value. `cases` builds the scenarios, `run` runs them
over all cores.

Examples
--------
>>> import adaptarm
>>> from adaptarm import compare
>>> s = adaptarm.scenarios.load("kco89")
>>> runs = compare.run(s, ["slotine_li", "passivity_based"])
>>> sl, pb = (adaptarm.Scenario.from_toml(runs[k].scenario_toml).get("controller") for k in runs)
>>> (sl["lambda"], sl["kd"]) == (pb["lambda"], pb["kd"])
True
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import kinds
from ._core import Run, Scenario, SimulationError, simulate, simulate_batch

__all__ = ["Cases", "cases", "derive_controller", "initial_mass_diagonal", "run", "twins"]


def _sig(x: float) -> float:
    """`x` to 4 significant digits (readable derived gains)."""
    return float(f"{x:.4g}")


def _each(x: Any, n: int) -> np.ndarray:
    return np.full(n, float(x)) if isinstance(x, (int, float)) else np.asarray(x, dtype=float)


def _bandwidth(base: Mapping[str, Any], h: np.ndarray) -> np.ndarray:
    """The error bandwidth ``k`` per joint of the controller table `base`."""
    n = h.size
    role = {r: _each(base[g], n) for g, r in kinds.gain_roles(base["kind"]).items() if g in base}
    if "K_v" in role and "K_p" in role:
        return np.sqrt(role["K_p"])
    if "Lambda" in role:
        return role["Lambda"]
    if "pd_gravity.kp" in role:
        return np.sqrt(role["pd_gravity.kp"] / h)
    if "pt01.kp" in role and "D_tau" in role and "pt01.a" in role:
        return np.sqrt((role["pt01.kp"] + role["pt01.a"] * role["D_tau"]) / h)
    raise ValueError(f"cannot derive gains from the controller {dict(base)}")


def derive_controller(kind: str, base: Mapping[str, Any], h_diag: npt.ArrayLike) -> dict[str, Any]:
    """Gains of controller `kind` comparable with the `base` controller's on one arm.

    Two rules. (1) Every gain of `kind` that has the same role as a gain of the base
    (`adaptarm.kinds.gain_roles`) takes the base's value as given: ``slotine_li`` and
    ``passivity_based`` share ``lambda`` and ``kd`` (so the pair shows what adaptation buys),
    ``sadegh_horowitz`` shares their ``kd``; ``computed_torque``, ``kco89`` and ``sadegh_horowitz``
    share ``kv`` and ``kp``; ``pd_gravity``'s ``kd`` and ``pt01``'s ``kv`` (both the damping
    torque per velocity error) are shared. (2) The other gains are tuned to the base's error
    bandwidth ``k`` per joint (``sqrt(kp)`` of a kv/kp controller, ``lambda`` of Slotine-Li and
    the passivity-based law, ``sqrt(kp / H_ii)`` of PD plus gravity, ``sqrt((kp + a kv) / H_ii)``
    of PT01), with the model's mass-matrix diagonal ``H_ii`` at the start, so that with exact
    parameters the error dynamics are ``e'' + 2k e' + k^2 e = 0``: ``lambda = k``,
    ``kd = k H_ii`` (Slotine-Li, passivity-based, Sadegh-Horowitz); ``kv = 2k``, ``kp = k^2``;
    KCO89's filter pole ``lambda = max k``; Sadegh-Horowitz ``ki = k^3 / 10``; PD plus gravity
    ``kp = k^2 H_ii``, ``kd = 2k H_ii``; PT01 ``kv = 2k H_ii``, ``a = max k / 4``,
    ``kp = k^2 H_ii / 2`` (linearised stiffness ``kp + a kv >= k^2 H_ii``). Since every kind
    draws from the same values, the rules hold between any two derived kinds too. A controller
    of the base's own kind keeps its table.

    Parameters
    ----------
    kind : str
        One of `adaptarm.kinds.controller_kinds()`.
    base : mapping
        The ``[controller]`` table of the case.
    h_diag : array_like of float
        ``H_ii`` of the controller's model at the initial state.

    Returns
    -------
    dict
        The ``[controller]`` table for `kind`.

    Raises
    ------
    ValueError
        An unknown kind, or a base table without the gains its kind needs.

    Examples
    --------
    >>> base = {"kind": "kco89", "kv": [40.0, 60.0], "kp": [400.0, 900.0], "lambda": 30.0}
    >>> derive_controller("slotine_li", base, [0.15, 0.04])
    {'kind': 'slotine_li', 'lambda': [20.0, 30.0], 'kd': [3.0, 1.2]}
    >>> base = {"kind": "slotine_li", "lambda": 10.0, "kd": [20.0, 5.0]}
    >>> derive_controller("passivity_based", base, [1.5, 0.2])
    {'kind': 'passivity_based', 'lambda': 10.0, 'kd': [20.0, 5.0]}
    """
    gains = kinds.controller_gains(kind)  # raises for an unknown kind
    if kind == base["kind"]:
        return dict(base)
    h = np.asarray(h_diag, dtype=float)
    k = _bandwidth(base, h)
    ls = lambda x: [_sig(v) for v in np.asarray(x, dtype=float)]  # noqa: E731
    derived: dict[str, Any] = {
        "Lambda": ls(k),
        "K_D": ls(k * h),
        "K_v": ls(2.0 * k),
        "K_p": ls(k**2),
        "K_i": ls(k**3 / 10.0),
        "kco89.lambda": _sig(float(k.max())),
        "pd_gravity.kp": ls(k**2 * h),
        "D_tau": ls(2.0 * k * h),
        "pt01.kp": ls(k**2 * h / 2.0),
        "pt01.a": _sig(float(k.max()) / 4.0),
    }
    for g, role in kinds.gain_roles(base["kind"]).items():
        if g in base:
            derived[role] = base[g]
    roles = kinds.gain_roles(kind)
    return {"kind": kind, **{g: derived[roles[g]] for g in gains}}


def initial_mass_diagonal(scenario: Scenario) -> np.ndarray:
    """``H_ii`` of the scenario's controller model at its initial state (the first logged row).

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    numpy.ndarray
    """
    first = simulate(scenario.with_values({"duration": scenario.get("sampling.period"), "output.metrics_after": 0.0, "output.monitors": False}))
    return np.diag(scenario.model().mass_matrix(first.q[0]))


@dataclass
class Cases:
    """The scenarios of a comparison, by controller kind.

    Attributes
    ----------
    scenarios : dict of str to Scenario
    notes : dict of str to str
        The gains of each and whether it adapts.
    """

    scenarios: dict[str, Scenario] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)


def _set(d: dict[str, Any], path: str, value: Any) -> None:
    head, _, last = path.rpartition(".")
    node = d
    for part in head.split(".") if head else []:
        node = node.setdefault(part, {})
    node[last] = value


def cases(scenario: Scenario, controllers: Iterable[str], *, overrides: Sequence[tuple[str, str, Any]] = ()) -> Cases:
    """One scenario per controller kind: the case of `scenario` with `derive_controller`'s gains.

    Adaptive kinds run the file's adaptation law from the file's initial estimates; the others keep
    the model's parameters as fixed estimates.

    Parameters
    ----------
    scenario : Scenario
        The case (its controller is the base of the derivation).
    controllers : iterable of str
        Controller kinds.
    overrides : sequence of (kind, path, value), optional
        Changes for one kind's scenario after the derivation (``--set KIND:PATH=VALUE``).

    Returns
    -------
    Cases

    Raises
    ------
    ValueError
        An unknown kind.
    ScenarioError
        A derived scenario that does not validate.
    """
    h_diag = initial_mass_diagonal(scenario)
    base_ctrl = scenario.get("controller")
    base_law = scenario.get("adaptation")
    name = scenario.name or "case"
    out = Cases()
    for kind in controllers:
        d = scenario.to_dict()
        d["name"] = f"{name}_{kind}"
        d["controller"] = derive_controller(kind, base_ctrl, h_diag)
        adaptive = kinds.is_adaptive(kind)
        if adaptive:
            d["adaptation"] = base_law
        else:
            d["adaptation"] = {"kind": "none"}
            d.get("initial", {}).pop("theta_hat", None)
        for k, path, value in overrides:
            if k == kind:
                _set(d, path, value)
        gains = ", ".join(f"{g}={v}" for g, v in d["controller"].items() if g != "kind")
        law = f"adaptation {d['adaptation']['kind']}" if adaptive else "fixed estimates = the model's parameters"
        out.notes[kind] = f"{gains}; {law}"
        out.scenarios[kind] = Scenario.from_dict(d, base_dir=scenario.base_dir)
    return out


def run(
    scenario: Scenario,
    controllers: Iterable[str],
    *,
    overrides: Sequence[tuple[str, str, Any]] = (),
    progress: Callable[[int, int], object] | None = None,
) -> dict[str, Run]:
    """Runs the case of `scenario` with each controller (over all cores); a run that stops early
    is kept as the partial run (``status == "stopped"``).

    Parameters
    ----------
    scenario : Scenario
    controllers : iterable of str
    overrides : sequence of (kind, path, value), optional
    progress : callable, optional
        ``progress(done, total)``, as for `adaptarm.simulate_batch`.

    Returns
    -------
    dict of str to Run
    """
    c = cases(scenario, controllers, overrides=overrides)
    results = simulate_batch(list(c.scenarios.values()), progress=progress, errors="return")
    return {k: (r.run if isinstance(r, SimulationError) else r) for k, r in zip(c.scenarios, results, strict=True)}


def twins(controllers: Iterable[str]) -> list[tuple[str, str]]:
    """Pairs ``(adaptive, fixed)`` among `controllers` with the same gains in the same roles: the
    same law with and without adaptation (``slotine_li`` and ``passivity_based``).

    Parameters
    ----------
    controllers : iterable of str

    Returns
    -------
    list of (str, str)
    """
    ks = list(controllers)
    out = []
    for a in ks:
        for b in ks:
            if kinds.is_adaptive(a) and not kinds.is_adaptive(b):
                ra, rb = kinds.gain_roles(a), kinds.gain_roles(b)
                if sorted(ra.values()) == sorted(rb.values()):
                    out.append((a, b))
    return out
