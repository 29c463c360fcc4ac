"""The fault and link scenarios against the virtual rig (quick versions, full pass required)."""
from __future__ import annotations

import json

import pytest

from hil.scenarios import scenario
from hil.tests._rig_helpers import (MOCKUP, assert_streaming_spliced, check_report_shape,
                                    loaded_full_scale, other_rig, quick)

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


def test_link_attacks_refused(tmp_path):
    # Invariant (issue 16): every attack on the TCP link is refused and changes nothing: unsigned
    # PINGs do not keep a drive alive, a reordered release does not end a hold, one frame cannot
    # exhaust the sequence space, floods do not delay ticks beyond their normal lateness or get a
    # larger answer, a 1-byte key is refused, a second connection cannot drop the host, a torn
    # frame's reject never reaches the next host.
    rep = scenario("link_attacks")(quick("sim", tmp_path))
    check_report_shape(rep)
    assert len(rep.cases) == 11
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]


def test_streaming_splices_exactly_in_real_time(tmp_path):
    # Invariant: at 1 Hz and 10 Hz every batch takes effect at exactly its stated tick, none refused,
    # no telemetry lost, with the wall clock running (the timing figures mean something only in real time);
    # the tick clock keeps 10 ms on average. Jitter is not a verdict here (a loaded 2-core machine
    # sees spikes of several ticks): the sim's tick lateness is the `make bench` figure
    # sim.rt_tick_late_p99; the test only checks the figure is reported.
    # Sized for a loaded 2-core machine (loaded_full_scale: a 9-tick lead). Not the scenario's own
    # verdict, which also wants zero underruns: at 1 Hz a host that other jobs stall past the lead
    # delivers the next batch a tick after the last one ran out, and the firmware rightly holds the
    # last point for that tick. Whether the host keeps pace is a timing figure.
    rep = scenario("streaming")(quick("sim:realtime", tmp_path, rig_config=loaded_full_scale(tmp_path)))
    check_report_shape(rep)
    assert_streaming_spliced([{"name": c.name, "metrics": c.metrics} for c in rep.cases])
    assert rep.plots and rep.plots[0].stat().st_size > 1000


@pytest.mark.parametrize("rig,name", [(rig, name) for name in ["underrun", "link_loss", "wire_break"]
                                      for rig in ["generated", "mockup"]])
def test_fault_scenarios_pass_on_other_rigs(name, rig, tmp_path):
    # Invariant: the scenarios and the fault thresholds come from the rig file, so they hold on
    # the mock-up (150-1500 N: a break at 150 N commanded must still be seen) and on a rig that
    # ships with neither file (other wall, anchors, mass).
    cfg = other_rig(tmp_path) if rig == "generated" else MOCKUP
    rep = scenario(name)(quick("sim", tmp_path, rig_config=cfg))
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]


def test_cli_run_writes_the_report_and_exits_by_result(tmp_path):
    # Invariant: `python -m hil run` writes the JSON report and exits 0 only when it passed.
    from hil.__main__ import main
    out = tmp_path / "r.json"
    assert main(["run", "underrun", "--rig", "sim", "--quick", "--report", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["scenario"] == "underrun" and data["passed"] is True
    assert main(["run", "no_such", "--rig", "sim"]) == 2

