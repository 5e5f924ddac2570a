"""Shared fixtures: robots are loaded once per test session (loading Panda parses meshes)."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri import load_robot


@pytest.fixture(scope="session")
def two_link():
    return load_robot("two_link")


@pytest.fixture(scope="session")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="session")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="session", params=["two_link", "ur5", "panda"])
def any_robot(request):
    return request.getfixturevalue(request.param)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
