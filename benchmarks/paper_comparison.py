"""The paper's two-link scenario (V-A) under three laws: printed, proposed without safe re-engagement, proposed.

Run: ``python benchmarks/paper_comparison.py [--workers N]``.

Every run is :func:`sea_hri.app.robustness.run_case` with :meth:`SensorEffects.off()
<sea_hri.app.robustness.SensorEffects.off>` (the controller sees the plant's state), the paper's V-A gains,
the push (64) from 8.5 s to 11.6 s and 18 s simulated, for link frictions ``D_q`` ∈ {0.5, 2.5, 10} N·m·s/rad
and two initial estimates: the true model (the scenarios' ``[estimates]`` default) and ``ψ^_q(0) = 0.5 ψ_q``,
``ψ^_θ(0) = 0``. The laws:

* **printed**: :meth:`ControllerConfig.printed() <sea_hri.control.ControllerConfig.printed>` (raw ``w``,
  backward-difference ``w'``, ``θ^_d''`` dropped, printed ``e_p`` sign, no projection, no friction columns, no
  freeze at the torque limit, ``γ_p = 0``, ``L_q`` uniform);
* **proposed w/o safe re-engagement**: the defaults with ``safe_reengagement = False``;
* **proposed**: the defaults; also with ``engagement.at_start = False`` (the start not treated as a
  re-engagement: the initial 0.1 m error is closed by ``α_q Δx``).

Printed per row: ``|Δx|`` over 2–8.5 s, when ``|Δx|`` stays below 1 cm, start-up (0–1 s) and push and release
peak ``|τ|`` / largest per-step ``|Δτ|``, the yield time, the return time, max ``|e_o|``, divergence.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from sea_hri.app.robustness import CaseResult, RobustnessCase, SensorEffects, run_case
from sea_hri.control import ControllerConfig, Gains
from sea_hri.control.engagement import EngagementConfig

LAWS = ("printed", "proposed w/o safe re-engagement", "proposed", "proposed, at_start = False")


def law_config(law: str) -> tuple[dict[str, Any], Gains]:
    """The ``ControllerConfig`` overrides and the gains of ``law``."""
    if law == "printed":
        cfg = ControllerConfig.printed()
        return {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.name != "gains"}, cfg.gains
    if law == "proposed w/o safe re-engagement":
        return {"safe_reengagement": False}, Gains()
    if law == "proposed, at_start = False":
        return {"engagement": EngagementConfig(at_start=False)}, Gains()
    return {}, Gains()


def _run(args: tuple[str, float, float, float]) -> tuple[tuple[str, float, float, float], CaseResult]:
    law, D_q, psi_q, psi_theta = args
    overrides, gains = law_config(law)
    case = RobustnessCase(psi_q_fraction=psi_q, psi_theta_fraction=psi_theta, D_q=D_q, sensors=SensorEffects.off())
    return args, run_case(case, controller=overrides, gains=gains)


def _row(key: tuple[str, float, float, float], r: CaseResult) -> str:
    law, D_q, psi_q, psi_theta = key
    tr = r.trace
    assert tr is not None
    t, err, tau = tr.t, tr.err, tr.tau
    pre = (t >= 2.0) & (t < 8.5)
    bad = np.nonzero((err > 0.01) & (t < 8.5))[0]
    below = t[bad[-1] + 1] if bad.size and bad[-1] + 1 < t.size else (0.0 if not bad.size else np.nan)
    s = t < 1.0
    start = (np.abs(tau[s]).max(), np.abs(np.diff(tau[s], axis=0)).max()) if s.sum() > 1 else (np.nan, np.nan)
    div = f"{r.diverged_at_s:.2f}" if r.diverged_at_s is not None else "-"
    back = "never" if r.back_s is None else f"{r.back_s:.2f}"
    return (
        f"{law:33s} {D_q:5.1f} {psi_q:4.1f}/{psi_theta:3.1f} {err[pre].max() * 1e3 if pre.any() else np.nan:9.3f} "
        f"{below:6.2f} {start[0]:7.1f}/{start[1]:6.2f} {r.push_peak_Nm:7.1f}/{r.push_step_Nm:7.2f} "
        f"{r.yield_s * 1e3 if r.yield_s is not None else np.nan:6.1f} {r.release_peak_Nm:7.1f}/{r.release_step_Nm:7.2f} "
        f"{back:>6s} {r.max_e_o_rad:9.3g} {div:>6s}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    todo = [
        (law, D_q, psi_q, psi_theta)
        for psi_q, psi_theta in ((1.0, 1.0), (0.5, 0.0))
        for D_q in (0.5, 2.5, 10.0)
        for law in LAWS
    ]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(_run, todo))
    print(
        f"{'law':33s} {'D_q':>5s} {'psi q/th':>8s} {'dx 2-8.5':>9s} {'<1cm':>6s} {'start pk/step':>14s} "
        f"{'push pk/step':>15s} {'yield':>6s} {'release pk/step':>15s} {'back':>6s} {'max e_o':>9s} {'div':>6s}"
    )
    print(
        f"{'':33s} {'':5s} {'':8s} {'[mm]':>9s} {'[s]':>6s} {'[N·m]':>14s} {'[N·m]':>15s} {'[ms]':>6s} "
        f"{'[N·m]':>15s} {'[s]':>6s} {'[rad]':>9s} {'[s]':>6s}"
    )
    for key, r in results:
        print(_row(key, r))
    print(f"{len(results)} runs in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
