"""Section V-B of the paper (Figs. 11-14) in one figure: the three experiments and the baseline.

Usage::

    python examples/paper_vb_figures.py            # writes runs/paper_vb/vb_experiments.png

Runs the shipped scenarios ``paper_exp1`` (Fig. 11, robot in charge), ``paper_exp2`` (Fig. 12,
human in charge), ``paper_exp3`` (Fig. 13, switching) and ``paper_fig14`` (the hard-switch
baseline) on the one-joint SEA arm and draws them side by side with
:func:`sea_hri.app.plots.plot_joint_experiments`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sea_hri.app.plots import plot_joint_experiments
from sea_hri.app.run import run_scenario
from sea_hri.scenario import load_scenario

RUNS = {
    "paper_exp1": "Fig. 11: R = 14.3 N·m (robot)",
    "paper_exp2": "Fig. 12: R → 0 (human)",
    "paper_exp3": "Fig. 13: R = 1.17 N·m (switching)",
    "paper_fig14": "Fig. 14: hard switch (baseline)",
}


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path("runs") / "paper_vb"
    logs, K = {}, None
    for name, label in RUNS.items():
        result = run_scenario(load_scenario(name), out / name, progress=False)
        logs[label] = result.log
        K = result.setup.robot.sea.K
        print(f"{name}: {result.summary['human']['time_w_below_half_s']:.2f} s with w < 0.5")
    path = plot_joint_experiments(logs, out / "vb_experiments.png", K=K, title="Section V-B, one-joint SEA arm")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
