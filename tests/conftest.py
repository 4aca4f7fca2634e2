"""Shared fixtures: the robot descriptions of the `example-robot-data` package and Pinocchio models."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


def robots_dir() -> Path:
    """The `robots` folder of example-robot-data, found from where pinocchio is installed.

    Both come from the cmeel prefix on PyPI (``<site-packages>/cmeel.prefix``); pinocchio lives in
    ``cmeel.prefix/lib/pythonX.Y/site-packages/pinocchio``.
    """
    import pinocchio

    here = Path(pinocchio.__file__).resolve()
    for parent in here.parents:
        candidate = parent / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    try:  # fall back to cmeel's own idea of its prefix
        import cmeel

        candidate = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    except ImportError:
        pass
    raise FileNotFoundError("example-robot-data robots folder not found next to pinocchio")


ROBOT_FILES = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "baxter": "baxter_description/urdf/baxter.urdf",
}


@pytest.fixture(scope="session")
def robot_files() -> dict[str, Path]:
    base = robots_dir()
    return {name: base / rel for name, rel in ROBOT_FILES.items()}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20260101)
