"""Pose estimation at 10 points: the planner's estimate from the IMUs against the frame's true pose.

The IMUs are calibrated once at the surveyed start pose (the mounting error shows
as an angle offset); then the frame is rigged at each of 10 points spread over
the inner workspace (virtual rig: a fresh rig, same seed, so the same IMUs) and
the least-squares estimate from 1 s of IMU samples is compared with the truth.
Pass: every point within 0.1 m and 7.5 deg, mean position error < 0.03 m.
A served rig or a bench cannot be re-rigged over the link: there it is one
point, where the frame hangs, against the --truth log (without one the
estimate is reported and the comparison listed as not checked; a person
measures the frame).
"""
from __future__ import annotations

import math

import numpy as np

from hil.rig import need_virtual
from hil.truth import NOT_AVAILABLE
from hil.scenarios import Options, Report
from hil.scenarios._common import figure, save_figure
from host_tools.loop import PoseSource
from hil.scenarios._goals import grid_points, surveyed_start
from host_tools.config import load_rig_config
from host_tools.estimation import least_squares_pose
from host_tools.planner import best_rotation

POS_LIMIT_M = 0.1
ROT_LIMIT_DEG = 7.5
MEAN_LIMIT_M = 0.03


def estimate_at(src: PoseSource, rounds: int) -> np.ndarray:
    """Least-squares pose from `rounds` IMU rounds averaged (angles averaged, then one fix)."""
    angles, rotation = src.mean_angles(rounds)
    return least_squares_pose(src.cfg, angles - src.cal.wire_offset_rad,
                              rotation - src.cal.rotation_offset_rad).pose


def run(opts: Options) -> Report:
    rep = Report("pose_estimation")
    cfg = load_rig_config(opts.rig_config)
    surveyed = surveyed_start(opts.rig_config)
    n = 4 if opts.quick else 10
    rounds = 5 if opts.quick else 10
    rig, vrig = opts.open_rig()
    with rig:
        src = PoseSource(rig, cfg)
        cal = src.calibrate(surveyed, rounds)
        measured: list[tuple[str, np.ndarray, np.ndarray | None]] = []
        if vrig is None:
            opts.say(f"pose_estimation: {opts.address} cannot be re-rigged over the link: one point,"
                     " where the frame hangs")
            est = estimate_at(PoseSource(rig, cfg, cal), rounds)
            truth_src = opts.truth(rig, vrig)
            measured.append(("where the frame hangs", est,
                             truth_src.pose_at(rig.next_tick() - 1) if truth_src is not None else None))
    if vrig is not None:
        pts = grid_points(cfg, n)
        rots, _ = best_rotation(cfg, pts)
        for k, ((x, y), rot) in enumerate(zip(pts, rots)):
            opts.say(f"pose_estimation: point {k + 1}/{n} ({x:.2f}, {y:.2f}) m")
            rig, vrig = opts.open_rig(start_pose=(float(x), float(y), float(rot)))
            with rig:
                est = estimate_at(PoseSource(rig, cfg, cal), rounds)
                measured.append((f"({x:.2f}, {y:.2f})", est, need_virtual(vrig, "ground truth").truth().pose))
    errors, truths, ests = [], [], []
    for name, est, truth in measured:
        if truth is None:
            rep.skip(name, f"estimate ({est[0]:.3f}, {est[1]:.3f}) m, {math.degrees(est[2]):.2f} deg;"
                           f" truth {NOT_AVAILABLE}: measure the frame by hand")
            continue
        pos_err = float(np.hypot(*(est[:2] - truth[:2])))
        rot_err = math.degrees(abs(est[2] - truth[2]))
        errors.append(pos_err)
        truths.append(truth)
        ests.append(est)
        rep.add(name, pos_err <= POS_LIMIT_M and rot_err <= ROT_LIMIT_DEG,
                true_x_m=truth[0], true_y_m=truth[1], true_rot_deg=math.degrees(truth[2]),
                est_x_m=est[0], est_y_m=est[1], est_rot_deg=math.degrees(est[2]),
                position_error_m=pos_err, rotation_error_deg=rot_err)
    mean = float(np.mean(errors)) if errors else float("nan")
    if errors:
        rep.add("mean position error", mean < MEAN_LIMIT_M, mean_error_m=mean, max_error_m=max(errors),
                limit_m=MEAN_LIMIT_M, points=len(errors),
                calibration_offsets_deg=str(np.round(np.degrees(cal.wire_offset_rad), 3).tolist()))
    if truths:
        plt, fig, ax = figure(1, 1, (6.0, 6.0))
        t, e = np.array(truths), np.array(ests)
        a = ax[0, 0]
        a.plot(t[:, 0], t[:, 1], "o", label="true")
        a.plot(e[:, 0], e[:, 1], "x", label="estimated")
        for ti, ei in zip(t, e):
            a.annotate(f"{1000 * np.hypot(*(ei[:2] - ti[:2])):.0f} mm", ti[:2], fontsize=7)
        a.set_aspect("equal")
        a.set_xlabel("x, m")
        a.set_ylabel("y, m")
        a.set_title(f"pose estimation: mean error {1000 * mean:.1f} mm")
        a.legend()
        save_figure(rep, opts, plt, fig, "pose_estimation")
    return rep
