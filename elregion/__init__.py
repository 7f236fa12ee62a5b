"""elregion: singularity-aware task-space control of robot arms.

An implementation of the adaptive fuzzy-region-based controller (AFRBC) of Yang et al.,
"Adaptive Fuzzy-Region-Based Control of Euler–Lagrange Systems With Kinematically Singular
Configurations", generalised to n-DoF robots described by URDF, on Pinocchio.
"""

import importlib

from elregion.exceptions import (
    ConfigError,
    ElregionError,
    FloatingBaseError,
    FrameNotFound,
    InvalidOutputPath,
    InvalidParameter,
    MalformedURDF,
    NoActuatedJoints,
    RobotLoadError,
    UnknownRobot,
    URDFNotFound,
)

# The rest is imported on first use (PEP 562), so that ``import elregion`` — and the command
# line's start, which Ctrl-C may interrupt — does not wait for Pinocchio and NumPy.
_LAZY = {
    "Scenario": "elregion.config",
    "apply_overrides": "elregion.config",
    "load_scenario": "elregion.config",
    "Robot": "elregion.robot",
    "TaskSpace": "elregion.robot",
    "Terms": "elregion.robot",
    "SimulationResult": "elregion.sim",
    "build": "elregion.sim",
    "load_result": "elregion.sim",
    "save_result": "elregion.sim",
    "simulate": "elregion.sim",
    "SingularityReport": "elregion.singularity",
    "find_singular_sets": "elregion.singularity",
    "make_regions": "elregion.singularity",
}


def __getattr__(name: str):
    """Import the public names of the submodules on first access."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'elregion' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "ElregionError",
    "FloatingBaseError",
    "FrameNotFound",
    "InvalidOutputPath",
    "InvalidParameter",
    "MalformedURDF",
    "NoActuatedJoints",
    "Robot",
    "RobotLoadError",
    "Scenario",
    "SimulationResult",
    "SingularityReport",
    "TaskSpace",
    "Terms",
    "URDFNotFound",
    "UnknownRobot",
    "__version__",
    "apply_overrides",
    "build",
    "find_singular_sets",
    "load_result",
    "load_scenario",
    "make_regions",
    "save_result",
    "simulate",
]
