"""elregion: singularity-aware task-space control of robot arms.

An implementation of the adaptive fuzzy-region-based controller (AFRBC) of Yang et al.,
"Adaptive Fuzzy-Region-Based Control of Euler–Lagrange Systems With Kinematically Singular
Configurations", generalised to n-DoF robots described by URDF, on Pinocchio.
"""

from elregion.config import Scenario, apply_overrides, load_scenario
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
from elregion.sim import SimulationResult, build, load_result, save_result, simulate
from elregion.singularity import SingularityReport, find_singular_sets, make_regions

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
