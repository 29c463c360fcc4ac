"""Scenarios on real hardware: skipped unless pytest is given --rig serial:...|tcp:...|can:...."""
from __future__ import annotations

import pytest

from hil.scenarios import scenario
from hil.tests._rig_helpers import check_report_shape, quick


@pytest.mark.bench
@pytest.mark.parametrize("name", ["streaming", "underrun", "link_loss", "bad_frames"])
def test_unattended_scenarios_on_the_bench(name, rig_address, tmp_path):
    # Invariant: the scenarios that need no person pass on real hardware (run with --rig ADDRESS).
    rep = scenario(name)(quick(rig_address, tmp_path))
    check_report_shape(rep)
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]
