"""Campaigns: every scenario x rig x seed on the lock-step virtual rig, in parallel worker processes.

    python -m hil campaign --scenarios reach_goal,follow_trajectory --rig-configs F... [--generate K]
                           [--generate-seed N] --seeds 1-10 [--jobs N] [--shard I/N] [--quick] --out DIR
    python -m hil campaign-table DIR [--docs FILE.md ...]

Each run is one `hil.scenarios` report on `sim` (lock-step: the same rig file and seed give the
same report on any machine). Runs go to a process pool (concurrent.futures, `--jobs` workers,
default one per core); each writes DIR/runs/ID/row.json (its report, wall time and the worst of
every metric) and its PNG. From the rows: DIR/summary.json (one row per run), DIR/summary.md
(the tables) and DIR/summary.png (pass share per rig, scenario and seed, at a glance).

Several machines: give each the same arguments and its own `--shard I/N` (runs I, I+N, ...);
copy their DIR/runs/ into one DIR and `python -m hil campaign-table DIR` writes the summary
of all of them. `--docs FILE` also rewrites the tables between `<!-- campaign-table ... -->`
and `<!-- /campaign-table -->` in FILE from DIR (docs/planner.md, docs/virtual-rig.md).
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import re
import statistics
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

TOP = Path(__file__).resolve().parent.parent
ROW_FILE = "row.json"
# Fields of a row that depend on the machine or the tree, not on the rig file and seed.
WALL_CLOCK_FIELDS = ("wall_s", "cpu_s", "commit")
# Metrics whose worst value is the smallest (everything else: the largest).
WORST_IS_MIN = ("in_band",)
# Columns of a scenario's table (worst over its cases); the true-tension metrics
# (hil.scenarios._common.TRUE_TENSION_METRICS) are added wherever a scenario reports them.
# Scenarios not listed show every numeric metric.
HEADLINE = {
    "reach_goal": ("median_error_m", "position_error_m", "rotation_error_deg", "seconds", "s_per_m_moved"),
    "follow_trajectory": ("max_cross_track_m", "rms_cross_track_m", "final_error_m", "seconds"),
    "pose_estimation": ("position_error_m", "rotation_error_deg", "mean_error_m", "max_error_m"),
    "wire_break": ("detection_ticks", "max_motion_after_fault_m", "seen_ticks_after_break",
                   "motion_before_detection_m", "max_motion_until_safe_hold_m"),
}


class CampaignError(ValueError):
    """A bad campaign argument: one line naming it."""


@dataclass(frozen=True)
class RunSpec:
    rig: str            # the rig file's name = ...
    rig_file: str
    seed: int
    scenario: str
    quick: bool

    @property
    def run_id(self) -> str:
        return f"{Path(self.rig_file).stem}-s{self.seed}-{self.scenario}"


# ---- arguments --------------------------------------------------------------------------------
def parse_seeds(text: str) -> list[int]:
    """'1-10', '3', '1,4,7-9' -> sorted unique seeds."""
    seeds: set[int] = set()
    for part in text.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise CampaignError(f"--seeds: {part!r} is not N or N-M (e.g. 1-10 or 1,3,5)")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise CampaignError(f"--seeds: range {part!r} runs backwards")
        seeds.update(range(lo, hi + 1))
    return sorted(seeds)


def parse_shard(text: str | None) -> tuple[int, int]:
    if text is None:
        return 1, 1
    m = re.fullmatch(r"(\d+)/(\d+)", text)
    if not m or not 1 <= int(m.group(1)) <= int(m.group(2)):
        raise CampaignError(f"--shard: {text!r} is not I/N with 1 <= I <= N")
    return int(m.group(1)), int(m.group(2))


def check_rig(path: Path) -> str:
    """The rig's name; CampaignError naming the file and what is wrong with it."""
    from host_tools.config import RigConfigError, load_rig_config
    from hil.plant import PlantConfigError, load_plant_params
    if not path.is_file():
        raise CampaignError(f"--rig-configs: {path}: no such file")
    try:
        cfg = load_rig_config(path)
        load_plant_params(path)
    except (RigConfigError, PlantConfigError) as exc:
        raise CampaignError(f"--rig-configs: {exc}") from None
    return cfg.name


