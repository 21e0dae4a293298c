"""Shared fixtures: one FMU build per test session (builds take about a second)."""

import pytest


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory):
    from fmu_carbody.fmu import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu"))
