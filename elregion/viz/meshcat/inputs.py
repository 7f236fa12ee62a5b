"""Checks of the values handed to the HTML export: numbers, 3-vectors, a run, a path.

Each returns the value normalised (floats, float arrays) or raises
:class:`~elregion.exceptions.InvalidParameter` with a one-line message naming what is valid.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from elregion.exceptions import InvalidParameter

if TYPE_CHECKING:
    from elregion.robot import Robot

__all__ = ["check_points", "check_run", "finite_float", "vector3"]


def finite_float(value: object, name: str) -> float:
    """``value`` as a finite float; raises InvalidParameter otherwise."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "a finite number") from e
    if not math.isfinite(x):
        raise InvalidParameter(name, value, "a finite number")
    return x


def vector3(value: object, name: str) -> tuple[float, float, float]:
    """``value`` as three finite floats; raises InvalidParameter otherwise."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "3 finite numbers") from e
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, value, "3 finite numbers")
    return float(arr[0]), float(arr[1]), float(arr[2])


def check_run(robot: Robot, t: object, q: object) -> tuple[np.ndarray, np.ndarray]:
    """Sample times and joint positions of a run, checked against the robot.

    Args:
        robot: The robot the run is of.
        t: Sample times [s], shape (k,), k >= 1, strictly increasing.
        q: Joint positions [rad or m], shape (k, robot.n) (or (k,) for a one-joint robot).

    Returns:
        ``t`` as floats, shape (k,), and ``q`` as floats, shape (k, robot.n).

    Raises:
        InvalidParameter: A shape is wrong, a value is not finite or the times do not increase.
    """
    try:
        t_arr = np.asarray(t, dtype=float)
        q_arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter("t, q", (t, q), "numeric arrays of shapes (k,), (k, n)") from e
    if t_arr.ndim != 1 or t_arr.size < 1 or not np.all(np.isfinite(t_arr)):
        raise InvalidParameter("t", t_arr.shape, "finite sample times [s] of shape (k,), k >= 1")
    if np.any(np.diff(t_arr) <= 0):
        raise InvalidParameter("t", "non-increasing times", "strictly increasing times [s]")
    if q_arr.ndim == 1 and robot.n == 1:
        q_arr = q_arr[:, None]
    if q_arr.shape != (t_arr.size, robot.n):
        raise InvalidParameter(
            "q", q_arr.shape, f"shape ({t_arr.size}, {robot.n}): one row per time, one column "
            f"per joint {robot.joint_names}"
        )
    if not np.all(np.isfinite(q_arr)):
        raise InvalidParameter("q", "non-finite values", "finite joint positions")
    return t_arr, q_arr


def check_points(points: object, name: str) -> np.ndarray | None:
    """Positions [m] of shape (m, 3), m >= 1, as floats, or None when ``points`` is None."""
    if points is None:
        return None
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, points, "positions [m] of shape (m, 3)") from e
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise InvalidParameter(name, arr.shape, "positions [m] of shape (m, 3) with m >= 1")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, "non-finite values", "finite positions [m]")
    return arr
