"""The human side: force models, the virtual hand that guides the arm around an obstacle, and
obstacles with the arm-to-obstacle clearance."""

from .human import HumanModel, NoHuman, PiecewiseForce, RampHoldForce, SinusoidForce, paper_push
from .obstacles import Clearance, ClearanceMonitor, Obstacle
from .virtual_hand import HandPush, HandPushes, VirtualHand, VirtualHandConfig

__all__ = [
    "Clearance",
    "ClearanceMonitor",
    "HandPush",
    "HandPushes",
    "HumanModel",
    "NoHuman",
    "Obstacle",
    "PiecewiseForce",
    "RampHoldForce",
    "SinusoidForce",
    "VirtualHand",
    "VirtualHandConfig",
    "paper_push",
]
