"""python -m host_tools: plan a move, map the workspace, run the planner benchmarks, and drive a rig.

Every subcommand takes --rig-config FILE (default host_tools/rigs/full_scale.toml)
and --json. Exit status: 0 done, 1 refused (infeasible goal or move), 2 bad input.

The operator's commands talk to a controller at --rig ADDRESS (serial:PORT_OR_URL,
tcp:HOST:PORT, can:INTERFACE:CHANNEL) with the link key from WALLBOT_LINK_KEY or
--key-file: move, calibrate, status, hold, clear-faults (docs/operator.md).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .cli import ArgumentParser, finite, positive
from .config import DEFAULT_RIG, RigConfig, RigConfigError, load_rig_config
from .planner import InfeasibleMoveError, plan_move


def _plan(rig: RigConfig, args: argparse.Namespace) -> tuple[int, dict[str, Any], str]:
    finite("--from", *args.start)
    finite("--from-rotation", args.start_rotation)
    finite("--to", *args.goal)
    if args.rotation is not None:
        finite("--rotation", args.rotation)
    start = np.array([args.start[0], args.start[1], math.radians(args.start_rotation)])
    rot = None if args.rotation is None else math.radians(args.rotation)
    try:
        move = plan_move(rig, start, args.goal[0], args.goal[1], rot)
    except InfeasibleMoveError as e:
        return 1, {"feasible": False, "reason": str(e)}, f"refused: {e}"
    smp = move.samples
    out = {"feasible": True, "start": start.tolist(), "goal": move.goal.tolist(),
           "goal_rotation_deg": math.degrees(move.goal[2]), "duration_s": move.trajectory.duration_s,
           "points": len(smp.times), "batches": math.ceil(len(smp.times) / rig.control.batch_points),
           "peak_speed_m_s": float(np.max(np.hypot(smp.velocities[:, 0], smp.velocities[:, 1]))),
           "max_tension_n": float(np.max(move.tensions)), "min_tension_n": float(np.min(move.tensions)),
           "notes": move.notes}
    if args.samples:
        path = Path(args.samples)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OSError(e.errno, e.strerror, str(path)) from None
        np.savetxt(path, np.column_stack([smp.times, smp.poses, smp.velocities, smp.accels, move.tensions]),
                   delimiter=",", fmt="%.6g",
                   header="t_s,x_m,y_m,rot_rad,vx,vy,omega,ax,ay,alpha,T1_n,T2_n,T3_n,T4_n,T5_n")
        out["samples"] = str(path)
    text = (f"move {start[0]:.3f},{start[1]:.3f} -> {move.goal[0]:.3f},{move.goal[1]:.3f} m at"
            f" {out['goal_rotation_deg']:+.2f} deg: {out['duration_s']:.2f} s, {out['points']} points"
            f" ({out['batches']} batches), tensions {out['min_tension_n']:.0f}-{out['max_tension_n']:.0f} N"
            + "".join(f"\n  note: {n}" for n in move.notes))
    return 0, out, text


def _progress(line: str) -> None:
    """Progress on stderr, so stdout stays the result (text or --json)."""
    print(line, file=sys.stderr, flush=True)


def _workspace(rig: RigConfig, args: argparse.Namespace) -> tuple[int, dict[str, Any], str]:
    from .workspace import inner_grid, layouts, plot_maps, tension_map, write_data
    positive("--step", args.step)
    xs = np.arange(args.step / 2, rig.wall.width_m, args.step)
    ys = np.arange(args.step / 2, rig.wall.height_m, args.step)
    maps = []
    for label, r in layouts(rig):
        _progress(f"workspace: mapping {label}, {len(xs)} x {len(ys)} points")
        maps.append((label, r, tension_map(r, xs, ys)))
    plot_maps(maps, Path(args.out))
    if args.data:
        write_data(maps, Path(args.data))
    summary = []
    for label, r, m in maps:
        inner = tension_map(r, *inner_grid(r))
        summary.append({"layout": label, "map_coverage_rot0": m.coverage_rot0,
                        "map_coverage_free": m.coverage_free,
                        "inner_grid_coverage_rot0": inner.coverage_rot0,
                        "inner_grid_coverage_free": inner.coverage_free,
                        "inner_grid_points": int(inner.peak_rot0_n.size)})
    out = {"png": args.out, "data": args.data, "step_m": args.step, "layouts": summary}
    text = "\n".join(f"{s['layout']}: inner grid feasible {100 * s['inner_grid_coverage_rot0']:.1f} %"
                     f" at rotation 0, {100 * s['inner_grid_coverage_free']:.1f} % with the rotation free"
                     for s in summary) + f"\nwrote {args.out}" + (f" and {args.data}" if args.data else "")
    return 0, out, text


def _bench(rig: RigConfig, args: argparse.Namespace) -> tuple[int, dict[str, Any], str]:
    from .bench import bench_cycle, bench_tension
    figs: dict[str, Any] = {}
    for which, run in (("tension", bench_tension), ("cycle", bench_cycle)):
        if args.which in (which, "all"):
            _progress(f"bench: {which} ...")
            figs.update(run(rig))
    out = {k: v for k, (v, _) in figs.items()}
    text = "\n".join(f"{k} {v:.6g} {unit}" for k, (v, unit) in figs.items())
    return 0, out, text


MOVE_EPILOG = """\
The IMUs' mounting error must be calibrated out before the pose is trusted: give the
surveyed pose the frame hangs at (--start-pose X Y DEG) and, with --calibration FILE,
the offsets found there are written to FILE; later moves take --calibration FILE alone.

