"""Where a lock-step scenario run's CPU goes: the round trip's parts, as a markdown table.

    python tools/profile_lockstep.py reach_goal [--quick] [--rig-config F] [--seed N] [--out F.prof]

Runs the scenario on `sim` under cProfile with CPU time as its clock (a loaded machine's
preemption is not counted, so the shares hold at any load), then prints each part's CPU
seconds and share of the run: the plant, the step records and trace, the sim round trip (the
program's socket) or call (the library), the link both ways, the estimator, the planner's
tension distribution and trajectory, the scenario's truth arrays; the sim program's own CPU
(a child process) is added from getrusage. The table of docs/virtual-rig.md "Speed" comes
from this command (run on the tree before and after, at the same time).
"""
from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import resource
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


def breakdown(stats: pstats.Stats, total_s: float, sim_child_s: float) -> str:
    st = stats.stats  # type: ignore[attr-defined]
    lines = ["| part | CPU s | share |", "|---|---|---|"]
    for name, keys, less in PARTS:
        cpu = _cum(st, keys) - _cum(st, less)
        lines.append(f"| {name} | {cpu:.1f} | {100 * cpu / total_s:.0f} % |")
    if sim_child_s > 0:
        lines.append(f"| sim program's own CPU (its process) | {sim_child_s:.1f} | {100 * sim_child_s / total_s:.0f} % |")
    lines.append(f"| whole run (harness + sim) | {total_s:.1f} | 100 % |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rig-config", default=str(TOP / "host_tools" / "rigs" / "full_scale.toml"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=str(TOP / "build" / "profile_lockstep.prof"))
    ap.add_argument("--table-only", action="store_true", help="print the table of an earlier run's --out")
    args = ap.parse_args(argv)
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
