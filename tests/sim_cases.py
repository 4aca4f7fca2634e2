"""Scenarios shared by the simulator tests and the peer benchmark: the Panda of example-robot-data
with its finger joints locked, following a sinusoid, with the controller's model 30 % off."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
PANDA_OFFSET = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]
PANDA_AMPLITUDE = [0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3]
PANDA_FREQUENCY = 0.5
PANDA_PHASE = math.pi / 2

# per-joint gains follow the joints' inertias (the wrist's H_77 is about 0.007 kg m^2)
PANDA_KD = [20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5]
PANDA_KP = [400.0, 400.0, 200.0, 200.0, 20.0, 20.0, 5.0]

# controller, adaptation law, and the bound on the peak position error after 1 s (rad) each must meet
PANDA_CONTROLLERS: dict[str, tuple[dict[str, Any], dict[str, Any], float]] = {
    "slotine_li": ({"kind": "slotine_li", "lambda": 10.0, "kd": PANDA_KD}, {"kind": "gradient", "gamma": 0.5}, 0.03),
    "sadegh_horowitz": ({"kind": "sadegh_horowitz", "kv": 20.0, "kp": 100.0, "ki": 10.0, "kd": PANDA_KD}, {"kind": "gradient", "gamma": 0.5}, 0.01),
    "kco89": ({"kind": "kco89", "kv": 40.0, "kp": 400.0, "lambda": 30.0}, {"kind": "gradient", "gamma": 0.5}, 0.02),
    "computed_torque": ({"kind": "computed_torque", "kv": 40.0, "kp": 400.0}, {"kind": "none"}, 0.05),
    "pd_gravity": ({"kind": "pd_gravity", "kp": PANDA_KP, "kd": PANDA_KD}, {"kind": "none"}, 0.15),
    "passivity_based": ({"kind": "passivity_based", "lambda": 10.0, "kd": PANDA_KD}, {"kind": "none"}, 0.15),
}


def panda_scenario(urdf: Path, controller: str, *, duration: float = 2.0, scale: float = 1.3, **sections: Any) -> dict[str, Any]:
    """The Panda case as a scenario dict: base parameterisation, model parameters `scale` x true."""
    ctrl, law, _ = PANDA_CONTROLLERS[controller]
    d: dict[str, Any] = {
        "name": f"panda_{controller}",
        "duration": duration,
        "robot": {"kind": "urdf", "urdf": str(urdf), "fixed_joints": PANDA_FINGERS},
        "model": {"parameterisation": "base", "parameter_scale": scale},
        "controller": dict(ctrl),
        "adaptation": dict(law),
        "trajectory": {
            "kind": "sinusoid",
            "offset": PANDA_OFFSET,
            "amplitude": PANDA_AMPLITUDE,
            "frequency": PANDA_FREQUENCY,
            "phase": PANDA_PHASE,
        },
        "sampling": {"period": 0.001},
        "output": {"decimation": 10, "metrics_after": 1.0},
    }
    for key, value in sections.items():
        d[key] = {**d.get(key, {}), **value}
    return d