def plan(scenarios: list[str], rig_files: list[Path], seeds: list[int], quick: bool) -> list[RunSpec]:
    """Every combination, in a fixed order (rig, seed, scenario)."""
    from hil.scenarios import NAMES
    bad = [s for s in scenarios if s not in NAMES]
    if bad or not scenarios:
        raise CampaignError(f"--scenarios: unknown {', '.join(bad) or '(none given)'}; one of: {', '.join(NAMES)}")
    rigs = [(check_rig(p), p) for p in rig_files]
    stems = [p.stem for _, p in rigs]
    if len(set(stems)) != len(stems):
        raise CampaignError(f"--rig-configs: two files share a name ({', '.join(stems)}): runs are named after it")
    return [RunSpec(name, str(p), seed, sc, quick) for name, p in rigs for seed in seeds for sc in scenarios]


# ---- one run (in a worker process) ------------------------------------------------------------
def _worst(cases: list[dict[str, Any]]) -> dict[str, float]:
    """The worst value of every numeric metric over the cases (booleans and text left out)."""
    values: dict[str, list[float]] = {}
    for c in cases:
        for k, v in c["metrics"].items():
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                values.setdefault(k, []).append(float(v))
    return {k: (min(v) if any(w in k for w in WORST_IS_MIN) else max(v)) for k, v in values.items()}


