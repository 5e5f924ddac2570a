"""Exception hierarchy of sea-hri: every error the package raises derives from :class:`SeaHriError`.

Each area has its own class, and each class carries the fields a caller needs to act on the
error (``key`` of a bad config value, ``node`` / ``code`` / ``state`` of a drive fault, ...)
besides the message::

    SeaHriError
    ├── RobotModelError            a robot description cannot be loaded      (path, joint)
    │   └── SEAParameterError      SEA parameters missing or non-physical
    ├── ConfigError                a configuration value is invalid           (key)
    │   └── GainConditionError     gains violate (34) or (62)
    ├── MeasurementError           a measurement is unusable                  (field)
    │   └── StaleMeasurementError  a measurement is older than allowed        (age_s, max_age_s)
    ├── DriverError                hardware (or emulated hardware) failed      (node)
    │   └── DriveFaultError        a drive reports FAULT                      (node, code, state)
    ├── SafetyStop                 the safety supervisor stopped the robot    (reason, cycle)
    └── ViewerError                the meshcat viewer cannot start or answer
"""

from __future__ import annotations


class SeaHriError(Exception):
    """Base class of every error raised by sea-hri."""


class RobotModelError(SeaHriError):
    """A robot description cannot be loaded: malformed URDF, unknown robot, missing frame or joint.

    Attributes:
        path: The file at fault, where there is one.
        joint: The joint at fault, where there is one.
    """

    def __init__(self, message: str, *, path: str | None = None, joint: str | None = None) -> None:
        super().__init__(message)
        self.path = path
        self.joint = joint


class SEAParameterError(RobotModelError):
    """SEA parameters are missing, non-physical, or name a joint that does not exist."""


class ConfigError(SeaHriError):
    """A configuration value (gains, scenario key, driver config) is invalid; the message names the key.

    Attributes:
        key: The dotted key at fault (e.g. ``"human.t1_s"``), where known.
    """

    def __init__(self, message: str, *, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class GainConditionError(ConfigError):
    """Controller gains violate the required stability conditions (34) or (62) of the paper.

    Condition (39) is reported by :func:`sea_hri.control.gains.check_gains` but advisory (see there).
    """


class MeasurementError(SeaHriError):
    """A measurement is unusable: wrong shape, NaN or infinite values.

    Attributes:
        field: The measurement field at fault (``"q"``, ``"f_e"``, ...), where known.
    """

    def __init__(self, message: str, *, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class StaleMeasurementError(MeasurementError):
    """A measurement is older than the watchdog allows.

    Attributes:
        age_s: Age of the measurement [s].
        max_age_s: The largest age allowed [s].
    """

    def __init__(self, message: str, *, age_s: float | None = None, max_age_s: float | None = None) -> None:
        super().__init__(message)
        self.age_s = age_s
        self.max_age_s = max_age_s


class DriverError(SeaHriError):
    """A hardware (or emulated hardware) driver failed: bus loss, drive fault, protocol error.

    Attributes:
        node: CANopen node id of the drive at fault, where there is one.
    """

    def __init__(self, message: str, *, node: int | None = None) -> None:
        super().__init__(message)
        self.node = node


class DriveFaultError(DriverError):
    """A drive reports FAULT (CiA 402), or did not reach the state it was commanded to.

    Attributes:
        node: CANopen node id.
        code: Error code of the drive (0x603F), 0 when unknown.
        state: The CiA 402 state the drive is in (its name).
    """

    def __init__(self, message: str, *, node: int, code: int = 0, state: str = "") -> None:
        super().__init__(message, node=node)
        self.code = code
        self.state = state


class SafetyStop(SeaHriError):
    """The safety supervisor stopped the robot.

    Attributes:
        reason: Why (the supervisor's stop reason, e.g. ``"watchdog"``).
        cycle: The control cycle at which it stopped, where known.
    """

    def __init__(self, reason: str, *, cycle: int | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.cycle = cycle


class ViewerError(SeaHriError):
    """The meshcat viewer (its loopback server or a browser window) cannot start or does not answer."""
