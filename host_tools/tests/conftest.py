"""Shared fixtures: the two shipped rigs, loaded once."""
from __future__ import annotations

import pytest

from host_tools.config import DEFAULT_RIG, RigConfig, load_rig_config

MOCKUP = DEFAULT_RIG.parent / "mockup.toml"


@pytest.fixture(scope="session")
def rig() -> RigConfig:
    return load_rig_config(DEFAULT_RIG)


@pytest.fixture(scope="session")
def mockup() -> RigConfig:
    return load_rig_config(MOCKUP)