def tree_commit() -> str:
    """The commit the code under test is at (`-dirty` with uncommitted changes), for the tables'
    notes; "unknown" outside a git checkout."""
    import subprocess
    try:
        head = subprocess.run(["git", "rev-parse", "--short=10", "HEAD"], cwd=TOP, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=TOP,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("-dirty" if dirty else "")


def pace_s_per_m(report: dict[str, Any]) -> float | None:
    """Seconds per metre of the moves that arrived (each to the controller's arrival plus its
    settle, over its distance): how close to the winches' speed a run's moves are."""
    moves = [c["metrics"] for c in report.get("cases", []) if c["metrics"].get("arrived")
             and isinstance(c["metrics"].get("distance_m"), (int, float))]
    metres = sum(m["distance_m"] for m in moves)
    return sum(m["seconds"] for m in moves) / metres if metres > 0 else None


def run_one(spec: RunSpec, out_dir: Path, write: bool = True) -> dict[str, Any]:
    """Runs one scenario on the lock-step virtual rig; returns its row (and writes it)."""
    from hil.scenarios import Options, scenario
    run_dir = out_dir / "runs" / spec.run_id
    opts = Options(address="sim", rig_config=Path(spec.rig_file), seed=spec.seed, quick=spec.quick,
                   out_dir=run_dir)
    t0 = time.monotonic()
    try:
        rep = scenario(spec.scenario)(opts).as_dict()
        error = None
    except Exception as exc:                     # a run that breaks is a failed row, not a lost campaign
        rep = {"scenario": spec.scenario, "passed": False, "cases": []}
        error = f"{type(exc).__name__}: {exc}"
    cases = rep["cases"]
    row: dict[str, Any] = {**asdict(spec), "run": spec.run_id, "passed": bool(rep["passed"]),
                           "cases_passed": sum(bool(c["passed"]) for c in cases), "cases": len(cases),
                           "error": error, "worst": _worst(cases), "report": rep,
                           "wall_s": round(time.monotonic() - t0, 2), "commit": tree_commit()}
    pace = pace_s_per_m(rep)
    if pace is not None:
        row["worst"]["s_per_m_moved"] = pace      # a run-level figure, shown beside the worst ones
    run_dir.mkdir(parents=True, exist_ok=True)
    if write:
        (run_dir / ROW_FILE).write_text(json.dumps(row, indent=1) + "\n")
    return row


# Scenarios that drive the same move sequence with the same closed loop: a group of them on one rig
# and seed runs in one worker with one drive (hil.scenarios.reach_goal.shared_drive), at the cost
# of one run; lock-step determinism makes each report what a run of its own gives.
SHARE_DRIVE = ("reach_goal", "follow_trajectory")


def groups(specs: list[RunSpec]) -> list[list[RunSpec]]:
    """The specs in their order, those of SHARE_DRIVE on the same rig file, seed and size together."""
    out: list[list[RunSpec]] = []
    by_key: dict[tuple[str, int, bool], list[RunSpec]] = {}
    for s in specs:
        if s.scenario in SHARE_DRIVE:
            key = (s.rig_file, s.seed, s.quick)
            if key in by_key:
                by_key[key].append(s)
                continue
            by_key[key] = [s]
            out.append(by_key[key])
        else:
            out.append([s])
    return out


def run_group(specs: list[RunSpec], out_dir: Path) -> list[dict[str, Any]]:
    """Runs a group (one drive for all of it); each row's wall time is the group's share."""
    from hil.scenarios.reach_goal import shared_drive
    t0, cpu0 = time.monotonic(), time.process_time()
    with shared_drive():
        rows = [run_one(s, out_dir, write=False) for s in specs]
    share = round((time.monotonic() - t0) / len(rows), 2)
    # CPU seconds of this worker (the firmware runs in it in lock-step): what a run costs a
    # machine whatever else runs there, where wall time depends on the load.
    cpu = round((time.process_time() - cpu0) / len(rows), 2)
    for spec, row in zip(specs, rows):
        row["wall_s"], row["cpu_s"] = share, cpu
        row["drive_shared_with"] = [s.run_id for s in specs if s is not spec]
        (out_dir / "runs" / spec.run_id / ROW_FILE).write_text(json.dumps(row, indent=1) + "\n")
    return rows


def reproducible(row: dict[str, Any]) -> dict[str, Any]:
    """A row without its wall-clock fields: equal for the same rig file and seed on any machine."""
    return {k: v for k, v in row.items() if k not in WALL_CLOCK_FIELDS}


# ---- the pool -------------------------------------------------------------------------------
def select_shard(specs: list[RunSpec], shard: tuple[int, int]) -> list[RunSpec]:
    """Shard I of N: groups I, I + N, I + 2N, ... (1-based) of the fixed order (`groups`: the
    runs that share a drive stay in one shard)."""
    return [s for i, g in enumerate(groups(specs)) if i % shard[1] == shard[0] - 1 for s in g]


def run_campaign(specs: list[RunSpec], out_dir: Path, jobs: int,
                 shard: tuple[int, int] = (1, 1)) -> list[dict[str, Any]]:
    """Runs this shard's specs in `jobs` worker processes, printing progress; returns their rows."""
    log = sys.stderr
    mine = select_shard(specs, shard)
    rows: list[dict[str, Any]] = []
    failed: list[str] = []
    t0 = time.monotonic()
    print(f"campaign: {len(mine)} runs ({len(specs)} in all, shard {shard[0]}/{shard[1]}), {jobs} workers,"
          f" out {out_dir}", file=log, flush=True)
    # spawn: workers start clean (no inherited threads or sockets of this process).
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        pending = {pool.submit(run_group, g, out_dir): g for g in groups(mine)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                for spec, row in zip(pending.pop(fut), fut.result()):
                    rows.append(row)
                    if not row["passed"]:
                        failed.append(spec.run_id)
                    status = "passed" if row["passed"] else f"FAILED{' (' + row['error'] + ')' if row['error'] else ''}"
                    print(f"campaign: {len(rows)}/{len(mine)} done, {len(failed)} failed so far;"
                          f" {spec.run_id} {status} {row['cases_passed']}/{row['cases']} cases in {row['wall_s']:.0f} s"
                          f" ({time.monotonic() - t0:.0f} s elapsed)", file=log, flush=True)
    return rows


# ---- summary: json, markdown, png -------------------------------------------------------------
def load_rows(out_dir: Path) -> list[dict[str, Any]]:
    rows = [json.loads(p.read_text()) for p in sorted((out_dir / "runs").glob(f"*/{ROW_FILE}"))]
    return sorted(rows, key=lambda r: (r["rig"], r["seed"], r["scenario"]))


def _columns(scenario: str, rows: list[dict[str, Any]]) -> list[str]:
    seen: list[str] = []
    for r in rows:
        seen += [k for k in r["worst"] if k not in seen]
    from hil.scenarios._common import TRUE_TENSION_METRICS
    head = HEADLINE.get(scenario)
    cols = [k for k in head if k in seen] if head is not None else list(seen)
    return cols + [k for k in seen if k in TRUE_TENSION_METRICS and k not in cols]


def _label(metric: str) -> str:
    return f"{metric[:-2]}, mm" if metric.endswith("_m") else metric


def _cell(metric: str, value: float | None) -> str:
    if value is None:
        return "-"
    if metric.endswith("_m"):
        return f"{1000 * value:.1f}"
    return f"{value:.3g}" if abs(value) < 1e4 else f"{value:.0f}"


def _scenario_names(rows: list[dict[str, Any]], scenarios: list[str] | None) -> list[str]:
    return sorted({r["scenario"] for r in rows}, key=lambda s: (scenarios or []).index(s) if scenarios else s)


def markdown_by_rig(rows: list[dict[str, Any]], scenarios: list[str] | None = None) -> str:
    """One table per scenario with a line per rig: runs and cases passed over its seeds, the
    seeds that failed, and the worst of each metric over all of them (a campaign of many seeds)."""
    rows = [r for r in rows if scenarios is None or r["scenario"] in scenarios]
    tables = []
    for sc in _scenario_names(rows, scenarios):
        sel = [r for r in rows if r["scenario"] == sc]
        cols = _columns(sc, sel)
        lines = [f"`{sc}` (per rig, worst over its seeds' cases{'; quick' if sel[0]['quick'] else ''}):", "",
                 "| rig | seeds | runs passed | failed seeds | cases passed | " + " | ".join(_label(c) for c in cols) + " |",
                 "|---|---|---|---|---|" + "---|" * len(cols)]
        for rig in sorted({r["rig"] for r in sel}):
            mine = [r for r in sel if r["rig"] == rig]
            seeds = sorted(r["seed"] for r in mine)
            span = (f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1))
                    else ",".join(map(str, seeds)))
            failed = ", ".join(str(r["seed"]) for r in mine if not r["passed"]) or "-"
            worst = _worst([{"metrics": r["worst"]} for r in mine])
            lines.append(f"| {rig} | {span} | {sum(r['passed'] for r in mine)} / {len(mine)} | {failed} |"
                         f" {sum(r['cases_passed'] for r in mine)} / {sum(r['cases'] for r in mine)} | "
                         + " | ".join(_cell(c, worst.get(c)) for c in cols) + " |")
        tables.append("\n".join(lines))
    return "\n\n".join(tables) + "\n"


