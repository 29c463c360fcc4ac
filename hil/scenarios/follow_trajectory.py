"""Follow trajectory: 12 straight moves between 4 points; cross-track error of the true path.

The same closed loop and move sequence as reach_goal; here the measure is how
far the frame's true path strays from the straight segment between the pose it
started from and its goal (maximum and RMS over the move). Pass: 12 of 12 with
maximum cross-track error < 0.05 m, each arriving. Quick (pytest): 2 moves.
"""
from __future__ import annotations

import numpy as np

from hil.scenarios import Options, Report
from hil.scenarios._goals import cross_track, truth_path
from hil.scenarios.reach_goal import drive, plot_legs

MAX_CROSS_TRACK_M = 0.05


def run(opts: Options) -> Report:
    rep = Report("follow_trajectory")
    legs, pts, rig, vrig = drive(opts, (0, 1, 0))
    try:
        worst = []
        for i, leg in enumerate(legs):
            path = truth_path(vrig, leg.start_tick, leg.end_tick)
            if len(path) == 0:
                rep.add(f"move {i + 1}", False, error="no ground truth (bench): measure the path by hand")
                continue
            ct = cross_track(path[:, :2], leg.start[:2], leg.goal[:2])
            worst.append(float(ct.max()))
            rep.add(f"move {i + 1}: ({leg.start[0]:.2f}, {leg.start[1]:.2f}) -> ({leg.goal[0]:.2f}, {leg.goal[1]:.2f})",
                    bool(ct.max() < MAX_CROSS_TRACK_M and leg.result.reached),
                    max_cross_track_m=float(ct.max()), rms_cross_track_m=float(np.sqrt(np.mean(ct ** 2))),
                    arrived=leg.result.reached, final_error_m=float(np.hypot(*(path[-1, :2] - leg.goal[:2]))),
                    seconds=leg.result.ticks / 100.0)
        plot_legs(rep, opts, "follow_trajectory", vrig, legs, pts,
                  f"follow trajectory: worst cross-track {1000 * max(worst, default=float('nan')):.1f} mm")
    finally:
        rig.close()
    return rep
