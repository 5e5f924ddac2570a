"""Scenarios: one closed-loop run described in a TOML file (:mod:`.schema`), read and validated
(:mod:`.reading`) and built into a robot, plant, controller, human and trajectory (:mod:`.building`)."""

from .building import (
    Setup,
    build,
    build_controller,
    build_gains,
    build_human,
    build_plant,
    build_robot,
    initial_configuration,
    initial_link_estimate,
)
from .reading import list_shipped_scenarios, load_scenario, parse_scenario, resolve_scenario_path, shipped_scenarios_dir
from .schema import Scenario

__all__ = [
    "Scenario",
    "Setup",
    "build",
    "build_controller",
    "build_gains",
    "build_human",
    "build_plant",
    "build_robot",
    "initial_configuration",
    "initial_link_estimate",
    "list_shipped_scenarios",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario_path",
    "shipped_scenarios_dir",
]
