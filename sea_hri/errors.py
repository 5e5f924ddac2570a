"""Exception hierarchy of sea-hri: every error the package raises derives from :class:`SeaHriError`."""

from __future__ import annotations


class SeaHriError(Exception):
    """Base class of every error raised by sea-hri."""


class RobotModelError(SeaHriError):
    """A robot description cannot be loaded: malformed URDF, unknown robot, missing frame or joint."""


class SEAParameterError(RobotModelError):
    """SEA parameters are missing, non-physical, or name a joint that does not exist."""


class ConfigError(SeaHriError):
    """A configuration value (gains, scenario key, driver config) is invalid; the message names the key."""


class GainConditionError(ConfigError):
    """Controller gains violate the stability conditions (34), (39) or (62) of the paper."""


class MeasurementError(SeaHriError):
    """A measurement is unusable: wrong shape, NaN or infinite values."""


class StaleMeasurementError(MeasurementError):
    """A measurement is older than the watchdog allows."""


class DriverError(SeaHriError):
    """A hardware (or emulated hardware) driver failed: bus loss, drive fault, protocol error."""


class SafetyStop(SeaHriError):
    """The safety supervisor stopped the robot; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason
