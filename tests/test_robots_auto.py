"""Issue 9, part 5: example-robot-data arms with stiff SEAs, ``gains = "auto"``, the default plant step.

One case per arm of ``benchmarks/robots_auto.py`` (its module docstring says what runs: a 2 cm circle
and a hand push with the force intent, 9 s). Measured figures (``python benchmarks/robots_auto.py``;
docs/tuning.md) are in :data:`MEASURED`; the asserts are the issue's limits (no divergence, no
saturation, < 1 mm rms before the push, yield and return within 3 s) and 2x the measured figures.
two_link runs in the default selection, the others are marked slow (4-30 s each).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

from sea_hri.control.tuning import DAMPING_RATIO_MIN

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "robots_auto.py"
_spec = importlib.util.spec_from_file_location("robots_auto", _PATH)
assert _spec is not None and _spec.loader is not None
robots_auto = importlib.util.module_from_spec(_spec)
sys.modules["robots_auto"] = robots_auto
_spec.loader.exec_module(robots_auto)

#: robot: (rms before the push [mm], return [s], least damping ratio) measured by the benchmark.
MEASURED = {
    "panda": (0.350, 0.95, 0.244),
    "ur5": (0.306, 1.41, 0.606),
    "ur10": (0.308, 1.20, 0.315),
    "kinova": (0.491, 1.07, 0.253),
    "z1": (0.396, 0.97, 0.219),
    "xarm7": (0.340, 1.12, 0.104),
    "bravo7_gripper": (0.355, 0.96, 0.222),
    "so101": (0.915, 1.34, 0.244),
    "two_link": (0.305, 1.19, 0.712),
}


def _case(arm):
    marks = () if arm.source == "two_link" else (pytest.mark.slow,)
    return pytest.param(arm, id=arm.source, marks=marks)


@pytest.mark.parametrize("arm", [_case(a) for a in robots_auto.ARMS])
def test_arm_tracks_yields_and_returns(arm):
    r = robots_auto.measure(arm)
    rms, back, zeta = MEASURED[arm.source]
    assert not r["diverged"]
    assert not r["saturated"]
    assert r["effort_ratio"] < 1.0 or math.isnan(r["effort_ratio"])  # within the URDF's effort limits
    assert r["least_damped"].damping_ratio >= DAMPING_RATIO_MIN
    assert r["least_damped"].damping_ratio == pytest.approx(zeta, rel=0.05)
    assert r["rms_before_mm"] < min(1.0, 2.0 * rms)
    assert r["yield_s"] is not None and r["yield_s"] < 0.08  # measured 0.039-0.041 s on every arm
    assert r["deviation_mm"] > 30.0  # the arm did yield to the 5 cm pull (measured 61-74 mm)
    assert r["plant_dt_s"] <= 1e-3
    assert r["return_s"] is not None and r["return_s"] < min(3.0, 2.0 * back)
