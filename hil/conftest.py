"""pytest wiring for the HIL harness.

    pytest -m sim hil            everything against the virtual rig (the default rig)
    pytest -m bench --rig tcp:192.168.4.1:3333 hil   the hardware tests on a bench

`--rig ADDRESS` picks the rig the `rig_address` fixture hands to scenario tests;
tests marked `bench` need hardware and are skipped unless --rig names one.
"""
from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--rig", default=None, help="rig address for HIL tests (default: the virtual rig, sim)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    address = config.getoption("--rig")
    on_bench = address is not None and not address.startswith("sim")
    skip = pytest.mark.skip(reason="needs the bench: run with --rig serial:...|tcp:...|can:...")
    for item in items:
        if "bench" in item.keywords and not on_bench:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def rig_address(request: pytest.FixtureRequest) -> str:
    """The address scenario tests run against: --rig, or the lock-step virtual rig."""
    return request.config.getoption("--rig") or "sim"
