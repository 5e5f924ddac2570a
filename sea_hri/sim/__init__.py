"""Simulation: the elastic-joint plant (3)-(4), its integrators, measurement noise and the
closed-loop runner. Nothing here imports the controller: a run takes any
:class:`~sea_hri.core.protocols.Controller`."""

from .noise import NoiseConfig
from .plant import ElasticJointPlant, EnergyTerms, PlantConfig
from .simulation import SimulationLog, simulate

__all__ = ["ElasticJointPlant", "EnergyTerms", "NoiseConfig", "PlantConfig", "SimulationLog", "simulate"]
