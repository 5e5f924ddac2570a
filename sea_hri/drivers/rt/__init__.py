"""The real-time side: the fixed-period loop and its crash-safe per-cycle log (black box)."""

from .blackbox import BlackBox, BlackBoxLog, read_blackbox
from .loop import LoopConfig, LoopResult, LoopStats, RealTimeLoop, blackbox_fields

__all__ = [
    "BlackBox",
    "BlackBoxLog",
    "LoopConfig",
    "LoopResult",
    "LoopStats",
    "RealTimeLoop",
    "blackbox_fields",
    "read_blackbox",
]
