"""The report's acceptance tests with numbers, against the virtual rig (quick versions).

Each must pass: pose_estimation measures the estimator alone, reach_goal and
follow_trajectory the whole closed loop (planner + firmware + plant). The
quick versions run 2 moves on a smaller square; the CLI runs the full 12.
"""
from __future__ import annotations

import math

import pytest

from hil.scenarios import scenario
from hil.tests._rig_helpers import check_report_shape, other_rig, quick

pytestmark = pytest.mark.sim


def _pose_ok(rep) -> None:
    check_report_shape(rep)
    points = [c for c in rep.cases if c.name.startswith("(")]
    assert len(points) == 4
    for c in points:
        assert math.isfinite(c.metrics["position_error_m"])
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]


def test_pose_estimation_meets_the_goal(rig_address, tmp_path):
    # Invariant: the estimate from the IMUs (mounting error calibrated at the surveyed start) is
    # within 0.1 m / 7.5 deg of the true pose at every point, mean < 0.03 m.
    _pose_ok(scenario("pose_estimation")(quick(rig_address, tmp_path)))


def test_pose_estimation_on_another_rig(tmp_path):
    # Invariant: the same holds on a generated rig (other wall, anchor layout, mass).
    _pose_ok(scenario("pose_estimation")(quick("sim", tmp_path, rig_config=other_rig(tmp_path))))


@pytest.fixture(scope="module")
def reach_report(tmp_path_factory):
    return scenario("reach_goal")(quick("sim", tmp_path_factory.mktemp("reach")))


def test_reach_goal_reports_every_move(reach_report):
    # Invariant: the scenario ran its moves with the planner in the loop and measured each final
    # error against the truth (finite numbers), and wrote its plot.
    check_report_shape(reach_report)
    moves = [c for c in reach_report.cases if c.name.startswith("move")]
    assert len(moves) == 2
    assert all(math.isfinite(c.metrics["position_error_m"]) for c in moves)
    assert reach_report.plots and reach_report.plots[0].exists()


def test_reach_goal_meets_the_goal(reach_report):
    # Invariant: each move ends within 0.1 m and 7.5 deg, median final error < 0.02 m.
    assert reach_report.passed, [(c.name, c.metrics) for c in reach_report.cases if not c.passed]


def test_reach_goal_keeps_true_tensions_in_band(reach_report):
    # Invariant (issue 13 item 2, as far as this design gets it): in every quick move on full
    # scale, seed 1, all five true wire tensions are inside [0.5 min_n, 1.1 max_n] for at least
    # 80 % of the move's ticks, no wire ever exceeds 1.1 max_n (2530 N), and some wire is below
    # 50 N for at most 6 % of the ticks. Measured (worst move): 0.82 / 2037 N / 0.05 with the
    # pay-out ramps, the drums' inertia fed forward, the firmware's closed-loop pay-out speed and
    # slack take-up (python tools/true_tension_table.py over the quick campaign, docs/planner.md
    # "Campaign figures"; a 100 N floor margin gave 0.95 / 1829 N / 0.02 but let a lengthening
    # wire's break move the frame 20.4 mm before detection, so it is off); before the ramps and
    # feed-forward 0.71 / 1924 N / 0.129, which this fails.
    moves = [c.metrics for c in reach_report.cases if c.name.startswith("move")]
    assert len(moves) == 2
    for m in moves:
        assert m["true_tension_in_band_fraction"] >= 0.80, m
        assert m["true_tension_max_n"] <= 1.1 * 2300.0, m
        assert m["true_slack_fraction"] <= 0.06, m


def test_follow_trajectory_meets_the_goal(tmp_path):
    # Invariant: each straight move keeps its maximum cross-track error under 0.05 m and arrives.
    rep = scenario("follow_trajectory")(quick("sim", tmp_path))
    check_report_shape(rep)
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]


def test_reach_goal_on_another_rig(tmp_path):
    # Invariant: the closed loop takes everything from the rig file, so it also reaches its goals
    # on a generated rig (other wall size, anchor layout and mass).
    rep = scenario("reach_goal")(quick("sim", tmp_path, rig_config=other_rig(tmp_path)))
    check_report_shape(rep)
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]


def test_follow_trajectory_on_another_rig(tmp_path):
    # Invariant: the straight moves keep their cross-track error under 0.05 m and arrive on a
    # generated rig too (other wall size, anchor layout and mass), with the rig file's fault
    # thresholds armed (a wire the planner let go slack for 3 s would stop the run).
    rep = scenario("follow_trajectory")(quick("sim", tmp_path, rig_config=other_rig(tmp_path)))
    check_report_shape(rep)
    assert rep.passed, [(c.name, c.metrics) for c in rep.cases if not c.passed]
