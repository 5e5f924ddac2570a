"""Human force models: the paper's ramp-hold push (64), sinusoid, piecewise."""

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.interaction.human import HumanModel, NoHuman, PiecewiseForce, RampHoldForce, SinusoidForce, paper_push

X = np.zeros(2)


def test_paper_push_is_eq_64():
    h = paper_push()
    assert isinstance(h, HumanModel)
    f = lambda t: h.force(t, X, X)  # noqa: E731
    np.testing.assert_array_equal(f(8.5), [0, 0])
    np.testing.assert_allclose(f(8.502), [2.5, 2.5])
    np.testing.assert_allclose(f(8.504), [5, 5])
    np.testing.assert_allclose(f(10.0), [5, 5])
    np.testing.assert_allclose(f(11.598), [2.5, 2.5])
    np.testing.assert_array_equal(f(11.6), [0, 0])
    np.testing.assert_array_equal(f(12.0), [0, 0])


def test_sinusoid_nohuman_piecewise():
    s = SinusoidForce((2.1, 0.0), 0.4)
    np.testing.assert_allclose(s.force(np.pi / 0.8, X, X), [2.1, 0.0])
    np.testing.assert_array_equal(NoHuman().force(1.0, X, X), [0, 0])
    p = PiecewiseForce([RampHoldForce(1, 2, 0.1, [3.0]), RampHoldForce(5, 6, 0.1, [-3.0])])
    assert p.force(1.5, X[:1], X[:1])[0] == 3.0
    assert p.force(5.5, X[:1], X[:1])[0] == -3.0
    assert p.force(3.0, X[:1], X[:1])[0] == 0.0


def test_bad_humans():
    with pytest.raises(ConfigError, match="t2"):
        RampHoldForce(1.0, 1.005, 0.004, [5, 5])
    with pytest.raises(ConfigError, match="ramp_s"):
        RampHoldForce(1.0, 2.0, 0.0, [5, 5])
    with pytest.raises(ConfigError, match="magnitude"):
        RampHoldForce(1.0, 2.0, 0.1, [float("nan")])
    with pytest.raises(ConfigError, match="dimensions"):
        PiecewiseForce([RampHoldForce(1, 2, 0.1, [1.0]), RampHoldForce(1, 2, 0.1, [1.0, 2.0])])
