"""Typed stub of the compiled core ``adaptarm._core`` (kept equal to the module by tests/test_stub.py)."""

import os
from typing import final

import numpy as np
import numpy.typing as npt

_Vector = npt.ArrayLike
_F64Array = npt.NDArray[np.float64]

__all__ = [
    "__version__",
    "Robot",
    "BaseParameters",
    "kco89_arm",
    "pt01_arm",
    "AdaptarmError",
    "ShapeError",
    "NonFiniteError",
    "UrdfError",
    "TreeError",
    "ModelError",
    "DynamicsError",
    "OptionError",
]

__version__: str

class AdaptarmError(ValueError):
    """Base class of every adaptarm error (a ValueError)."""

class ShapeError(AdaptarmError):
    """An argument has the wrong shape."""

    argument: str
    expected: str
    actual: str

class NonFiniteError(AdaptarmError):
    """An argument contains NaN or infinity."""

    argument: str
    index: int
    value: float

class UrdfError(AdaptarmError):
    """A URDF description cannot be read, parsed or turned into a model."""

class TreeError(UrdfError):
    """The URDF joints do not form one tree."""

class ModelError(UrdfError):
    """A joint or link of the description is physically invalid."""

class DynamicsError(AdaptarmError):
    """A dynamics computation has no solution."""

class OptionError(AdaptarmError):
    """An option of an algorithm is out of range."""

    name: str
    value: str
    allowed: str

@final
class Robot:
    """A rigid robot arm: ``H(q) qdd + C(q, qd) qd + G(q) = tau``, linear in its parameters."""

    @staticmethod
    def from_urdf(path: str | os.PathLike[str]) -> Robot: ...
    @staticmethod
    def from_urdf_string(text: str) -> Robot: ...
    @property
    def name(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def num_parameters(self) -> int: ...
    @property
    def parameter_names(self) -> list[str]: ...
    def parameters(self) -> _F64Array: ...
    def rnea(self, q: _Vector, qd: _Vector, qdd: _Vector) -> _F64Array: ...
    def mass_matrix(self, q: _Vector) -> _F64Array: ...
    def coriolis_matrix(self, q: _Vector, qd: _Vector) -> _F64Array: ...
    def gravity(self, q: _Vector) -> _F64Array: ...
    def forward_dynamics(self, q: _Vector, qd: _Vector, tau: _Vector) -> _F64Array: ...
    def kinetic_energy(self, q: _Vector, qd: _Vector) -> float: ...
    def potential_energy(self, q: _Vector) -> float: ...
    def regressor(self, q: _Vector, qd: _Vector, qd_r: _Vector, qdd_r: _Vector) -> _F64Array: ...
    def momentum_regressor(self, q: _Vector, qd: _Vector) -> _F64Array: ...
    def gravity_coriolis_transpose_regressor(self, q: _Vector, qd: _Vector) -> _F64Array: ...
    def base_parameters(self, *, tol: float = 1e-8, seed: int = 0) -> BaseParameters: ...
    def base_form(self, *, tol: float = 1e-8, seed: int = 0) -> Robot: ...

@final
class BaseParameters:
    """A minimal (base) parameter set: ``theta_base = map @ theta``."""

    @property
    def count(self) -> int: ...
    @property
    def independent(self) -> list[int]: ...
    @property
    def map(self) -> _F64Array: ...
    @property
    def values(self) -> _F64Array: ...
    @property
    def names(self) -> list[str]: ...
    def project(self, theta: _Vector) -> _F64Array: ...
    def regressor(self, robot: Robot, q: _Vector, qd: _Vector, qd_r: _Vector, qdd_r: _Vector) -> _F64Array: ...
    def __len__(self) -> int: ...

def kco89_arm() -> Robot: ...
def pt01_arm() -> Robot: ...
