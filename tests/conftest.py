"""Shared fixtures: robots are loaded once per test session (loading Panda parses meshes)."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri import load_robot


@pytest.fixture(scope="session")
def one_joint():
    return load_robot("one_joint")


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


def pytest_addoption(parser):
    parser.addoption("--matrix", action="store_true", help="run the whole robustness matrix (marker 'matrix')")


def pytest_collection_modifyitems(config, items):
    """Tests marked ``matrix`` (the long tail of the robustness matrix) run only with ``--matrix``."""
    if config.getoption("--matrix"):
        return
    skip = pytest.mark.skip(reason="the whole robustness matrix runs with --matrix (or benchmarks/robustness.py)")
    for item in items:
        if "matrix" in item.keywords:
            item.add_marker(skip)
