"""The lock-step bench's CPU per tick of two commits, measured in turns at the same load.

    python tools/bench_pair.py REV_A REV_B [--pairs N] [--seconds S]

Each commit is checked out (git archive) into a temporary directory and runs `python -m hil
bench`'s loop (hil.__main__._bench_lockstep, in process) in a worker process of its own; the two
workers take turns, one chunk of S controller seconds each, N times, so each pair of chunks
sees the same load. Prints each commit's median CPU us per tick and lock-step factor, and the
median and quartiles of the per-pair ratio B / A: on a loaded machine single figures move by 2x
from one second to the next, the ratio of neighbours far less. The firmware library is the
one built for this tree, so the two commits must not differ in the firmware's sources.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(TOP))
FIRMWARE = ["src", "lib", "platformio.ini", "tools/platformio"]

# Runs in the checked-out tree: one warm-up run, then a run per line read, its figures printed.
WORKER = """
import argparse, os, sys
sys.path.insert(0, os.getcwd())
import hil.__main__ as m
args = argparse.Namespace(rig_config=str(m.DEFAULT_RIG), seed=1, seconds=float(sys.argv[1]))
m._bench_lockstep(args, True)
print("ready", flush=True)
for _ in sys.stdin:
    factor, cpu_us, _ = m._bench_lockstep(args, True)
    print(cpu_us, factor, flush=True)
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--pairs", type=int, default=30)
    ap.add_argument("--seconds", type=float, default=2.0, help="controller seconds of each chunk")
    args = ap.parse_args(argv)
    revs = [subprocess.run(["git", "rev-parse", "--short", r], cwd=TOP, check=True, capture_output=True,
                           text=True).stdout.strip() for r in (args.rev_a, args.rev_b)]
    if subprocess.run(["git", "diff", "--quiet", revs[0], revs[1], "--", *FIRMWARE], cwd=TOP).returncode != 0:
        print(f"bench_pair: {revs[0]} and {revs[1]} differ in the firmware ({', '.join(FIRMWARE)});"
              " this compares host code on one firmware build", file=sys.stderr)
        return 2
    from hil.sim_process import build_program
    lib_dir = build_program("sim_lib").parent.parent   # built (or rebuilt) for this tree
    env = dict(os.environ, PLATFORMIO_BUILD_DIR=str(lib_dir))
    with tempfile.TemporaryDirectory(prefix="wallbot-bench-pair-") as tmp:
        procs = []
        for rev in revs:
            tree = Path(tmp) / rev
            tree.mkdir()
            archive = subprocess.run(["git", "archive", rev], cwd=TOP, check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
            procs.append(subprocess.Popen([sys.executable, "-c", WORKER, str(args.seconds)], cwd=tree, env=env,
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True))
        for p in procs:
            if p.stdout.readline().strip() != "ready":          # type: ignore[union-attr]
                print("bench_pair: a worker did not start", file=sys.stderr)
                return 1
        runs: list[list[tuple[float, float]]] = [[], []]
        for i in range(args.pairs):
            for k in ((0, 1) if i % 2 == 0 else (1, 0)):          # neither always goes first
                procs[k].stdin.write("go\n")                      # type: ignore[union-attr]
                procs[k].stdin.flush()                            # type: ignore[union-attr]
                cpu, factor = procs[k].stdout.readline().split()  # type: ignore[union-attr]
                runs[k].append((float(cpu), float(factor)))
        for p in procs:
            p.stdin.close()                                       # type: ignore[union-attr]
            p.wait()
    for rev, r in zip(revs, runs):
        print(f"{rev}: {statistics.median(c for c, _ in r):.0f} us of CPU a tick,"
              f" {statistics.median(f for _, f in r):.1f}x real time (medians of {len(r)} runs)")
    ratios = sorted(b[0] / a[0] for a, b in zip(*runs))
    n = len(ratios)
    print(f"{revs[1]} / {revs[0]} CPU a tick: {statistics.median(ratios):.2f}"
          f" (quartiles {ratios[n // 4]:.2f}-{ratios[(3 * n) // 4]:.2f}, {n} pairs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