def markdown(rows: list[dict[str, Any]], scenarios: list[str] | None = None) -> str:
    """The roll-up table, then one table per scenario (worst of each metric over the run's cases)."""
    rows = [r for r in rows if scenarios is None or r["scenario"] in scenarios]
    names = _scenario_names(rows, scenarios)
    out = ["| scenario | rig | runs passed | cases passed | wall s / run |", "|---|---|---|---|---|"]
    for sc in names:
        for rig in sorted({r["rig"] for r in rows if r["scenario"] == sc}):
            sel = [r for r in rows if r["scenario"] == sc and r["rig"] == rig]
            out.append(f"| {sc} | {rig} | {sum(r['passed'] for r in sel)} / {len(sel)} |"
                       f" {sum(r['cases_passed'] for r in sel)} / {sum(r['cases'] for r in sel)} |"
                       f" {statistics.median(r['wall_s'] for r in sel):.0f} |")
    for sc in names:
        sel = [r for r in rows if r["scenario"] == sc]
        cols = _columns(sc, sel)
        out += ["", f"`{sc}` (worst over each run's cases{'; quick' if sel[0]['quick'] else ''}):", "",
                "| rig | seed | passed | cases | " + " | ".join(_label(c) for c in cols) + " |",
                "|---|---|---|---|" + "---|" * len(cols)]
        for r in sel:
            failed = [c["name"].split(":")[0] for c in r["report"]["cases"] if not c["passed"]]
            verdict = "yes" if r["passed"] else ("**no**" + (f": {', '.join(failed)}" if failed else
                                                             f": {r['error'] or 'no cases'}"))
            out.append(f"| {r['rig']} | {r['seed']} | {verdict} | {r['cases_passed']} / {r['cases']} | "
                       + " | ".join(_cell(c, r["worst"].get(c)) for c in cols) + " |")
    return "\n".join(out) + "\n"


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """Share of cases passed per rig (rows) and scenario x seed (columns), green = all."""
    from hil.scenarios._common import figure
    import numpy as np
    rigs = sorted({r["rig"] for r in rows})
    cols = sorted({(r["scenario"], r["seed"]) for r in rows})
    grid = np.full((len(rigs), len(cols)), np.nan)
    text: dict[tuple[int, int], str] = {}
    for r in rows:
        i, j = rigs.index(r["rig"]), cols.index((r["scenario"], r["seed"]))
        grid[i, j] = r["cases_passed"] / r["cases"] if r["cases"] else 0.0
        text[(i, j)] = f"{r['cases_passed']}/{r['cases']}"
    plt, fig, ax = figure(1, 1, (max(6.0, 0.55 * len(cols) + 3), max(2.5, 0.5 * len(rigs) + 1.8)))
    a = ax[0, 0]
    a.imshow(grid, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    for (i, j), t in text.items():
        a.text(j, i, t, ha="center", va="center", fontsize=9)
    a.set_yticks(range(len(rigs)), rigs)
    a.set_xticks(range(len(cols)), [f"{s}\nseed {n}" for s, n in cols], rotation=90, fontsize=7)
    passed = sum(r["passed"] for r in rows)
    a.set_title(f"campaign: {passed} of {len(rows)} runs passed (cell: cases passed)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_summary(out_dir: Path, command: list[str] | None = None) -> list[dict[str, Any]]:
    """summary.json, summary.md and summary.png from every row in out_dir/runs."""
    rows = load_rows(out_dir)
    prior = out_dir / "summary.json"
    if command is None and prior.is_file():
        command = json.loads(prior.read_text()).get("command")
    walls = [r["wall_s"] for r in rows]
    cpus = [r["cpu_s"] for r in rows if "cpu_s" in r]
    meta = {"command": command, "runs": len(rows), "passed": sum(r["passed"] for r in rows),
            "wall_s_per_run": round(statistics.mean(walls), 1) if walls else None,
            "cpu_s_per_run": round(statistics.mean(cpus), 1) if cpus else None}
    (out_dir / "summary.json").write_text(json.dumps({**meta, "rows": rows}, indent=1) + "\n")
    (out_dir / "summary.md").write_text(f"# Campaign: {meta['passed']} of {len(rows)} runs passed\n\n"
                                        + (f"`{' '.join(command)}`\n\n" if command else "") + markdown(rows))
    if rows:
        plot(rows, out_dir / "summary.png")
    return rows


BLOCK = re.compile(r"(<!-- campaign-table(?P<args>[^>]*)-->\n)(?P<body>.*?)(<!-- /campaign-table -->)", re.S)


def rewrite_docs(doc: Path, out_dir: Path) -> int:
    """Replaces each campaign-table block's body in doc with tables from out_dir; returns how many.
    A block names its scenarios and may narrow the rows to seeds and rig names:
    <!-- campaign-table scenarios=reach_goal,follow_trajectory seeds=1 rigs=full-scale,mockup -->.
    `dir=build/NAME` ties a block to that campaign output: a DIR some block of the doc is tied
    to rewrites those blocks only, any other DIR the untied ones. `by=rig` gives a line per rig
    instead of per run (many seeds).
    A block that selects no row is refused (and the file left as it was)."""
    rows = load_rows(out_dir)
    meta = json.loads((out_dir / "summary.json").read_text()) if (out_dir / "summary.json").is_file() else {}
    cmd = " ".join(meta.get("command") or ["python -m hil campaign", "..."])

    here = out_dir.resolve()
    seen = 0
    text = doc.read_text()

    def block_dir(m: re.Match[str]) -> Path | None:
        d = dict(kv.split("=", 1) for kv in m.group("args").split()).get("dir")
        return None if d is None else (TOP / d).resolve()

    tied = any(block_dir(m) == here for m in BLOCK.finditer(text))

    def body(m: re.Match[str]) -> str:
        nonlocal seen
        args = dict(kv.split("=", 1) for kv in m.group("args").split())
        if block_dir(m) != (here if tied else None):
            return m.group(0)                       # another campaign's block
        seen += 1
        scenarios = args["scenarios"].split(",") if "scenarios" in args else None
        seeds = parse_seeds(args["seeds"]) if "seeds" in args else None
        rigs = args["rigs"].split(",") if "rigs" in args else None
        sel = [r for r in rows if (scenarios is None or r["scenario"] in scenarios)
               and (seeds is None or r["seed"] in seeds) and (rigs is None or r["rig"] in rigs)]
        if not sel:
            raise CampaignError(f"--docs: {doc}: block{m.group('args').rstrip()} selects no row of {out_dir}")
        table = (markdown_by_rig if args.get("by") == "rig" else markdown)(sel, scenarios)
        commits = sorted({str(r.get("commit", "unknown")) for r in sel}) or ["unknown"]
        # The Makefile's campaign behind these rows: the quick one (--quick scenarios) or the full one.
        # A block tied to a campaign: that campaign's target; else the quick one or the full one.
        refresh = ("make docs-tables-" + Path(args["dir"]).name.removeprefix("campaign-") if "dir" in args
                   else "make docs-tables-quick" if any(r.get("quick") for r in sel) else "make docs-tables")
        note = (f"Measured at commit {', '.join(commits)}. Generated by `python -m hil campaign-table"
                f" {out_dir.relative_to(TOP) if out_dir.is_relative_to(TOP) else out_dir}"
                f" --docs {doc.relative_to(TOP) if doc.is_relative_to(TOP) else doc}` from `{cmd}`"
                f" ({meta.get('wall_s_per_run')} s of wall time per run); `{refresh}` refreshes"
                " every such table; do not edit by hand.\n\n")
        return m.group(1) + note + table + m.group(4)

    new = BLOCK.sub(body, text)
    if seen == 0:
        raise CampaignError(f"--docs: {doc}: no <!-- campaign-table --> block for {out_dir}")
    doc.write_text(new)
    return seen


# ---- command line -----------------------------------------------------------------------------
def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--scenarios", required=True, help="comma-separated scenario names")
    ap.add_argument("--rig-configs", nargs="*", default=[], metavar="FILE", help="rig TOML files")
    ap.add_argument("--generate", type=int, default=0, metavar="K", help="also K random rigs (hil.rig_generator)")
    ap.add_argument("--generate-seed", type=int, default=1, help="seed of the random rigs")
    ap.add_argument("--seeds", default="1", help="plant seeds: 1-10, 1,3,5 ...")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    ap.add_argument("--shard", help="I/N: run only every N-th run from the I-th (several machines)")
    ap.add_argument("--quick", action="store_true", help="the scenarios' short versions")
    ap.add_argument("--out", required=True, help="output directory")


def main_campaign(args: argparse.Namespace, argv: list[str]) -> int:
    from hil.rig_generator import RigGeneratorError, generate
    out = Path(args.out)
    try:
        if args.jobs < 1:
            raise CampaignError(f"--jobs must be >= 1, got {args.jobs}")
        if args.generate < 0:
            raise CampaignError(f"--generate must be >= 0, got {args.generate}")
        seeds = parse_seeds(args.seeds)
        shard = parse_shard(args.shard)
        rig_files = [Path(p) for p in args.rig_configs]
        for p in rig_files:
            check_rig(p)
        if not rig_files and not args.generate:
            raise CampaignError("give --rig-configs FILE... and/or --generate K")
        scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
        plan(scenarios, rig_files, seeds, args.quick)             # every argument checked before any file
        rig_files += generate(args.generate, args.generate_seed, out / "rigs")
        specs = plan(scenarios, rig_files, seeds, args.quick)
    except (CampaignError, RigGeneratorError) as exc:
        print(f"hil campaign: {exc}", file=sys.stderr)
        return 2
    rows = run_campaign(specs, out, args.jobs, shard)
    all_rows = write_summary(out, ["python -m hil", *argv])
    failed = [r["run"] for r in rows if not r["passed"]]
    print(f"campaign: {len(rows) - len(failed)} of {len(rows)} runs passed"
          f"{' (failed: ' + ', '.join(failed) + ')' if failed else ''};"
          f" {out / 'summary.md'} ({len(all_rows)} rows), {out / 'summary.png'}")
    return 0 if not failed else 1


def main_table(args: argparse.Namespace) -> int:
    out = Path(args.dir)
    if not (out / "runs").is_dir():
        print(f"hil campaign-table: {out}: no runs/ directory (not a campaign output)", file=sys.stderr)
        return 2
    rows = write_summary(out)
    print(f"campaign-table: {len(rows)} rows -> {out / 'summary.md'}, {out / 'summary.png'}")
    for doc in args.docs:
        try:
            n = rewrite_docs(Path(doc), out)
        except (CampaignError, OSError) as exc:
            print(f"hil campaign-table: {exc}", file=sys.stderr)
            return 2
        print(f"campaign-table: {doc}: {n} table block(s) rewritten")
    return 0
