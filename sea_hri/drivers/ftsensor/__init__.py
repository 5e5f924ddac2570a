"""Force/torque sensors read beside the drives: :mod:`~.netft` (ATI Net F/T, RDT over UDP)."""

from .netft import FTSample, NetFTConfig, NetFTSensor

__all__ = ["FTSample", "NetFTConfig", "NetFTSensor"]
