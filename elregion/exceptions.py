"""Typed errors of elregion.

Every error the library raises on bad input derives from :class:`ElregionError` and from the
built-in exception that fits it, so callers can catch either. Messages are one line and name
what is wrong and what would be valid; the CLI prints them as they are and exits with code 2.
"""

from __future__ import annotations

import reprlib
from collections.abc import Iterable, Sequence

__all__ = [
    "ConfigError",
    "ControllerFileError",
    "ElregionError",
    "FloatingBaseError",
    "FrameDoesNotMove",
    "FrameNotFound",
    "InvalidMeasurement",
    "InvalidOutputPath",
    "InvalidParameter",
    "InvalidTrajectory",
    "MalformedURDF",
    "MasslessLink",
    "MimicJointError",
    "NoActuatedJoints",
    "OutputWriteError",
    "RobotLoadError",
    "URDFNotFound",
    "URDFTooLarge",
    "UnknownRobot",
]


_REPR = reprlib.Repr()
_REPR.maxstring = 80
_REPR.maxother = 80
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8
_REPR.maxlevel = 3


def short(value: object, limit: int = 160) -> str:
    """``repr(value)`` cut to a few hundred characters, for one-line error messages.

    A message quotes what the user gave; a 5 MB value must not become a 5 MB line.
    """
    try:
        text = _REPR.repr(value)
    except Exception:  # a value whose repr fails is still reported  # noqa: BLE001
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _listing(names: Iterable[str], limit: int = 40) -> str:
    names = list(names)
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


class ElregionError(Exception):
    """Base class of every error elregion raises on purpose."""


class InvalidParameter(ElregionError, ValueError):
    """A parameter has a wrong type, shape or value.

    Attributes:
        name: Name of the parameter.
        value: The offending value.
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"invalid {name}={short(value)}: expected {expected}")


class InvalidMeasurement(InvalidParameter):
    """A measured sample (t, q or dq) given to a controller is not finite or has a wrong shape.

    The controller's state is unchanged by the call that raised it.
    """


class InvalidTrajectory(ElregionError, TypeError):
    """An object given as a trajectory does not provide what one must.

    ``elregion.Trajectory`` documents it: ``joint(t)`` (q_d, q̇_d, q̈_d), ``period`` and
    ``duration``. The message says what is missing.
    """


class ConfigError(ElregionError, ValueError):
    """A configuration file is missing, unreadable, malformed or has unknown keys."""


class ControllerFileError(ElregionError, ValueError):
    """An exported controller file cannot be used: unreadable, not one, or of another version.

    Attributes:
        path: The file.
        version: The format version the file states, when it states one of another version
            (else None).
    """

    def __init__(self, message: str, path: object = None, version: int | None = None) -> None:
        super().__init__(message)
        self.path = path
        self.version = version


class InvalidOutputPath(ElregionError, ValueError):
    """An output path cannot be written (missing or unwritable folder)."""


class OutputWriteError(ElregionError, OSError):
    """An output could not be written: the disk is full, read-only or failed.

    Nothing is left half-written: the file being written is removed and the destination is as
    it was. The message names the destination and the operating system's reason.

    Attributes:
        path: The destination that was being written.
        errno: The operating system's error number (``errno.ENOSPC`` for a full disk).
        strerror: Its text.
    """

    def __init__(self, path: object, error: OSError, what: str | None = None) -> None:
        super().__init__(error.errno, error.strerror or str(error))
        self.path = path
        self.what = what
        label = f"{what} {path}" if what else str(path)
        self.message = f"cannot write {label}: {error.strerror or error}"

    def __str__(self) -> str:  # OSError's would be "[Errno 28] ..."
        return self.message


class RobotLoadError(ElregionError, ValueError):
    """A robot description cannot be used."""


class URDFNotFound(RobotLoadError, FileNotFoundError):
    """The URDF file does not exist or cannot be read."""


class MalformedURDF(RobotLoadError):
    """The URDF file is not valid XML or not a valid URDF."""


class FloatingBaseError(RobotLoadError):
    """The URDF has a floating (or planar) root joint; only fixed-base robots are supported."""


class NoActuatedJoints(RobotLoadError):
    """The URDF (or the chain to the task frame) has no actuated joint."""


class FrameNotFound(ElregionError, LookupError):
    """A frame name is not in the model.

    Attributes:
        frame: The requested name.
        frames: The frames that exist.
    """

    def __init__(self, frame: str, frames: Sequence[str]) -> None:
        self.frame = frame
        self.frames = list(frames)
        super().__init__(f"unknown frame {short(frame)}; frames are: {_listing(self.frames)}")

    def __str__(self) -> str:  # LookupError would quote the message otherwise
        return str(self.args[0])


class UnknownRobot(ElregionError, LookupError):
    """A robot name is not known to example-robot-data (or the bundled robots).

    Attributes:
        name: The requested name.
        names: The names that exist.
        suggestions: The closest of them.
    """

    def __init__(self, name: str, names: Sequence[str],
                 suggestions: Sequence[str] = ()) -> None:
        self.name = name
        self.names = list(names)
        self.suggestions = list(suggestions)
        hint = f" (did you mean {' or '.join(self.suggestions)}?)" if self.suggestions else ""
        super().__init__(f"unknown robot {short(name)}{hint}; known robots are: "
                         f"{_listing(self.names, 80)}")

    def __str__(self) -> str:
        return str(self.args[0])


class URDFTooLarge(RobotLoadError):
    """The URDF exceeds a size limit of :mod:`elregion.robot.urdf` (bytes, links, joints).

    The limits are checked before Pinocchio parses the file, which could otherwise take tens
    of GB or overflow its stack; the message names the limit.
    """


class MimicJointError(RobotLoadError):
    """A mimic joint would be a controlled joint, which elregion cannot simulate or control.

    The message names the joint, the joint it follows and how to load the robot (lock the
    followed joint, choose another frame, or remove the ``<mimic>``).
    """


class FrameDoesNotMove(RobotLoadError):
    """The task frame does not move with one of the controlled joints, at any configuration.

    Its column of the task Jacobian is zero everywhere, so every configuration is singular
    (a tool frame placed on the last joint's axis: a pendulum's ``link2`` at its elbow).

    Attributes:
        frame: The task frame.
        joint: The joint that does not move it.
    """

    def __init__(self, message: str, *, frame: str, joint: str) -> None:
        super().__init__(message)
        self.frame = frame
        self.joint = joint


class MasslessLink(RobotLoadError):
    """A moving link carries no mass or inertia, so the joint-space inertia matrix is singular.

    Attributes:
        link: The link the joint moves.
        joint: The joint that moves nothing.
    """

    def __init__(self, message: str, *, link: str, joint: str) -> None:
        self.link = link
        self.joint = joint
        super().__init__(message)


__all__ += ["FrameDoesNotMove", "MasslessLink", "MimicJointError", "URDFTooLarge"]
