"""Shared fixtures: the two shipped rigs and the wide-wall test rig, loaded once."""
from __future__ import annotations

from pathlib import Path

import pytest

from host_tools.config import DEFAULT_RIG, RigConfig, load_rig_config

MOCKUP = DEFAULT_RIG.parent / "mockup.toml"
# Issue 13's failing case: 5.0 x 4.0 m wall, anchors at the corners and top centre, 70 kg frame.
WIDE_WALL = Path(__file__).resolve().parent / "rigs" / "wide_wall.toml"


@pytest.fixture(scope="session")
def rig() -> RigConfig:
    return load_rig_config(DEFAULT_RIG)


@pytest.fixture(scope="session")
def mockup() -> RigConfig:
    return load_rig_config(MOCKUP)


@pytest.fixture(scope="session")
def wide_wall() -> RigConfig:
    return load_rig_config(WIDE_WALL)
