"""Issue 9, part 5: example-robot-data arms with stiff SEAs, ``gains = "auto"``, the default plant step.

One case per arm of ``benchmarks/robots_auto.py`` (its module docstring says what runs: a 2 cm circle
and a hand push with the force intent, 9 s). Measured figures (``python benchmarks/robots_auto.py``;
docs/tuning.md) are in :data:`MEASURED`; the asserts are the issue's limits (no divergence, no
saturation, < 1 mm rms before the push, yield and return within 3 s), 2x the measured figures, and the
caps of the gain search on every arm.
two_link runs in the default selection, the others are marked slow (4-30 s each).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sea_hri.control.tuning import BETA_DT_MAX, MOTOR_RATE_DT_MAX

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "robots_auto.py"
_spec = importlib.util.spec_from_file_location("robots_auto", _PATH)
assert _spec is not None and _spec.loader is not None
robots_auto = importlib.util.module_from_spec(_spec)
sys.modules["robots_auto"] = robots_auto
_spec.loader.exec_module(robots_auto)

#: robot: (rms before the push [mm], return [s], least damping ratio over the loops without and with one
#: period of latency, noise figure [N·m]) measured by the benchmark.
MEASURED = {
    "panda": (0.352, 1.01, 0.034, 18.8),
    "ur5": (0.309, 1.31, 0.098, 18.6),
    "ur10": (0.308, 1.17, 0.043, 19.8),
    "kinova": (0.532, 1.25, 0.036, 18.8),
    "z1": (0.507, 1.01, 0.034, 18.8),
    "xarm7": (0.899, 1.37, -0.003, math.inf),  # the loop with the latency is unstable; the simulator has none
    "bravo7_gripper": (0.542, 0.92, 0.109, 18.6),
    "so101": (0.953, 1.30, 0.042, 18.8),
    "two_link": (0.309, 1.16, 0.111, 6.7),
}


def _case(arm):
    marks = () if arm.source == "two_link" else (pytest.mark.slow,)
    return pytest.param(arm, id=arm.source, marks=marks)


@pytest.mark.parametrize("arm", [_case(a) for a in robots_auto.ARMS])
def test_arm_tracks_yields_and_returns(arm):
    r = robots_auto.measure(arm)
    rms, back, zeta, noise = MEASURED[arm.source]
    assert not r["diverged"]
    assert not r["saturated"]
    assert r["effort_ratio"] < 1.0 or math.isnan(r["effort_ratio"])  # within the URDF's effort limits
    # K = 2000 with one period of latency: most arms stay below the bound (docs/tuning.md)
    assert r["least_damped"].damping_ratio == pytest.approx(zeta, abs=0.01)
    if math.isinf(noise):
        assert math.isinf(r["noise_step_Nm"])
    else:
        assert noise / 2 < r["noise_step_Nm"] < 2 * noise
    # the caps of the search: beta T <= BETA_DT_MAX, (K_theta / B) T <= MOTOR_RATE_DT_MAX
    g, T = r["gains"], 1e-3
    assert g.beta * T <= BETA_DT_MAX * (1 + 1e-12)
    rate = g.vector("K_theta", r["n"]) / robots_auto.SEA["rotor_inertia_kgm2"]
    assert np.all(rate * T <= MOTOR_RATE_DT_MAX * (1 + 1e-12))
    assert r["rms_before_mm"] < min(1.0, 2.0 * rms)
    assert r["yield_s"] is not None and r["yield_s"] < 0.08  # measured 0.038-0.041 s on every arm
    assert r["deviation_mm"] > 30.0  # the arm did yield to the 5 cm pull (measured 62-74 mm)
    assert r["plant_dt_s"] <= 1e-3
    assert r["return_s"] is not None and r["return_s"] < min(3.0, 2.0 * back)
