"""Runs every benchmark, prints one `name value unit` line per figure and
writes build/bench.json ({"name": value}).

Each producer below is a command that prints such lines on stdout (anything
else it prints is passed through to stderr). Add a producer here, nowhere else.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
PY = sys.executable

PRODUCERS: list[list[str]] = [
    ["bash", "tools/bench_firmware.sh"],
    [PY, "-m", "hil.link_bench"],
    [PY, "-m", "host_tools", "bench", "all", "--lines"],
    [PY, "-m", "hil", "bench"],
    [PY, "-m", "hil", "bench", "--campaign"],
    [PY, "-m", "hil.sim_process", "bench"],
]

FIGURE = re.compile(r"^([a-z][a-z0-9_]*\.[a-z0-9_.]+) (-?[0-9.]+(?:e[-+]?[0-9]+)?) (\S+)$")


def main() -> int:
    figures: dict[str, float] = {}
    failed: list[str] = []
    for cmd in PRODUCERS:
        print(f"# bench: {' '.join(cmd[1:] if cmd[0] == PY else cmd)}", file=sys.stderr, flush=True)
        proc = subprocess.run(cmd, cwd=TOP, capture_output=True, text=True)
        for line in proc.stdout.splitlines():
            m = FIGURE.match(line.strip())
            if m:
                figures[m.group(1)] = float(m.group(2))
                print(line.strip(), flush=True)
            else:
                print(line, file=sys.stderr)
        if proc.returncode != 0:
            sys.stderr.write(proc.stderr[-4000:])
            failed.append(" ".join(cmd))
    out = TOP / "build" / "bench.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(figures, indent=2, sort_keys=True) + "\n")
    print(f"# bench: {len(figures)} figures written to {out.relative_to(TOP)}", file=sys.stderr)
    if failed:
        print("# bench: FAILED producers: " + "; ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