A progress line comes at least every 2 s of controller time: pose estimate, distance to
go, estimated time left, wire currents, controller state. At the goal the stream stops:
the controller holds the last point, then safe-holds (the brakes hold the wires).

exit status:
  0    arrived (within the rig file's position and rotation tolerance)
  1    refused or faulted: the planner refused the goal or a re-plan, the controller
       refused a batch or latched a fault, the link failed, or the time ran out
       (the reason is printed)
  2    bad input: no key, a malformed or unreachable address, a non-finite number, a bad rig or
       calibration file (one line; nothing is sent)
  130  interrupted (Ctrl-C): safe-hold sent and acknowledged by the controller
"""


CALIBRATE_EPILOG = """\
Measures every winch's armature resistance R and back-EMF constant Ke where the frame
hangs: the wires' set-points stepped down from the hold tensions (every drum locked: V = R I),
then out-and-back moves of --travel along y and x (Ke from each drum's turns). The fit is
checked; only then is [winch_calibration] written into --rig-config (the rest of the file
and its comments are kept). The frame ends where it started. docs/operator.md "calibrate".

exit status:
  0    measured and written
  1    refused or faulted, or the fit failed a check (one line says which winch and why;
       the rig file is unchanged)
  2    bad input (one line; nothing is sent)
  130  interrupted (Ctrl-C): safe-hold sent and acknowledged by the controller
"""


def _operator_parsers(sub: Any, common: argparse.ArgumentParser) -> None:
    link = argparse.ArgumentParser(add_help=False)
    link.add_argument("--rig", required=True, metavar="ADDRESS",
                      help="serial:PORT_OR_URL | tcp:HOST:PORT | can:INTERFACE:CHANNEL")
    link.add_argument("--key-file", help="the link key as hex text (default: $WALLBOT_LINK_KEY)")
    p = sub.add_parser("move", parents=[common, link], help="move the frame to a goal on a rig",
                       epilog=MOVE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--to", dest="goal", type=float, nargs=2, required=True, metavar=("X", "Y"), help="goal, m")
    p.add_argument("--rotation", type=float, default=None, metavar="DEG",
                   help="fix the goal rotation (default: the planner picks it)")
    p.add_argument("--start-pose", type=float, nargs=3, metavar=("X", "Y", "DEG"),
                   help="surveyed pose the frame hangs at now: calibrate the IMUs there")
    p.add_argument("--calibration", metavar="FILE",
                   help="IMU calibration: written here after --start-pose, else read from here")
    p.add_argument("--timeout", type=float, default=600.0, metavar="S", help="give up after S s of controller time")
    p.set_defaults(operate="move")
    p = sub.add_parser("status", parents=[common, link], help="state, faults, pose, currents, batch of a rig")
    p.add_argument("--watch", action="store_true", help="repeat until Ctrl-C")
    p.add_argument("--interval", type=float, default=1.0, metavar="S", help="seconds between --watch lines")
    p.add_argument("--calibration", metavar="FILE", help="IMU calibration for the pose estimate")
    p.set_defaults(operate="status")
    p = sub.add_parser("calibrate", parents=[common, link], epilog=CALIBRATE_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       help="measure each winch's R and Ke on the hanging frame; write [winch_calibration]")
    p.add_argument("--start-pose", type=float, nargs=3, metavar=("X", "Y", "DEG"),
                   help="surveyed pose the frame hangs at now: calibrate the IMUs there")
    p.add_argument("--calibration", metavar="FILE", help="IMU calibration written by an earlier move")
    p.add_argument("--travel", type=float, default=0.15, metavar="M",
                   help="length of the out-and-back moves, m (default 0.15)")
    p.set_defaults(operate="calibrate")
    sub.add_parser("hold", parents=[common, link], help="safe-hold: no drive, the brakes hold the wires"
                   ).set_defaults(operate="hold")
    sub.add_parser("clear-faults", parents=[common, link],
                   help="clear latched faults (refused while a cause persists)").set_defaults(operate="clear-faults")


def _operate(args: argparse.Namespace) -> int:
    from .operator import (EXIT_BAD_INPUT, EXIT_REFUSED, OPERATOR_CAUSE, BadInput, calibrate, command, move,
                           prepare, status)
    from .session import RigError
    try:
        cfg = load_rig_config(args.rig_config)
        conn = prepare(args.rig, args.key_file, Path(args.rig_config), cfg)
        if args.operate == "move":
            return move(conn, args.goal[0], args.goal[1], args.rotation, args.start_pose, args.calibration,
                        args.timeout, args.json)
        if args.operate == "calibrate":
            return calibrate(conn, args.start_pose, args.calibration, args.travel, args.json)
        if args.operate == "status":
            return status(conn, args.watch, args.interval, args.calibration, args.json)
        if args.operate == "hold":
            return command(conn, "hold", lambda s: s.safe_hold(True, cause=OPERATOR_CAUSE), args.json)
        return command(conn, "clear-faults", lambda s: s.clear_faults(), args.json)
    except (RigConfigError, BadInput) as e:
        print(f"{args.operate}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RigError as e:
        print(f"{args.operate}: {e}", file=sys.stderr)
        return EXIT_REFUSED


def main(argv: list[str] | None = None) -> int:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--rig-config", default=str(DEFAULT_RIG), help="rig TOML file")
    common.add_argument("--json", action="store_true", help="print one JSON object")
    ap = ArgumentParser(prog="python -m host_tools", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("plan", parents=[common], help="plan and check a move")
    p.add_argument("--from", dest="start", type=float, nargs=2, required=True, metavar=("X", "Y"))
    p.add_argument("--from-rotation", dest="start_rotation", type=float, default=0.0, metavar="DEG")
    p.add_argument("--to", dest="goal", type=float, nargs=2, required=True, metavar=("X", "Y"))
    p.add_argument("--rotation", type=float, default=None, metavar="DEG",
                   help="fix the goal rotation (default: the planner picks it)")
    p.add_argument("--samples", help="write the 10 ms points as CSV")
    p.set_defaults(run=_plan)
    p = sub.add_parser("workspace", parents=[common], help="tension / feasibility maps, two anchor layouts")
    p.add_argument("--out", required=True, help="PNG file")
    p.add_argument("--data", help="map data, .npz or .csv")
    p.add_argument("--step", type=float, default=0.1, help="grid step, m")
    p.set_defaults(run=_workspace)
    p = sub.add_parser("bench", parents=[common], help="benchmarks")
    p.add_argument("which", choices=["tension", "cycle", "all"])
    p.add_argument("--lines", action="store_true", help="`name value unit` lines (default)")
    p.set_defaults(run=_bench)
    _operator_parsers(sub, common)
    args = ap.parse_args(argv)
    if getattr(args, "operate", None) is not None:
        return _operate(args)
    try:
        rig = load_rig_config(args.rig_config)
        status, out, text = args.run(rig, args)
    except (RigConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:                       # an output file (--samples, --out, --data)
        print(f"error: cannot write {e.filename}: {e.strerror}", file=sys.stderr)
        return 2
    print(json.dumps(out, indent=2) if args.json else text)
    return status


if __name__ == "__main__":
    sys.exit(main())
