"""The closed-loop figures of docs/planner.md: reach_goal and follow_trajectory per rig and seed.

    python tools/control_figures.py run --rig-configs F... --seeds 1-3 --out DIR [--quick]
    python tools/control_figures.py table DIR... [--into FILE.md --name NAME]

`run` drives the reach_goal move sequence once per rig and seed and reports it as both
scenarios (they drive the same 12 moves with the same closed loop, and lock-step runs are
deterministic, so one drive gives what `python -m hil run reach_goal` and
`python -m hil run follow_trajectory` give separately, at half the cost); the reports go to
DIR/<scenario>_<rig file stem>_<seed>.json. `table` prints the markdown table from every such
report in the directories given (or writes it into FILE.md between its
`<!-- control-figures:NAME -->` marker lines), one row per rig and seed ("s per m moved": the arrived
reach_goal moves' time, to the controller's arrival plus its 2 s settle, over their distance). Until `python -m hil campaign`
(issue 13 item 4) writes these tables, this is the command behind them.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

TOP = Path(__file__).resolve().parent.parent
SCENARIOS = ("reach_goal", "follow_trajectory")


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def run(rig_configs: list[Path], seeds: list[int], out: Path, quick: bool = False) -> int:
    sys.path.insert(0, str(TOP))
    from hil.scenarios import Options, follow_trajectory, reach_goal

    failed = 0
    for cfg in rig_configs:
        for seed in seeds:
            cache: dict[str, Any] = {}
            real = reach_goal.drive

            def shared(opts: Options, name: str, order: tuple[int, ...]) -> Any:
                if "legs" not in cache:
                    cache["legs"] = real(opts, "reach_goal and follow_trajectory", order)
                return cache["legs"]

            reach_goal.drive = follow_trajectory.drive = shared   # type: ignore[assignment]
            try:
                opts = Options(rig_config=cfg, seed=seed, quick=quick, out_dir=out / f"{cfg.stem}_{seed}")
                for name, mod in (("reach_goal", reach_goal), ("follow_trajectory", follow_trajectory)):
                    rep = mod.run(opts)
                    rep.write(out / f"{name}_{cfg.stem}_{seed}.json")
                    failed += not rep.passed
                    print(f"{name} {cfg.stem} seed {seed}: {'PASSED' if rep.passed else 'FAILED'}", flush=True)
            finally:
                reach_goal.drive = follow_trajectory.drive = real   # type: ignore[assignment]
    return 1 if failed else 0


def _case(rep: dict[str, Any], prefix: str) -> dict[str, Any]:
    return next((c["metrics"] for c in rep["cases"] if c["name"].startswith(prefix)), {})


def _mm(v: Any) -> str:
    return "-" if v is None else f"{1000 * v:.1f}"


def table(dirs: list[Path]) -> str:
    rows: dict[tuple[str, int], dict[str, dict[str, Any]]] = {}
    for d in dirs:
        for f in sorted(d.glob("*.json")):
            for name in SCENARIOS:
                if f.stem.startswith(name + "_"):
                    rig, _, seed = f.stem[len(name) + 1:].rpartition("_")
                    rows.setdefault((rig, int(seed)), {})[name] = json.loads(f.read_text())
    lines = ["| rig, seed | reach_goal moves passed | median / max final error, mm | s per m moved |"
             " follow_trajectory moves passed | worst cross-track, mm | true tension in band, worst move |"
             " true max, N | true slack share, worst move |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (rig, seed), reps in sorted(rows.items()):
        rg, ft = reps.get("reach_goal"), reps.get("follow_trajectory")
        cells = [f"{rig}, {seed}"]
        if rg:
            moves = [c for c in rg["cases"] if c["name"].startswith("move")]
            med = _case(rg, "median")
            arrived = [c["metrics"] for c in moves if c["metrics"].get("arrived")]
            metres = sum(m["distance_m"] for m in arrived)
            pace = f"{sum(m['seconds'] for m in arrived) / metres:.0f}" if metres > 0 else "-"
            cells += [f"{sum(c['passed'] for c in moves)} of {len(moves)}",
                      f"{_mm(med.get('median_error_m'))} / {_mm(med.get('max_error_m'))}", pace]
        else:
            cells += ["-", "-", "-"]
        if ft:
            moves = [c for c in ft["cases"] if c["name"].startswith("move")]
            cells += [f"{sum(c['passed'] for c in moves)} of {len(moves)}",
                      _mm(_case(ft, "worst cross-track").get("max_cross_track_m"))]
        else:
            cells += ["-", "-"]
        worst = _case(rg or ft or {"cases": []}, "median" if rg else "worst cross-track")
        band, top, slack = (worst.get("worst_true_tension_in_band_fraction"),
                            worst.get("worst_true_tension_max_n"), worst.get("worst_true_slack_fraction"))
        cells += ["-" if band is None else f"{band:.2f}", "-" if top is None else f"{top:.0f}",
                  "-" if slack is None else f"{slack:.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="drive reach_goal/follow_trajectory per rig and seed")
    r.add_argument("--rig-configs", nargs="+", type=Path, required=True)
    r.add_argument("--seeds", type=_seeds, default=[1], help="e.g. 1-3 or 1,4")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--quick", action="store_true", help="the scenarios' short versions (a check of this tool)")
    t = sub.add_parser("table", help="markdown table from the reports in DIR...")
    t.add_argument("dirs", nargs="+", type=Path)
    t.add_argument("--into", type=Path, help="write the table into this file, between the lines"
                   " <!-- control-figures:NAME --> and <!-- /control-figures:NAME -->")
    t.add_argument("--name", default="after", help="NAME of those marker lines (default: after)")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        for f in args.rig_configs:
            if not f.is_file():
                print(f"control_figures: --rig-configs: no such file {f}", file=sys.stderr)
                return 2
        return run(args.rig_configs, args.seeds, args.out, args.quick)
    for d in args.dirs:
        if not d.is_dir():
            print(f"control_figures: table: no such directory {d}", file=sys.stderr)
            return 2
    text = table(args.dirs)
    if args.into is None:
        print(text)
        return 0
    return write_into(args.into, args.name, text)


def write_into(path: Path, name: str, text: str) -> int:
    """Replace what lies between the marker lines of `name` in `path` by text; 2 if not found."""
    begin, end = f"<!-- control-figures:{name} -->", f"<!-- /control-figures:{name} -->"
    doc = path.read_text() if path.is_file() else ""
    if doc.count(begin) != 1 or doc.count(end) != 1 or doc.index(begin) > doc.index(end):
        print(f"control_figures: {path}: needs one '{begin}' line followed by one '{end}' line",
              file=sys.stderr)
        return 2
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{begin}\n{text}\n{end}{tail}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
