"""The fault and link scenarios against the virtual rig (quick versions, full pass required)."""
from __future__ import annotations

import json

import pytest

from hil.scenarios import scenario
from hil.tests._rig_helpers import check_report_shape, other_rig, quick

pytestmark = pytest.mark.sim


@pytest.mark.parametrize("name", ["underrun", "link_loss", "bad_frames", "overcurrent", "stuck_sensor",
                                  "wire_break"])
def test_fault_scenario_passes(name, rig_address, tmp_path):
    # Invariant: each safety behaviour holds end to end through the real firmware and link: the
    # fault is detected and reported, nothing bad is applied, the frame moves < 0.02 m.
    rep = scenario(name)(quick(rig_address, tmp_path))
    check_report_shape(rep)
    failed = [(c.name, c.metrics) for c in rep.cases if not c.passed]
    assert rep.passed, failed


def test_streaming_splices_exactly_in_real_time(tmp_path):
    # Invariant: at 1 Hz and 10 Hz every batch takes effect at exactly its stated tick with no
    # underrun, with the wall clock running (the timing figures mean something only in real time).
    rep = scenario("streaming")(quick("sim:realtime", tmp_path))
    check_report_shape(rep)
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]
    assert all(c.metrics["clock"] == "wall" for c in rep.cases)
    assert rep.plots and rep.plots[0].stat().st_size > 1000


@pytest.mark.parametrize("name", ["underrun", "wire_break"])
def test_fault_scenarios_pass_on_another_rig(name, tmp_path):
    # Invariant: the scenarios take their geometry from the rig file, so they hold on a rig that
    # ships with neither file (other wall, anchors, mass).
    rep = scenario(name)(quick("sim", tmp_path, rig_config=other_rig(tmp_path)))
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]


def test_cli_run_writes_the_report_and_exits_by_result(tmp_path):
    # Invariant: `python -m hil run` writes the JSON report and exits 0 only when it passed.
    from hil.__main__ import main
    out = tmp_path / "r.json"
    assert main(["run", "underrun", "--rig", "sim", "--quick", "--report", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["scenario"] == "underrun" and data["passed"] is True
    assert main(["run", "no_such", "--rig", "sim"]) == 2

