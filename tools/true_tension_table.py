"""The true-tension table of docs/planner.md ("True tensions") from campaign output.

    python tools/true_tension_table.py DIR... [--into FILE.md --name NAME]

DIR is a `python -m hil campaign --out DIR` directory; every reach_goal and follow_trajectory
run in DIR/runs/*/row.json gives one row per rig, seed and scenario, from its moves' true-tension
metrics (hil.scenarios._common.true_tension_metrics): the worst and the median move's share of
ticks with every wire in [0.5 min_n, 1.1 max_n], the largest true tension (N and x max_n), the
worst and the median move's share of ticks with a wire below 50 N, of the wire-ticks below the
band the share on wires being paid out and of those above it the share on locked wires (median
move), and how many moves meet issue 13's goal (in band >= 0.98, max <= 1.25 max_n). Printed, or
written into FILE.md between its `<!-- true-tension:NAME -->` and `<!-- /true-tension:NAME -->`
lines.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

TOP = Path(__file__).resolve().parent.parent
if str(TOP) not in sys.path:
    sys.path.insert(0, str(TOP))

SCENARIOS = ("reach_goal", "follow_trajectory")
GOAL_IN_BAND = 0.98        # issue 13 item 2
GOAL_MAX_SHARE = 1.25      # of tension.max_n


def _moves(row: dict[str, Any]) -> list[dict[str, Any]]:
    return [c["metrics"] for c in row["report"]["cases"]
            if c["metrics"].get("true_tension_in_band_fraction") is not None]


def _med(values: list[float | None]) -> float | None:
    got = [v for v in values if v is not None]
    return statistics.median(got) if got else None


def _f(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def load_rows(dirs: list[Path]) -> list[dict[str, Any]]:
    rows = []
    for d in dirs:
        for f in sorted((d / "runs").glob("*/row.json")):
            row = json.loads(f.read_text())
            if row["scenario"] in SCENARIOS and _moves(row):
                rows.append(row)
    return sorted(rows, key=lambda r: (r["rig"], r["seed"], SCENARIOS.index(r["scenario"])))


def table(rows: list[dict[str, Any]]) -> str:
    from host_tools.config import load_rig_config
    lines = ["| rig | seed | scenario | moves | in band, worst / median move | max, N (x max_n) |"
             " some wire < 50 N, worst / median move | below the band: paying out | above it: locked |"
             " moves meeting the goal |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        moves = _moves(r)
        max_n = load_rig_config(Path(r["rig_file"])).tension.max_n
        band = [m["true_tension_in_band_fraction"] for m in moves]
        top = max(m["true_tension_max_n"] for m in moves)
        slack = [m["true_slack_fraction"] for m in moves]
        met = sum(m["true_tension_in_band_fraction"] >= GOAL_IN_BAND
                  and m["true_tension_max_n"] <= GOAL_MAX_SHARE * max_n for m in moves)
        lines.append(f"| {r['rig']} | {r['seed']} | {r['scenario']} | {len(moves)} |"
                     f" {min(band):.2f} / {_med(band):.2f} | {top:.0f} ({top / max_n:.2f}) |"
                     f" {max(slack):.2f} / {_f(_med(slack))} |"
                     f" {_f(_med([m.get('true_low_while_paying_out_share') for m in moves]))} |"
                     f" {_f(_med([m.get('true_high_while_locked_share') for m in moves]))} |"
                     f" {met} of {len(moves)} |")
    return "\n".join(lines)


def write_into(path: Path, name: str, text: str) -> int:
    """Replaces what lies between the marker lines of `name` in `path` by text; 2 if not found."""
    begin, end = f"<!-- true-tension:{name} -->", f"<!-- /true-tension:{name} -->"
    doc = path.read_text() if path.is_file() else ""
    if doc.count(begin) != 1 or doc.count(end) != 1 or doc.index(begin) > doc.index(end):
        print(f"true_tension_table: {path}: needs one '{begin}' line followed by one '{end}' line",
              file=sys.stderr)
        return 2
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{begin}\n{text}\n{end}{tail}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path, help="campaign --out directories")
    ap.add_argument("--into", type=Path, help="write the table into this file, between the lines"
                    " <!-- true-tension:NAME --> and <!-- /true-tension:NAME -->")
    ap.add_argument("--name", default="campaign", help="NAME of those marker lines (default: campaign)")
    args = ap.parse_args(argv)
    for d in args.dirs:
        if not (d / "runs").is_dir():
            print(f"true_tension_table: {d}: not a campaign --out directory (no runs/)", file=sys.stderr)
            return 2
    rows = load_rows(args.dirs)
    if not rows:
        print(f"true_tension_table: no reach_goal or follow_trajectory run with true tensions in"
              f" {', '.join(map(str, args.dirs))}", file=sys.stderr)
        return 2
    text = table(rows)
    if args.into is None:
        print(text)
        return 0
    return write_into(args.into, args.name, text)


if __name__ == "__main__":
    sys.exit(main())
