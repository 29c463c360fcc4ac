"""Follow trajectory: 12 straight moves between 4 points; cross-track error of the true path.

The same closed loop and move sequence as reach_goal; here the measure is how
far the frame's true path strays from the straight segment between the pose it
started from and its goal (maximum and RMS over the move): the virtual rig's
plant, or a served rig's --truth log; without truth (a bench) the estimated
path's, and the report says so. A move the planner refuses is reported as
refused, with its reason. Pass: 12 of 12 with maximum cross-track error <
0.05 m, each arriving. Quick (pytest): 2 moves.
"""
from __future__ import annotations

import numpy as np

from hil.scenarios import Options, Report
from hil.scenarios._common import true_tension_metrics
from hil.scenarios._goals import batches_refused, cross_track
from hil.scenarios.reach_goal import drive, leg_name, plot_legs, refused_case, release, worst_of
from hil.truth import label, path

MAX_CROSS_TRACK_M = 0.05


def run(opts: Options) -> Report:
    rep = Report("follow_trajectory")
    legs, pts, rig, truth = drive(opts, "follow_trajectory", (0, 1, 0))
    try:
        worst, truths = [], []
        for i, leg in enumerate(legs):
            if refused_case(rep, i, leg):
                continue
            track = path(truth, leg.start_tick, leg.end_tick) if truth is not None else \
                np.array(leg.result.est_pose).reshape(-1, 3)
            if len(track) == 0:
                rep.add(leg_name(i, leg), False, error="no pose recorded during the move", truth=label(truth))
                continue
            ct = cross_track(track[:, :2], leg.start[:2], leg.goal[:2])
            worst.append(float(ct.max()))
            truths.append(true_tension_metrics(truth, opts.rig_config, leg.start_tick, leg.end_tick))
            rep.add(leg_name(i, leg), bool(ct.max() < MAX_CROSS_TRACK_M and leg.result.reached),
                    max_cross_track_m=float(ct.max()), rms_cross_track_m=float(np.sqrt(np.mean(ct ** 2))),
                    arrived=leg.result.reached, final_error_m=float(np.hypot(*(track[-1, :2] - leg.goal[:2]))),
                    seconds=leg.result.ticks / 100.0, note=leg.result.message, truth=label(truth),
                    measured_by="truth" if truth is not None else "IMU estimate",
                    batches_refused=str(batches_refused(rig, leg.start_tick, leg.end_tick)), **truths[-1])
        rep.add("worst cross-track", len(worst) == len(legs) and bool(worst) and max(worst) < MAX_CROSS_TRACK_M,
                max_cross_track_m=max(worst, default=None), limit_m=MAX_CROSS_TRACK_M, moves=len(worst),
                measured_by="truth" if truth is not None else "IMU estimate", **worst_of(truths))
        plot_legs(rep, opts, "follow_trajectory", truth, legs, pts,
                  f"follow trajectory: worst cross-track {1000 * max(worst, default=float('nan')):.1f} mm")
    finally:
        release(rig)
    return rep
