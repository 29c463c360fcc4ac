"""Where a lock-step scenario run's CPU goes: the round trip's parts, as a markdown table.

    python tools/profile_lockstep.py reach_goal [--quick] [--rig-config F] [--seed N] [--out F.prof]
    python tools/profile_lockstep.py bench [--seconds S]     # the loop `python -m hil bench` times

Runs the scenario on `sim` under cProfile with CPU time as its clock (a loaded machine's
preemption is not counted, so the shares hold at any load), then prints each part's CPU
seconds and share of the run: the plant, the step records and trace, the sim round trip (the
program's socket) or call (the library), the link both ways, the estimator, the planner's
tension distribution and trajectory, the scenario's truth arrays; the sim program's own CPU
(a child process) is added from getrusage. The table of docs/virtual-rig.md "Speed" comes
from this command (run on the tree before and after, at the same time).

`bench` samples instead of tracing: the bench's tick is ~140 small calls, and cProfile's two
clock reads a call (~1.5-4 us each for the CPU clock here) cost more than most of them, so
its shares would count calls, not time. A SIGPROF timer on this process's CPU time (every
~4 ms, the kernel's tick) stops the loop at a random point of its CPU time; each sample goes
to the innermost part of BENCH_PARTS on the stack, so the rows do not overlap and a part's
share is its share of the loop's CPU at any load (the machine's other work is not counted).
"""
from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import resource
import signal
import sys
import time
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(TOP))

# (part, [(file suffix, function)], [(file suffix, function)] to subtract): cumulative CPU of
# entry points; the rows do not overlap except the last planner row, which holds the two above it.
PARTS: list[tuple[str, list[tuple[str, str]], list[tuple[str, str]]]] = [
    ("plant step + sensors (numba kernel)", [("hil/plant/model.py", "advance"), ("hil/plant/model.py", "sense")], []),
    ("sim step: STEP/OUTP records and the socket round trip (program) or the call, firmware included (library)",
     [("hil/sim_process.py", "step")], []),
    ("trace and outputs", [("hil/virtual_rig.py", "_apply")], [("hil/plant/model.py", "advance")]),
    # (its few ticks left to Python, ~1 in 1024, are also in the rows above)
    ("compiled ticks (library): plant, records, the firmware's call, the trace's entries",
     [("hil/virtual_rig.py", "_run_compiled")], []),
    ("link in: telemetry, IMU, acks (read, COBS, CRC, MAC, decode)", [("host_tools/session.py", "_pump")], []),
    ("link out: batch encode, MAC, write; ack wait", [("host_tools/session.py", "submit_batch")], []),
    ("estimator: pose fix + Kalman", [("host_tools/loop.py", "estimate")], []),
    ("planner: tension distribution", [("host_tools/planner.py", "solve_points")], []),
    ("planner: trajectory search", [("host_tools/controller.py", "_replan")], []),
    ("planner: whole re-plan (incl. the two above)", [("host_tools/controller.py", "update")], []),
    ("scenario: truth arrays", [("hil/virtual_rig.py", "arrays")], []),
]


def _cum(st: dict, keys: list[tuple[str, str]]) -> float:
    return sum(ct for (f, _, fn), (_, _, _, ct, _) in st.items()
               if any(fn == kfn and f.endswith(kf) for kf, kfn in keys))


def _cum_under(st: dict, keys: list[tuple[str, str]], callers: list[tuple[str, str]]) -> float:
    """Cumulative CPU of the `keys` functions when called by one of `callers` (Plant.advance also
    runs when the plant is rigged, outside the trace's _apply)."""
    return sum(ct for (f, _, fn), (_, _, _, _, by) in st.items() if any(fn == kfn and f.endswith(kf) for kf, kfn in keys)
               for (cf, _, cfn), (_, _, _, ct) in by.items() if any(cfn == k and cf.endswith(kf) for kf, k in callers))


def breakdown(stats: pstats.Stats, total_s: float, sim_child_s: float) -> str:
    st = stats.stats  # type: ignore[attr-defined]
    lines = ["| part | CPU s | share |", "|---|---|---|"]
    for name, keys, less in PARTS:
        cpu = _cum(st, keys) - _cum_under(st, less, keys)
        lines.append(f"| {name} | {cpu:.1f} | {100 * cpu / total_s:.0f} % |")
    if sim_child_s > 0:
        lines.append(f"| sim program's own CPU (its process) | {sim_child_s:.1f} | {100 * sim_child_s / total_s:.0f} % |")
    lines.append(f"| whole run (harness + sim) | {total_s:.1f} | 100 % |")
    return "\n".join(lines)


