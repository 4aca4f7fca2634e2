"""What the Python side knows about the controller kinds: their names, which adapt, their gains,
and which gains of different kinds mean the same thing.

This is the one place in ``python/adaptarm`` that lists kinds; every other module asks these
functions. The names, the adaptive flag and the gains mirror the scenario format of the Rust core
(``crates/sim/src/scenario.rs``); they will come from the core's registry of kinds (exposed as
``adaptarm._core``) once it exists, and the bodies below will then only read it. The gain roles
(`gain_roles`) are the Python side's own knowledge of what each gain does in its controller's
equations, used by ``adaptarm compare`` to give kinds that share a gain the same value.

Examples
--------
>>> from adaptarm import kinds
>>> "pt01" in kinds.controller_kinds(), kinds.is_adaptive("pt01"), kinds.controller_gains("pt01")
(True, True, ('kv', 'kp', 'a'))
>>> kinds.shared_gains("slotine_li", "passivity_based")
{'lambda': 'lambda', 'kd': 'kd'}
"""

from __future__ import annotations

__all__ = ["controller_gains", "controller_kinds", "gain_roles", "is_adaptive", "shared_gains"]

# The controller kinds of the scenario format: (name, adaptive, gains it requires).
# To come from the core's registry (adaptarm._core), which validation and the runner use.
_CONTROLLERS: tuple[tuple[str, bool, tuple[str, ...]], ...] = (
    ("slotine_li", True, ("lambda", "kd")),
    ("sadegh_horowitz", True, ("kv", "kp", "ki", "kd")),
    ("kco89", True, ("kv", "kp", "lambda")),
    ("computed_torque", False, ("kv", "kp")),
    ("pd_gravity", False, ("kp", "kd")),
    ("passivity_based", False, ("lambda", "kd")),
    ("pt01", True, ("kv", "kp", "a")),
)

# What each gain is in its controller's equations (e = q - q_d, s = e' + Lambda e):
#   "Lambda"  1/s      the sliding surface's bandwidth, q'_r = q'_d - Lambda e
#   "K_D"     N m s    the feedback on s (or on KCO89's v), tau = ... - K_D s
#   "K_v"     1/s      error-dynamics damping per unit inertia, f1 = q''_d - K_v e' - K_p e - ...
#   "K_p"     1/s^2    error-dynamics stiffness per unit inertia (same f1)
#   "K_i"     1/s^3    Sadegh-Horowitz's integral term in f1
#   "D_tau"   N m s    damping torque per velocity error, tau = ... - D_tau e'
#   "<kind>.<gain>"    a kind's own (no other kind has a gain of that meaning)
_ROLES: dict[str, dict[str, str]] = {
    "slotine_li": {"lambda": "Lambda", "kd": "K_D"},
    "passivity_based": {"lambda": "Lambda", "kd": "K_D"},
    "sadegh_horowitz": {"kv": "K_v", "kp": "K_p", "ki": "K_i", "kd": "K_D"},
    "kco89": {"kv": "K_v", "kp": "K_p", "lambda": "kco89.lambda"},
    "computed_torque": {"kv": "K_v", "kp": "K_p"},
    "pd_gravity": {"kp": "pd_gravity.kp", "kd": "D_tau"},
    "pt01": {"kv": "D_tau", "kp": "pt01.kp", "a": "pt01.a"},
}


def _entry(kind: str) -> tuple[str, bool, tuple[str, ...]]:
    for entry in _CONTROLLERS:
        if entry[0] == kind:
            return entry
    raise ValueError(f"unknown controller kind '{kind}'; known: {', '.join(controller_kinds())}")


def controller_kinds() -> tuple[str, ...]:
    """The controller kinds a scenario's ``[controller] kind`` takes, in the registry's order.

    Returns
    -------
    tuple of str
    """
    return tuple(name for name, _, _ in _CONTROLLERS)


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
    return _entry(kind)[1]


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
    return _entry(kind)[2]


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
    _entry(kind)
    return dict(_ROLES[kind])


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
