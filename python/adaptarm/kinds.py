"""The controller kinds as the core's registry of kinds gives them (``adaptarm.kinds()``): their
names, which adapt, their gains, and which gains of different kinds mean the same thing.

Every Python module asks these functions rather than listing kinds itself; the lists come from
the one registry in the Rust core (``crates/sim/src/registry.rs``) that scenario validation, the
engine and the certificate use, so a kind added there appears here with no change.

Examples
--------
>>> from adaptarm import kinds
>>> "pt01" in kinds.controller_kinds(), kinds.is_adaptive("pt01"), kinds.controller_gains("pt01")
(True, True, ('kv', 'kp', 'a'))
>>> kinds.shared_gains("slotine_li", "passivity_based")
{'lambda': 'lambda', 'kd': 'kd'}
>>> kinds.defaults("sampling.integrator", "dop853")
{'rtol': 1e-10, 'atol': 1e-12}
"""

from __future__ import annotations

from functools import cache
from typing import Any

from . import _core

__all__ = ["controller_gains", "controller_kinds", "cooperative_registry", "defaults", "gain_roles", "is_adaptive", "registry", "shared_gains"]


@cache
def _registry() -> dict[str, list[dict[str, Any]]]:
    return _core.kinds()


def _controllers() -> list[dict[str, Any]]:
    return _registry()["controller.kind"]


def registry() -> dict[str, list[dict[str, Any]]]:
    """The registry of kinds of the core: for every scenario field that names a kind
    (``"controller.kind"``, ``"adaptation.kind"``, ``"observer.kind"``, ...), its kinds with their
    summaries, required and optional fields, ``defaults`` (optional field to the value validation
    fills in when the scenario does not give it), and for controllers ``adaptive``, ``theory``
    (the theorem their certificate applies) and ``gain_roles``.

    Returns
    -------
    dict of str to list of dict

    Examples
    --------
    >>> [k["name"] for k in registry()["adaptation.kind"]]
    ['none', 'gradient', 'pi', 'composite']
    """
    return {field: [dict(k) for k in entries] for field, entries in _registry().items()}


@cache
def _cooperative() -> dict[str, list[dict[str, Any]]]:
    return _core.cooperative_kinds()


def cooperative_registry() -> dict[str, list[dict[str, Any]]]:
    """The registry's kinds of cooperative scenarios (several arms carrying one object,
    ``[[arms]]``): for every field of such a file that names a kind (``"arms.kind"``,
    ``"controller.kind"``, ``"controller.reference"``, ``"object.trajectory.kind"``,
    ``"adaptation.kind"``, ``"adaptation.robust"``, ``"sampling.mode"``), its kinds with their
    summaries, required and optional fields and ``defaults`` (as in `registry`). The cooperative
    reader validates against these same lists.

    Returns
    -------
    dict of str to list of dict

    Examples
    --------
    >>> [k["name"] for k in cooperative_registry()["controller.kind"]]
    ['za91', 'none']
    >>> [k["name"] for k in cooperative_registry()["arms.kind"]]
    ['planar_rods', 'urdf']
    """
    return {field: [dict(k) for k in entries] for field, entries in _cooperative().items()}


def _entry(kind: str) -> dict[str, Any]:
    for entry in _controllers():
        if entry["name"] == kind:
            return entry
    raise ValueError(f"unknown controller kind '{kind}'; known: {', '.join(controller_kinds())}")


def controller_kinds() -> tuple[str, ...]:
    """The controller kinds a scenario's ``[controller] kind`` takes, in the registry's order.

    Returns
    -------
    tuple of str
    """
    return tuple(entry["name"] for entry in _controllers())


def is_adaptive(kind: str) -> bool:
    """Whether controller `kind` adapts its parameter estimates (runs with an adaptation law).

    Parameters
    ----------
    kind : str

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        An unknown kind (the message lists the known ones).
    """
    return bool(_entry(kind)["adaptive"])


def controller_gains(kind: str) -> tuple[str, ...]:
    """The gains controller `kind` requires in its ``[controller]`` table.

    Parameters
    ----------
    kind : str

    Returns
    -------
    tuple of str

    Raises
    ------
    ValueError
        An unknown kind.
    """
    return tuple(_entry(kind)["required"])


def gain_roles(kind: str) -> dict[str, str]:
    """What each gain of controller `kind` is, as a role shared by every kind where a gain has
    the same meaning and units.

    The shared roles: ``Lambda`` and ``K_D`` of ``slotine_li`` and ``passivity_based`` (the same
    Slotine-Li signals, one adaptive, one with fixed estimates), ``K_D`` also of
    ``sadegh_horowitz``; ``K_v``, ``K_p`` of ``computed_torque``, ``kco89`` and
    ``sadegh_horowitz`` (the gains of ``f1 = q''_d - K_v e' - K_p e``); ``D_tau``, the damping
    torque per velocity error, of ``pd_gravity`` (``kd``) and ``pt01`` (``kv``). Every other gain
    is its kind's own.

    Parameters
    ----------
    kind : str

    Returns
    -------
    dict of str to str
        Gain name to role, for every gain of `kind`.

    Raises
    ------
    ValueError
        An unknown kind.
    """
    return dict(_entry(kind)["gain_roles"])


def shared_gains(a: str, b: str) -> dict[str, str]:
    """The gains of kind `a` that mean the same as a gain of kind `b` (``adaptarm compare``
    gives them the same value).

    Parameters
    ----------
    a, b : str
        Controller kinds.

    Returns
    -------
    dict of str to str
        Gain of `a` to the gain of `b` with the same role.
    """
    rb = {role: gain for gain, role in gain_roles(b).items()}
    return {gain: rb[role] for gain, role in gain_roles(a).items() if role in rb}


def defaults(field: str, kind: str, *, cooperative: bool = False) -> dict[str, Any]:
    """The defaults kind `kind` of the scenario field `field` fills in: optional field to the
    value validation gives it when a scenario does not.

    Parameters
    ----------
    field : str
        A field that names a kind (``"sampling.integrator"``, ``"controller.kind"``).
    kind : str
    cooperative : bool, optional
        From the registry of cooperative scenarios (`cooperative_registry`).

    Returns
    -------
    dict of str to object

    Raises
    ------
    ValueError
        An unknown field or kind (the message lists the known ones).
    """
    reg = _cooperative() if cooperative else _registry()
    if field not in reg:
        raise ValueError(f"'{field}' names no kind{' of cooperative scenarios' if cooperative else ''}; the fields that do: {', '.join(reg)}")
    for entry in reg[field]:
        if entry["name"] == kind:
            return dict(entry["defaults"])
    raise ValueError(f"unknown {field} '{kind}'; known: {', '.join(e['name'] for e in reg[field])}")
