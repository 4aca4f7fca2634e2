"""adaptarm: adaptive motion control of robot manipulators.

The dynamics of any serial or tree-shaped robot arm (from URDF, or one of the closed-form arms of
the source papers), its Slotine-Li regressor and its base parameters, computed by a Rust core.

Examples
--------
>>> import numpy as np, adaptarm
>>> arm = adaptarm.robots.kco89_arm()
>>> arm.dof, arm.num_parameters, arm.base_parameters().count
(2, 4, 4)
>>> h = arm.mass_matrix(np.array([0.0, 1.0]))
>>> bool(np.allclose(h, h.T))
True
"""

from . import kinds, robots, scenarios, sweeps
from ._core import (
    AdaptarmError,
    Advice,
    BaseParameters,
    Controller,
    ControllerError,
    CooperativeScenario,
    DynamicsError,
    FrameError,
    Identification,
    Mistake,
    ModelError,
    NonFiniteError,
    OptionError,
    Robot,
    Run,
    Scenario,
    ScenarioError,
    ShapeError,
    SimulationError,
    Trajectory,
    TreeError,
    UrdfError,
    __version__,
    load_run,
    load_scenario,
    simulate,
    simulate_batch,
)
from .sweeps import SweepError, sweep

__all__ = [
    "AdaptarmError",
    "Advice",
    "BaseParameters",
    "Controller",
    "ControllerError",
    "CooperativeScenario",
    "DynamicsError",
    "FrameError",
    "Identification",
    "Mistake",
    "ModelError",
    "NonFiniteError",
    "OptionError",
    "Robot",
    "Run",
    "Scenario",
    "ScenarioError",
    "ShapeError",
    "SimulationError",
    "SweepError",
    "Trajectory",
    "TreeError",
    "UrdfError",
    "__version__",
    "kinds",
    "load_run",
    "load_scenario",
    "robots",
    "scenarios",
    "simulate",
    "simulate_batch",
    "sweep",
    "sweeps",
]
