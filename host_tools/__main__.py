"""python -m host_tools: plan a move, map the workspace, run the planner benchmarks.

Every subcommand takes --rig-config FILE (default host_tools/rigs/full_scale.toml)
and --json. Exit status: 0 done, 1 refused (infeasible goal or move), 2 bad input.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .config import DEFAULT_RIG, RigConfig, RigConfigError, load_rig_config
from .planner import InfeasibleMoveError, plan_move


def _plan(rig: RigConfig, args: argparse.Namespace) -> tuple[int, dict[str, Any], str]:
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
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(path, np.column_stack([smp.times, smp.poses, smp.velocities, smp.accels, move.tensions]),
                   delimiter=",", fmt="%.6g",
                   header="t_s,x_m,y_m,rot_rad,vx,vy,omega,ax,ay,alpha,T1_n,T2_n,T3_n,T4_n,T5_n")
        out["samples"] = str(path)
    text = (f"move {start[0]:.3f},{start[1]:.3f} -> {move.goal[0]:.3f},{move.goal[1]:.3f} m at"
            f" {out['goal_rotation_deg']:+.2f} deg: {out['duration_s']:.2f} s, {out['points']} points"
            f" ({out['batches']} batches), tensions {out['min_tension_n']:.0f}-{out['max_tension_n']:.0f} N"
            + "".join(f"\n  note: {n}" for n in move.notes))
    return 0, out, text


def _workspace(rig: RigConfig, args: argparse.Namespace) -> tuple[int, dict[str, Any], str]:
    from .workspace import inner_grid, layouts, plot_maps, tension_map, write_data
    if args.step <= 0:
        raise ValueError(f"--step must be > 0, got {args.step}")
    xs = np.arange(args.step / 2, rig.wall.width_m, args.step)
    ys = np.arange(args.step / 2, rig.wall.height_m, args.step)
    maps = [(label, r, tension_map(r, xs, ys)) for label, r in layouts(rig)]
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
    from .bench import bench_all, bench_cycle, bench_tension
    figs = {"tension": bench_tension, "cycle": bench_cycle, "all": bench_all}[args.which](rig)
    out = {k: v for k, (v, _) in figs.items()}
    text = "\n".join(f"{k} {v:.6g} {unit}" for k, (v, unit) in figs.items())
    return 0, out, text


def main(argv: list[str] | None = None) -> int:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--rig-config", default=str(DEFAULT_RIG), help="rig TOML file")
    common.add_argument("--json", action="store_true", help="print one JSON object")
    ap = argparse.ArgumentParser(prog="python -m host_tools", description=__doc__,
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
    args = ap.parse_args(argv)
    try:
        rig = load_rig_config(args.rig_config)
        status, out, text = args.run(rig, args)
    except (RigConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(out, indent=2) if args.json else text)
    return status


if __name__ == "__main__":
    sys.exit(main())