# The bench loop's parts, innermost first where they nest (a sample goes to the first part
# found walking out from the sampled frame): (part, file suffix, function).
BENCH_PARTS: list[tuple[str, str, str]] = [
    ("plant: step (numba kernel)", "hil/plant/model.py", "advance"),
    ("plant: sensors (numba kernels)", "hil/plant/model.py", "sense"),
    ("sim: STEP record packing and checks", "hil/sim_process.py", "encode_step"),
    ("sim: OUTP record decoding", "hil/sim_process.py", "decode_outp"),
    ("sim: the tick call (firmware, its link I/O)", "hil/sim_process.py", "step"),
    ("sim: link service while the host waits (firmware)", "hil/sim_process.py", "service"),
    ("trace: per-tick truth and outputs", "hil/virtual_rig.py", "_apply"),
    ("trace: the compiled ticks' entries", "hil/virtual_rig.py", "_record_compiled"),
    ("compiled ticks: plant, STEP/OUTP records, the firmware's call", "hil/virtual_rig.py", "_run_compiled"),
    ("link in: transport (read syscalls, frame split)", "host_tools/link/transport.py", "recv_frame"),
    ("link in: frame checks (COBS, CRC, header, MAC)", "host_tools/link/codec.py", "decode"),
    ("link in: message parse and checks", "host_tools/link/codec.py", "message"),
    ("link in: filing (session inbox)", "host_tools/session.py", "_dispatch"),
    ("link out: batch encode, MAC, write", "host_tools/session.py", "send_batch"),
    ("session: pump loop", "host_tools/session.py", "_pump"),
    ("session: waits (predicates, clocks)", "host_tools/session.py", "_wait"),
    ("virtual rig: tick loop", "hil/virtual_rig.py", "run_until"),
    ("session: wait_until_tick", "host_tools/session.py", "wait_until_tick"),
    ("bench loop itself", "hil/__main__.py", "_bench_ticks"),
]


def bench_breakdown(seconds: float, rig_config: str, seed: int) -> str:
    """Samples `python -m hil bench`'s in-process loop (one run of `seconds` controller time after
    a warm-up run) on this process's CPU clock; returns the table."""
    import hil.__main__ as hil_main
    args = argparse.Namespace(rig_config=rig_config, seed=seed, seconds=seconds)
    hil_main._bench_lockstep(args, True)              # numba's kernels loaded, caches warm
    counts = {name: 0 for name, _, _ in BENCH_PARTS}
    by_code: dict[object, str] = {}
    sampling = False

    def part_of(frame: object) -> str | None:
        """The innermost part on the stack; None outside the timed loop (the run's setup)."""
        f = frame
        while f is not None:
            code = f.f_code                           # type: ignore[attr-defined]
            name = by_code.get(code)
            if name is None:
                name = next((n for n, suf, fn in BENCH_PARTS
                             if code.co_name == fn and code.co_filename.endswith(suf)), "")
                by_code[code] = name
            if name:
                return name
            f = f.f_back                              # type: ignore[attr-defined]
        return None

    def on_sample(_sig: int, frame: object) -> None:
        name = part_of(frame) if sampling else None
        if name is not None:
            counts[name] += 1

    old = signal.signal(signal.SIGPROF, on_sample)
    signal.setitimer(signal.ITIMER_PROF, 0.001, 0.001)
    sampling = True
    try:
        factor, host_us, _ = hil_main._bench_lockstep(args, True)
    finally:
        sampling = False
        signal.setitimer(signal.ITIMER_PROF, 0.0, 0.0)
        signal.signal(signal.SIGPROF, old)
    n = sum(counts.values())
    lines = [f"bench loop, in process: {host_us:.0f} us of CPU a tick (all of this process's CPU over the"
             f" loop / ticks), {factor:.1f}x real time at this load; {n} samples", "",
             "| part | CPU us a tick | share |", "|---|---|---|"]
    for name, k in counts.items():
        lines.append(f"| {name} | {host_us * k / max(n, 1):.1f} | {100 * k / max(n, 1):.0f} % |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="a scenario, or bench (the loop `python -m hil bench` times)")
    ap.add_argument("--seconds", type=float, default=300.0,
                    help="bench: controller seconds of the sampled run (~8 samples a second of it at ~120 us a tick)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rig-config", default=str(TOP / "host_tools" / "rigs" / "full_scale.toml"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=str(TOP / "build" / "profile_lockstep.prof"))
    ap.add_argument("--table-only", action="store_true", help="print the table of an earlier run's --out")
    args = ap.parse_args(argv)
    if args.scenario == "bench":
        print(bench_breakdown(args.seconds, args.rig_config, args.seed))
        return 0
    side = Path(args.out).with_suffix(".json")
    if args.table_only:
        cpu = json.loads(side.read_text())
        print(breakdown(pstats.Stats(args.out), cpu["harness_s"] + cpu["sim_s"], cpu["sim_s"]))
        return 0
    from hil.scenarios import Options, scenario
    opts = Options(address="sim", rig_config=Path(args.rig_config), seed=args.seed, quick=args.quick,
                   out_dir=Path(args.out).parent)
    prof = cProfile.Profile(time.process_time)
    cpu0 = time.process_time()
    rep = prof.runcall(scenario(args.scenario), opts)
    harness_s = time.process_time() - cpu0
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    sim_s = kids.ru_utime + kids.ru_stime        # the sim program, if it ran as one (waited at close)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    prof.dump_stats(args.out)
    side.write_text(json.dumps({"harness_s": harness_s, "sim_s": sim_s}) + "\n")
    print(f"{args.scenario}{' --quick' if args.quick else ''} {Path(args.rig_config).name} seed {args.seed}:"
          f" {'passed' if rep.passed else 'FAILED'}; profile {args.out}")
    print(breakdown(pstats.Stats(args.out), harness_s + sim_s, sim_s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
