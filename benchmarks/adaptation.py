"""Adaptation from half the link parameters: base-parameter errors and tracking error over time.

Run: ``python benchmarks/adaptation.py [--seconds 30] [--out runs/adaptation.png]``.

The V-A two-link arm tracks the circle (63) with no human from ``ψ^_q(0) = 0.5 ψ_q`` and ``ψ^_θ(0) = 0``,
paper gains with ``γ_p = 5 s⁻¹`` (the defaults). Only the base (identifiable) parameters can converge
(``sea_hri.model.regressor.BaseParameters``: the columns of ``Y_q`` that the data can excite); the script
prints, for each, its true value and its error in units of its class scale (``parameter_scales``) at 0, 5,
10 s and at the end, and plots those errors and ``|Δx|`` over time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from sea_hri import ControllerConfig, ElasticJointPlant, HRIController, PlantConfig, load_robot, simulate
from sea_hri.app.robustness import ik_two_link
from sea_hri.control.trajectory import paper_circle
from sea_hri.interaction.human import NoHuman
from sea_hri.model.regressor import BaseParameters, Regressors, parameter_scales, true_parameters


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--out", default="runs/adaptation.png")
    a = p.parse_args(argv)
    robot = load_robot("two_link")
    plant = ElasticJointPlant(robot, PlantConfig())
    m0 = plant.reset(ik_two_link(0.19, 0.7))
    psi = true_parameters(robot)
    ctl = HRIController(robot, paper_circle(), ControllerConfig(), psi_q0=0.5 * psi)
    log = simulate(plant, ctl, NoHuman(), a.seconds, measurement=m0)
    base = BaseParameters(Regressors(robot))
    truth = base.reduce(psi)
    est = np.array([base.reduce(v) for v in log.signals["psi_q"]])
    # error in units of each base column's class scale (kg, kg·m, kg·m², N·m·s/rad of the nominal model):
    # a relative error is meaningless for the base parameters whose true value is 0
    scale = parameter_scales(Regressors(robot), psi, np.asarray(robot.sea.D_q))[base.base]
    rel = (est - truth) / scale
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    t = log.t
    print(f"{base.r} base parameters of {base.p}; error / class scale of each at t = 0, 5, 10, {a.seconds:g} s:")
    for j in range(base.r):
        at = [rel[min(np.searchsorted(t, s), t.size - 1), j] for s in (0.0, 5.0, 10.0, a.seconds)]
        print(f"  base {j} (column {base.base[j]:2d}): true {truth[j]:+.4f}  " + "  ".join(f"{v:+.3f}" for v in at))
    late = t >= 10.0
    lap = 4.0 * np.pi  # the circle's period [s]
    for a0 in np.arange(10.0, a.seconds, lap):
        s_ = (t >= a0) & (t < a0 + lap)
        print(f"max |dx| over [{a0:.1f}, {min(a0 + lap, a.seconds):.1f}) s: {err[s_].max() * 1e3:.3f} mm")
    print(f"max |dx| from 10 s: {err[late].max() * 1e3:.3f} mm; at the end {err[-1] * 1e3:.3f} mm")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for j in range(base.r):
        ax1.plot(t, rel[:, j], label=f"base {j}")
    ax1.axhline(0.0, color="k", lw=0.5)
    ax1.set_ylabel("(ψ̂_b − ψ_b) / class scale")
    ax1.set_title("Two-link arm from ψ̂_q(0) = 0.5 ψ_q, ψ̂_θ(0) = 0 (γ_p = 5 s⁻¹), no human")
    ax1.legend(ncol=4, fontsize=8, loc="upper right")
    ax2.semilogy(t, np.maximum(err, 1e-6) * 1e3)
    ax2.axhline(1.0, color="r", lw=0.8, ls="--", label="1 mm")
    ax2.set_ylabel("|Δx| [mm]")
    ax2.set_xlabel("t [s]")
    ax2.legend(loc="upper right")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
