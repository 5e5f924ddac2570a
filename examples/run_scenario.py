"""Run a scenario from Python: load, (optionally) shorten, simulate, print the headline figures.

Usage::

    python examples/run_scenario.py                       # paper_fig6, first 12 s
    python examples/run_scenario.py scenarios/ur5_obstacle.toml 16

The same as ``sea-hri run SCENARIO --out runs/example --plot``, spelled out with the library API.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sea_hri.app.run import run_scenario
from sea_hri.app.summary import format_summary
from sea_hri.scenario import build, load_scenario


def main(argv: list[str]) -> int:
    source = argv[1] if len(argv) > 1 else str(Path(__file__).resolve().parent.parent / "scenarios" / "paper_fig6.toml")
    duration = float(argv[2]) if len(argv) > 2 else 12.0
    scenario = load_scenario(source).with_duration(duration)  # validated; errors name the key
    setup = build(scenario)  # robot, plant, controller, human, trajectory
    print(
        f"{scenario.name}: {setup.robot.name}, {setup.robot.n} joints, task {setup.robot.task.kind}, "
        f"controller {type(setup.controller).__name__}, q0 = {setup.q0.round(4)} rad"
    )
    result = run_scenario(scenario, Path("runs") / "example", plot=True, setup=setup)
    print(format_summary(result.summary))
    for role, path in result.files.items():
        print(f"  {role}: {path}")
    return 1 if result.diverged else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
