"""python -m hil: the HIL harness command line.

    python -m hil list
    python -m hil run SCENARIO --rig ADDRESS [--rig-config FILE] [--report FILE.json] [--seed N] [--quick]
    python -m hil demo [--rig-config FILE] [--seed N] [--plot FILE.png]
    python -m hil bench            # prints `rig.lockstep_realtime_factor X ratio`
    python -m hil campaign --scenarios A,B --rig-configs F... [--generate K] --seeds 1-10 --jobs N --out DIR
    python -m hil campaign-table DIR [--docs FILE.md ...]   # summary (and docs tables) from campaign output
    python -m hil serve [--rig-config FILE] [--seed N] [--link tcp:HOST:PORT|pty] [--key-file FILE]
                        [--speed X] [--truth FILE.jsonl]      # the virtual rig as a bench (hil/serve.py)

ADDRESS: sim (lock-step virtual rig), sim:realtime, serial:PORT_OR_URL, tcp:HOST:PORT,
can:INTERFACE:CHANNEL. `run` exits 0 only when the scenario passed.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from host_tools.cli import EXIT_BAD_INPUT, ArgumentParser, BadInput, check_reachable, positive
from hil.scenarios import NAMES, Options, describe, scenario
from host_tools.config import DEFAULT_RIG

if TYPE_CHECKING:
    import host_tools.session

TOP = Path(__file__).resolve().parent.parent


def _cmd_list(_: argparse.Namespace) -> int:
    for name in NAMES:
        print(f"{name:18s} {describe(name)}")
    return 0


def _check_rig_file(path: Path, virtual: bool) -> None:
    """The planner's loader checks the rig file (file and key named); the virtual rig's plant
    then reads its [plant] section (named the same way)."""
    from host_tools.config import RigConfigError, load_rig_config
    from hil.plant import PlantConfigError, load_plant_params
    try:
        load_rig_config(path)
        if virtual:
            load_plant_params(path)
    except (RigConfigError, PlantConfigError) as exc:
        raise BadInput(str(exc)) from None


def _check_writable(option: str, path: Path) -> None:
    """BadInput unless a file can be written at path (its folder is made if missing)."""
    if path.is_dir():
        raise BadInput(f"{option} {path}: is a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"{option} {path}: cannot make its folder: {exc.strerror}") from None
    existed = path.exists()
    try:
        with open(path, "a"):                 # appends nothing; a new empty file is removed again
            pass
    except OSError as exc:
        raise BadInput(f"{option} {path}: cannot write: {exc.strerror}") from None
    if not existed:
        path.unlink()


def _check_seed(seed: int) -> None:
    if seed < 0:
        raise BadInput(f"--seed must be >= 0, got {seed}")


def _check_run(args: argparse.Namespace) -> None:
    """Everything `run` can check before it opens the rig (bad input: exit 2, nothing sent)."""
    from host_tools.session import check_address, load_key
    from host_tools.session import RigError
    if args.scenario not in NAMES:
        raise BadInput(f"unknown scenario {args.scenario!r}; one of: {', '.join(NAMES)}")
    _check_seed(args.seed)
    virtual = args.rig.partition(":")[0] == "sim"
    try:
        check_address(args.rig)
        if not virtual:
            load_key(None)
    except RigError as exc:
        raise BadInput(str(exc)) from None
    _check_rig_file(Path(args.rig_config), virtual)
    if args.report:
        _check_writable("--report", Path(args.report))
    if args.truth is not None:
        if virtual:
            raise BadInput(f"--truth {args.truth}: the {args.rig} rig has its truth in this process;"
                           " --truth is for a served rig's log (python -m hil serve)")
        from hil.truth import LogTruth, TruthError
        try:
            LogTruth(args.truth).close()
        except TruthError as exc:
            raise BadInput(str(exc)) from None
    if not virtual:
        check_reachable(args.rig)


def _cmd_run(args: argparse.Namespace) -> int:
    from host_tools.session import RigError
    from hil.sim_process import SimError
    from hil.truth import TruthError
    from hil.virtual_rig import VirtualRigError
    _check_run(args)
    report_path = Path(args.report) if args.report else None
    out_dir = report_path.parent if report_path else TOP / "build" / "hil"
    opts = Options(address=args.rig, rig_config=Path(args.rig_config), seed=args.seed, quick=args.quick,
                   out_dir=out_dir, truth_log=Path(args.truth) if args.truth else None)
    t0 = time.monotonic()
    opts.say(f"{args.scenario}: on {args.rig}, {Path(args.rig_config).name}, seed {args.seed}"
             + (", quick" if args.quick else "") + (f", truth from {args.truth}" if args.truth else ""))
    try:
        rep = scenario(args.scenario)(opts)
    except (RigError, VirtualRigError, SimError, TruthError) as exc:
        print(f"hil run {args.scenario}: stopped: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 1
    for case in rep.cases:
        print(f"{'PASS' if case.passed else 'FAIL'}  {case.name}  "
              + " ".join(f"{k}={_fmt(v)}" for k, v in case.metrics.items()))
    for name, why in rep.not_checked:
        print(f"SKIP  {name}  not checked: {why}")
    skipped = f", {len(rep.not_checked)} not checked" if rep.not_checked else ""
    print(f"{rep.scenario}: {'PASSED' if rep.passed else 'FAILED'} "
          f"({sum(c.passed for c in rep.cases)}/{len(rep.cases)} cases{skipped}, {time.monotonic() - t0:.1f} s)")
    if report_path:
        rep.write(report_path)
        print(f"report: {report_path}")
    for p in rep.plots:
        print(f"plot: {p}")
    return 0 if rep.passed else 1


def _fmt(v: object) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _cmd_demo(args: argparse.Namespace) -> int:
    """Lock-step virtual rig, full-scale frame, the planner in the loop, one move between two points."""
    from host_tools.loop import ClosedLoop
    from host_tools.operator import drive
    from hil.rig import open_rig
    from hil.scenarios._common import figure
    from hil.scenarios._goals import square_points, surveyed_start
    from hil.truth import TraceTruth, path

    rig_config = Path(args.rig_config)
    t0 = time.monotonic()
    rig, vrig = open_rig("sim", rig_config=rig_config, seed=args.seed, telemetry_every=10)
    assert vrig is not None
    truth = TraceTruth(vrig)
    with rig:
        loop = ClosedLoop(rig)
        loop.start(known_pose=surveyed_start(rig_config))
        a, b = square_points(loop.cfg, 0.1, 0.07)[[0, 2]]
        print(f"demo: {loop.cfg.name} frame, virtual rig (lock-step, seed {args.seed});"
              f" moving ({a[0]:.3f}, {a[1]:.3f}) -> ({b[0]:.3f}, {b[1]:.3f}) m", flush=True)
        # The operator's move (python -m host_tools move): the same loop and progress lines.
        first = drive(rig, loop, float(a[0]), float(a[1]), None, 240.0, sys.stdout)
        start_tick = rig.next_tick()
        start = truth.pose_at(start_tick - 1)
        res = drive(rig, loop, float(b[0]), float(b[1]), None, 240.0, sys.stdout)
        end_tick = rig.next_tick()
        true_path = path(truth, start_tick, end_tick)
        final = truth.pose_at(end_tick - 1)
        wall = time.monotonic() - t0
        sim_s = rig.next_tick() / 100.0
    err = float(np.hypot(*(final[:2] - res.goal[:2])))
    rot_err = math.degrees(abs(final[2] - res.goal[2]))
    print(f"demo: first leg {'arrived' if first.reached else 'did NOT arrive'}; "
          f"move {'arrived' if res.reached else 'did NOT arrive'} in {res.ticks / 100:.1f} s of controller time")
    print(f"demo: final error {1000 * err:.1f} mm, rotation error {rot_err:.2f} deg"
          f" (goal {res.goal[0]:.3f}, {res.goal[1]:.3f} m, {math.degrees(res.goal[2]):.2f} deg)")
    print(f"demo: {sim_s:.1f} s simulated in {wall:.1f} s wall ({sim_s / wall:.1f}x real time),"
          f" {loop.batches_sent} batches")
    plt, fig, ax = figure(1, 1, (7.0, 6.0))
    ax0 = ax[0, 0]
    est = np.array(res.est_pose).reshape(-1, 3)
    ax0.plot(true_path[:, 0], true_path[:, 1], lw=2, label="true path (plant)")
    ax0.plot(est[:, 0], est[:, 1], lw=1, ls="--", label="estimate (IMUs, host)")
    ax0.plot([start[0], b[0]], [start[1], b[1]], "k:", label="straight line")
    ax0.plot(*start[:2], "go", label="start point (true)")
    ax0.plot(*b, "rs", mfc="none", ms=10, label="goal")
    ax0.set_aspect("equal")
    ax0.set_xlabel("x, m")
    ax0.set_ylabel("y, m")
    ax0.set_title(f"demo: {loop.cfg.name} rig ({rig_config.name}), seed {args.seed}:"
                  f" final error {1000 * err:.1f} mm", fontsize=10)
    ax0.legend(fontsize=8)
    out = Path(args.plot)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    print(f"demo: plot {out}")
    ok = res.reached and err <= 0.1 and rot_err <= 7.5
    if not ok:
        print("demo: the move did not end within 0.1 m and 7.5 deg of its goal", file=sys.stderr)
    return 0 if ok else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    """Lock-step speed of the virtual rig itself: plant + sim + link, every telemetry frame and IMU
    sample read and decoded, a 100-point batch submitted (and acked) every 10 ticks. The batch is
    the planner's hold at the start, computed once, so the planner's own cost is not counted.
    The firmware in process (the default, `rig.lockstep_*`) and as the sim program
    (`rig.lockstep_program_*`), in turns, so their ratio is measured at the same load."""
    if args.campaign:
        return _bench_campaign(args)
    runs: dict[bool, list[tuple[float, float, float]]] = {True: [], False: []}
    for in_process in (True, False, True, False):
        runs[in_process].append(_bench_lockstep(args, in_process))
    for in_process, prefix in ((True, "rig.lockstep"), (False, "rig.lockstep_program")):
        factor, host_us, sim_us = (float(np.median(col)) for col in zip(*runs[in_process]))
        print(f"{prefix}_realtime_factor {factor:.1f} ratio")
        # CPU time per tick of each side (the figures a loaded machine changes least): where the time goes.
        print(f"{prefix}_host_cpu_us_per_tick {host_us:.0f} us")
        if not in_process:
            print(f"{prefix}_sim_cpu_us_per_tick {sim_us:.0f} us")
    return 0


def _bench_lockstep(args: argparse.Namespace, in_process: bool) -> tuple[float, float, float]:
    """(controller s per wall s, this process's CPU us per tick, the sim program's CPU us per tick)."""
    from hil.rig import open_rig
    from hil.scenarios._common import start_holding

    rig, vrig = open_rig("sim", rig_config=Path(args.rig_config), seed=args.seed, sim_in_process=in_process)
    assert vrig is not None
    with rig:
        loop = start_holding(rig, seconds=0.2)
        hold = loop.controller.update(loop.estimate(), rig.next_tick() + 1000)
        assert hold is not None
        ticks = int(args.seconds * 100)
        sim_pid = None if in_process else vrig.sim.proc.pid      # type: ignore[union-attr]
        t0, cpu0 = time.perf_counter(), time.process_time()
        sim0 = _cpu_s(sim_pid) if sim_pid else 0.0
        _bench_ticks(rig, hold.setpoints, ticks)
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
        sim_cpu = _cpu_s(sim_pid) - sim0 if sim_pid else 0.0
        assert rig.latest_telemetry().underruns == 0    # type: ignore[union-attr]
    return ticks / 100.0 / wall, 1e6 * cpu / ticks, 1e6 * sim_cpu / ticks


def _bench_ticks(rig: "host_tools.session.Session", setpoints: np.ndarray, ticks: int) -> None:
    """The timed part of the bench (tools/profile_lockstep.py bench samples it): `ticks` ticks, a
    batch submitted and acked every 10."""
    end = rig.next_tick() + ticks
    while rig.next_tick() < end:
        now = rig.next_tick()
        rig.submit_batch(now + 5, setpoints)
        rig.wait_until_tick(now + 10)


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _bench_campaign(args: argparse.Namespace) -> int:
    """A small real campaign on 2 workers: reach_goal and follow_trajectory in full on seed 1 and
    quick on seeds 2-3 (each seed's pair shares one drive, as in any campaign). Prints, per size,
    the wall and CPU seconds a run takes, the campaign's wall time per run, and what 100 full runs
    on a dedicated 2-core machine take: CPU-bound, two workers at once, so 100 x the CPU of a full
    run / 2 (the wall time of a loaded machine says more about its load than about the code)."""
    import tempfile
    from hil import campaign
    scenarios, rig = ["reach_goal", "follow_trajectory"], [Path(args.rig_config)]
    specs = campaign.plan(scenarios, rig, [1], quick=False) + campaign.plan(scenarios, rig, [2, 3], quick=True)
    with tempfile.TemporaryDirectory(prefix="wallbot-campaign-bench-") as tmp:
        t0 = time.monotonic()
        rows = campaign.run_campaign(specs, Path(tmp), jobs=2)
        elapsed = time.monotonic() - t0
    print(f"campaign.elapsed_s_per_run {elapsed / len(rows):.1f} s")      # the campaign's wall time / its runs
    for size, quick in (("full", False), ("quick", True)):
        sel = [r for r in rows if r["quick"] == quick]
        # wall_s: a run's share of its drive's wall time in its worker; cpu_s: that worker's CPU
        # (the firmware's included: it runs in the worker in lock-step), which the load changes little.
        print(f"campaign.{size}_wall_s_per_run {sum(r['wall_s'] for r in sel) / len(sel):.1f} s")
        print(f"campaign.{size}_cpu_s_per_run {sum(r['cpu_s'] for r in sel) / len(sel):.1f} s")
        print(f"campaign.{size}_runs_passed {sum(r['passed'] for r in sel)} runs")
    full_cpu = sum(r["cpu_s"] for r in rows if not r["quick"]) / sum(not r["quick"] for r in rows)
    print(f"campaign.full_100_runs_2_cores_min {100 * full_cpu / 2 / 60:.0f} min")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from hil.serve import serve
    _check_seed(args.seed)
    return serve(args)


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="python -m hil", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="the scenarios")
    run = sub.add_parser("run", help="run one scenario")
    run.add_argument("scenario", help=", ".join(NAMES))
    run.add_argument("--rig", required=True, help="sim | sim:realtime | serial:PORT | tcp:HOST:PORT | can:IF:CH")
    run.add_argument("--report", help="write the JSON report here (the PNG goes beside it)")
    run.add_argument("--quick", action="store_true", help="the short version pytest runs")
    run.add_argument("--truth", metavar="FILE.jsonl",
                     help="a served rig's truth log (python -m hil serve --truth): truth where a scenario needs it")
    for p in (run, sub.add_parser("demo", help="move the full-scale frame between two points"),
              sub.add_parser("bench", help="print rig.lockstep_realtime_factor"),
              sub.add_parser("serve", help="serve the virtual rig on a link, as a bench")):
        p.add_argument("--rig-config", default=str(DEFAULT_RIG), help="rig TOML (default: full scale)")
        p.add_argument("--seed", type=int, default=1, help="plant seed (mismatch and noise)")
    demo = sub.choices["demo"]  # type: ignore[attr-defined]
    demo.add_argument("--plot", default=str(TOP / "build" / "demo_trajectory.png"))
    bench = sub.choices["bench"]  # type: ignore[attr-defined]
    bench.add_argument("--seconds", type=float, default=15.0, help="controller seconds of each of the 4 runs")
    bench.add_argument("--campaign", action="store_true", help="time a small campaign instead (campaign.* figures)")
    from hil import campaign
    campaign.add_arguments(sub.add_parser("campaign", help="every scenario x rig x seed, in parallel"))
    table = sub.add_parser("campaign-table", help="summary.md/png (and docs tables) from campaign output")
    table.add_argument("dir", help="a campaign's --out directory")
    table.add_argument("--docs", nargs="*", default=[], metavar="FILE",
                       help="rewrite the <!-- campaign-table --> blocks of these docs")
    from hil.serve import add_arguments
    add_arguments(sub.choices["serve"])  # type: ignore[attr-defined]
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(argv)
    if args.cmd == "campaign":
        return campaign.main_campaign(args, argv)
    if args.cmd == "campaign-table":
        return campaign.main_table(args)
    try:
        if args.cmd in ("demo", "bench"):          # both run the lock-step virtual rig
            _check_seed(args.seed)
            _check_rig_file(Path(args.rig_config), virtual=True)
        if args.cmd == "demo":
            _check_writable("--plot", Path(args.plot))
        if args.cmd == "bench":
            positive("--seconds", args.seconds)
        return {"list": _cmd_list, "run": _cmd_run, "demo": _cmd_demo, "bench": _cmd_bench,
                "serve": _cmd_serve}[args.cmd](args)
    except BadInput as exc:
        print(f"python -m hil {args.cmd}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
