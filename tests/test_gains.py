"""Gains config and the gain conditions (34), (39), (62), including the Fig. 7 classification."""

import numpy as np
import pytest

from sea_hri.control.gains import FIG7_SETTINGS, Gains, check_gains, p_matrices
from sea_hri.core.errors import ConfigError

K_PAPER = 50.0
D_Q_TWO_LINK = 2.5


def test_defaults_are_the_paper_gains():
    g = Gains()
    assert (g.alpha_q, g.K_q, g.L_q, g.alpha_theta, g.K_theta, g.L_theta) == (4.0, 20.0, 5e-5, 4.0, 20.0, 5e-4)
    assert (g.beta, g.K_e, g.L_o, g.R, g.kappa) == (100.0, 80.0, 20.0, 2.0, 0.7)


def test_fig7_classification():
    """Setting 1 (very small) violates (62); settings 2, 3, 4 satisfy it (the paper's Fig. 7)."""
    ok = {name: check_gains(g, [K_PAPER] * 2, D_Q_TWO_LINK).ok for name, g in FIG7_SETTINGS.items()}
    assert ok == {"very_small": False, "small": True, "well_tuned": True, "too_large": True}
    report = check_gains(FIG7_SETTINGS["very_small"], K_PAPER, D_Q_TWO_LINK)
    assert {c.name for c in report.failed} == {"(34)", "(62a)", "(62b)", "(62c)"}


def test_paper_gains_need_D_q_above_2_03():
    """(62c) with the paper gains: 80 (2000 − 20)(320 D − 625) > 4e6  <=>  D > 2.0320."""
    threshold = (4e6 / (80 * 1980) + 625) / 320
    assert threshold == pytest.approx(2.0320, abs=1e-4)
    assert check_gains(Gains(), K_PAPER, threshold + 1e-6).ok
    assert not check_gains(Gains(), K_PAPER, threshold - 1e-6).ok
    assert not check_gains(Gains(), K_PAPER, 0.5).ok


def test_margins_and_p_matrices_agree():
    report = check_gains(Gains(), K_PAPER, D_Q_TWO_LINK)
    assert report["(34)"].lhs == pytest.approx(16 * 20 * 2.5)
    assert report["(34)"].rhs == pytest.approx(625.0)
    assert report["(62b)"].margin == pytest.approx(2000 - 20)
    P33, P61 = p_matrices(Gains(), np.full(2, K_PAPER), np.full(2, D_Q_TWO_LINK))
    assert P33.shape == (4, 4) and P61.shape == (8, 8)
    assert report.lambda_min_P33 == pytest.approx(np.linalg.eigvalsh(P33)[0])
    # (62) is exactly "P(61) > 0": both agree on either side of the threshold
    for D in (1.9, 2.1, 3.0):
        _, P = p_matrices(Gains(), np.full(2, K_PAPER), np.full(2, D))
        assert (np.linalg.eigvalsh(P)[0] > 0) == check_gains(Gains(), K_PAPER, D).ok
    # (39) is advisory: it fails for P(61) with the paper gains at D_q = 2.5, while ok stays True
    assert not report["(39) P(61)"].holds and report["(39) P(33)"].holds and report.ok


def test_w_helps():
    P0, _ = p_matrices(Gains(), np.full(2, K_PAPER), np.full(2, 1.0), w=0.0)
    P1, _ = p_matrices(Gains(), np.full(2, K_PAPER), np.full(2, 1.0), w=1.0)
    assert np.linalg.eigvalsh(P1)[0] > np.linalg.eigvalsh(P0)[0]


@pytest.mark.parametrize("key, value", [("alpha_q", -1.0), ("K_q", 0.0), ("K_theta", (1.0, -2.0)),
                                        ("L_q", float("nan")), ("kappa", 1.5), ("R", -2.0), ("beta", "x")])
def test_bad_gains_name_the_key(key, value):
    with pytest.raises(ConfigError, match=key):
        Gains(**{key: value})


def test_vector_and_replace():
    g = Gains(K_q=(10.0, 20.0))
    np.testing.assert_array_equal(g.vector("K_q", 2), [10.0, 20.0])
    np.testing.assert_array_equal(g.vector("K_theta", 3), [20.0] * 3)
    with pytest.raises(ConfigError, match="K_q"):
        g.vector("K_q", 3)
    assert g.replace(beta=50.0).beta == 50.0
    with pytest.raises(ConfigError, match="unknown"):
        g.replace(gamma=1.0)


def test_check_gains_bad_inputs():
    with pytest.raises(ConfigError, match="D_q_lower_bound"):
        check_gains(Gains(), K_PAPER, -1.0)
    with pytest.raises(ConfigError, match="K"):
        check_gains(Gains(), [50.0, 0.0], 2.5)
