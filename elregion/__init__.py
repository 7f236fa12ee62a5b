"""elregion: singularity-aware task-space control of robot arms.

An implementation of the adaptive fuzzy-region-based controller (AFRBC) of Yang et al.,
"Adaptive Fuzzy-Region-Based Control of Euler–Lagrange Systems With Kinematically Singular
Configurations", generalised to n-DoF robots described by URDF, on Pinocchio.
"""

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
from elregion.robot import Robot, TaskSpace, Terms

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
    "TaskSpace",
    "Terms",
    "URDFNotFound",
    "UnknownRobot",
    "__version__",
]
