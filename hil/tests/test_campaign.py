"""Campaigns (hil/campaign.py) and the random rigs they run on (hil/rig_generator.py)."""
from __future__ import annotations

import json
import math
import multiprocessing
import re
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from host_tools.config import load_rig_config
from hil import campaign
from hil.__main__ import main
from hil.plant import load_plant_params
from hil.rig_generator import ANCHOR_MOVE_M, HEIGHT_M, MASS_KG, TEMPLATE, WIDTH_M, draw, generate, holdable

TOP = Path(__file__).resolve().parents[2]
FULL = TOP / "host_tools" / "rigs" / "full_scale.toml"


# ---- the generator ------------------------------------------------------------------------------
def test_draws_stay_in_the_stated_ranges():
    # Invariant: every draw is a 2.5-6 x 2.5-5 m wall, anchors within 0.3 m of the corners and top
    # centre and on the wall, a 40-90 kg frame whose inertia scales with its mass (a draw outside
    # any range fails here).
    rng = np.random.default_rng(5)
    for _ in range(2000):
        d = draw(rng, 59.49, 6.167)
        assert WIDTH_M[0] <= d.width_m <= WIDTH_M[1] and HEIGHT_M[0] <= d.height_m <= HEIGHT_M[1]
        nominal = ((0, d.height_m), (d.width_m / 2, d.height_m), (d.width_m, d.height_m), (d.width_m, 0), (0, 0))
        for (x, y), (nx, ny) in zip(d.anchors_m, nominal):
            assert math.hypot(x - nx, y - ny) <= ANCHOR_MOVE_M + 1e-3
            assert 0.0 <= x <= d.width_m and 0.0 <= y <= d.height_m
        assert MASS_KG[0] <= d.mass_kg <= MASS_KG[1]
        assert d.inertia_kg_m2 / d.mass_kg == pytest.approx(6.167 / 59.49, rel=2e-3)


def test_generated_rigs_load_everywhere_and_repeat_for_a_seed(tmp_path):
    # Invariant: each generated file validates for the planner (load_rig_config) and the plant,
    # its start can be held, its mismatch is the shipped file's; rig k of a seed is the same file
    # whatever K is, and another seed gives other rigs.
    rigs = generate(4, 7, tmp_path / "a")
    template = tomllib.loads(TEMPLATE.read_text())
    for p in rigs:
        cfg = load_rig_config(p)
        params = load_plant_params(p, seed=3)
        assert holdable(p)
        assert tomllib.loads(p.read_text())["plant"]["mismatch"] == template["plant"]["mismatch"]
        assert WIDTH_M[0] <= cfg.wall.width_m <= WIDTH_M[1] and MASS_KG[0] <= cfg.frame.mass_kg <= MASS_KG[1]
        assert params.told.anchors_m.shape == (5, 3)
    assert len({p.read_text() for p in rigs}) == 4
    again = generate(2, 7, tmp_path / "b")
    assert [p.read_text() for p in again] == [p.read_text() for p in rigs[:2]]
    other = generate(1, 8, tmp_path / "c")
    assert other[0].read_text() != rigs[0].read_text()


# ---- pure parts -----------------------------------------------------------------------------------
def test_seed_and_shard_arguments():
    # Invariant: seed lists expand as written and bad ones are refused; the shards of a campaign
    # partition its runs (every run in exactly one shard).
    assert campaign.parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    for bad in ("", "3-1", "a", "1-"):
        with pytest.raises(campaign.CampaignError):
            campaign.parse_seeds(bad)
    specs = campaign.plan(["stuck_sensor", "reach_goal"], [FULL], [1, 2, 3], quick=True)
    assert len(specs) == 6
    parts = [campaign.select_shard(specs, (i, 4)) for i in range(1, 5)]
    assert sorted((s.run_id for p in parts for s in p)) == sorted(s.run_id for s in specs)
    for bad in ("0/2", "3/2", "x"):
        with pytest.raises(campaign.CampaignError):
            campaign.parse_shard(bad)


def test_pace_counts_the_arrived_moves_only():
    # Invariant: s per m moved is the arrived moves' seconds over their distance; a move that did not
    # arrive, or a case without a distance (the median case), does not count; none arrived: None.
    rep = {"cases": [{"metrics": {"arrived": True, "seconds": 90.0, "distance_m": 1.0}},
                     {"metrics": {"arrived": True, "seconds": 30.0, "distance_m": 0.5}},
                     {"metrics": {"arrived": False, "seconds": 500.0, "distance_m": 1.0}},
                     {"metrics": {"median_error_m": 0.01}}]}
    assert campaign.pace_s_per_m(rep) == pytest.approx(80.0)
    assert campaign.pace_s_per_m({"cases": rep["cases"][2:]}) is None


def test_runs_that_share_a_drive_are_grouped_and_sharded_together():
    # Invariant: reach_goal and follow_trajectory of one rig file, seed and size form one group (one
    # drive), every other run is a group of its own, the fixed order is kept, and a shard never
    # splits a group (each run still in exactly one shard).
    other = TOP / "host_tools" / "rigs" / "mockup.toml"
    specs = campaign.plan(["reach_goal", "stuck_sensor", "follow_trajectory"], [FULL, other], [1, 2], quick=True)
    got = campaign.groups(specs)
    assert [[s.run_id for s in g] for g in got][:3] == [
        ["full_scale-s1-reach_goal", "full_scale-s1-follow_trajectory"], ["full_scale-s1-stuck_sensor"],
        ["full_scale-s2-reach_goal", "full_scale-s2-follow_trajectory"]]
    assert len(got) == 8 and sorted(s.run_id for g in got for s in g) == sorted(s.run_id for s in specs)
    parts = [campaign.select_shard(specs, (i, 3)) for i in range(1, 4)]
    assert sorted(s.run_id for p in parts for s in p) == sorted(s.run_id for s in specs)
    for p in parts:
        ids = {s.run_id for s in p}
        assert all((s.run_id in ids) == (g[0].run_id in ids) for g in got for s in g)


def test_worst_metric_and_docs_block(tmp_path):
    # Invariant: a run's worst in-band share is its smallest, every other metric's its largest;
    # a docs block is replaced by the tables of the campaign output (idempotently), and text
    # outside it is kept.
    cases = [{"metrics": {"true_tension_in_band_fraction": 0.99, "position_error_m": 0.01, "arrived": True}},
             {"metrics": {"true_tension_in_band_fraction": 0.95, "position_error_m": 0.03, "note": "x"}}]
    assert campaign._worst(cases) == {"true_tension_in_band_fraction": 0.95, "position_error_m": 0.03}
    out = tmp_path / "c"
    row = {"rig": "r", "rig_file": "r.toml", "seed": 1, "scenario": "reach_goal", "quick": True, "run": "r-s1",
           "passed": False, "cases_passed": 1, "cases": 2, "error": None, "wall_s": 3.0, "commit": "abc1234567",
           "worst": campaign._worst(cases),
           "report": {"cases": [{"name": "move 1: a", "passed": True}, {"name": "move 2: b", "passed": False}]}}
    (out / "runs" / "r-s1").mkdir(parents=True)
    (out / "runs" / "r-s1" / "row.json").write_text(json.dumps(row))
    campaign.write_summary(out, ["python -m hil", "campaign"])
    doc = tmp_path / "doc.md"
    doc.write_text("before\n<!-- campaign-table scenarios=reach_goal -->\nold table\n<!-- /campaign-table -->\nafter\n")
    assert campaign.rewrite_docs(doc, out) == 1
    text = doc.read_text()
    assert "old table" not in text and text.startswith("before\n") and text.endswith("after\n")
    assert "| r | 1 | **no**: move 2 | 1 / 2 | 30.0 | 0.95 |" in text
    assert "Measured at commit abc1234567." in text          # a table says which tree it measured
    assert "`make docs-tables-quick` refreshes" in text     # and which target remakes it (quick rows)
    campaign.rewrite_docs(doc, out)
    assert doc.read_text() == text
    (tmp_path / "plain.md").write_text("no block\n")
    with pytest.raises(campaign.CampaignError):
        campaign.rewrite_docs(tmp_path / "plain.md", out)


def _row(out: Path, rig: str, seed: int, passed: bool, error_m: float, in_band: float) -> None:
    run = f"{rig}-s{seed}"
    row = {"rig": rig, "rig_file": f"{rig}.toml", "seed": seed, "scenario": "reach_goal", "quick": seed == 1,
           "run": run, "passed": passed, "cases_passed": 2 if passed else 1, "cases": 2, "error": None,
           "wall_s": 3.0, "commit": "abc1234567",
           "worst": {"position_error_m": error_m, "true_tension_in_band_fraction": in_band},
           "report": {"cases": [{"name": "move 1: a", "passed": True}, {"name": "move 2: b", "passed": passed}]}}
    (out / "runs" / run).mkdir(parents=True)
    (out / "runs" / run / "row.json").write_text(json.dumps(row))


def test_a_block_tied_to_its_campaign_with_a_line_per_rig(tmp_path):
    # Invariant: a block with dir= is rewritten only from that campaign output, which then leaves
    # the untied blocks and another campaign's as they are (a DIR no block is tied to rewrites the
    # untied ones only; a doc with no block for a DIR is refused); by=rig gives one line per rig
    # with its runs passed, the seeds that failed and the worst of each metric over its seeds; its
    # note names the Makefile target of that campaign (also for quick rows).
    out = tmp_path / "campaign-by-rig"
    for seed, passed, err, band in [(1, True, 0.010, 0.90), (2, False, 0.120, 0.95), (3, True, 0.030, 0.60)]:
        _row(out, "wide", seed, passed, err, band)
    _row(out, "tall", 1, True, 0.005, 0.99)
    campaign.write_summary(out, ["python -m hil", "campaign"])
    other = ("<!-- campaign-table dir=build/campaign-other scenarios=reach_goal -->\nkept\n<!-- /campaign-table -->\n"
             "<!-- campaign-table scenarios=reach_goal -->\nuntied\n<!-- /campaign-table -->\n")
    doc = tmp_path / "doc.md"
    doc.write_text(other + f"<!-- campaign-table dir={out} by=rig scenarios=reach_goal -->\n"
                   "old\n<!-- /campaign-table -->\n")
    assert campaign.rewrite_docs(doc, out) == 1
    text = doc.read_text()
    assert text.startswith(other) and "old" not in text
    assert "| wide | 1-3 | 2 / 3 | 2 | 5 / 6 | 120.0 | 0.6 |" in text
    assert "| tall | 1 | 1 / 1 | - | 2 / 2 | 5.0 | 0.99 |" in text
    assert "`make docs-tables-by-rig` refreshes" in text     # the dir's name after "campaign-"
    untied = tmp_path / "c2"
    _row(untied, "tall", 1, True, 0.005, 0.99)
    campaign.write_summary(untied, ["python -m hil", "campaign"])
    assert campaign.rewrite_docs(doc, untied) == 1             # the untied block only
    again = doc.read_text()
    tied_block = text[text.index(f"<!-- campaign-table dir={out}"):]
    assert "untied" not in again and "kept" in again and again.endswith(tied_block)
    only_other = tmp_path / "other.md"
    only_other.write_text(other.split("<!-- campaign-table scenarios")[0])
    with pytest.raises(campaign.CampaignError, match="no <!-- campaign-table --> block for"):
        campaign.rewrite_docs(only_other, untied)


@pytest.mark.parametrize("args, says", [
    (["--scenarios", "reach_goal,nope", "--rig-configs", str(FULL)], "unknown nope"),
    (["--scenarios", "reach_goal", "--rig-configs", "missing.toml"], "missing.toml: no such file"),
    (["--scenarios", "reach_goal", "--rig-configs", str(FULL), "--seeds", "5-2"], "runs backwards"),
    (["--scenarios", "reach_goal", "--rig-configs", str(FULL), "--jobs", "0"], "--jobs"),
    (["--scenarios", "reach_goal", "--rig-configs", str(FULL), "--shard", "3/2"], "--shard"),
    (["--scenarios", "reach_goal"], "--rig-configs"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(args, says, tmp_path, capsys):
    # Invariant: a bad argument ends the campaign before any run with exit 2 and one line naming it.
    out = tmp_path / "out"
    assert main(["campaign", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not out.exists()


def test_bad_rig_file_is_named(tmp_path, capsys):
    # Invariant: a rig file that does not validate is refused with its file and key named.
    bad = tmp_path / "bad.toml"
    bad.write_text(FULL.read_text().replace("mass_kg = 59.49", "mass_kg = -1.0"))
    assert main(["campaign", "--scenarios", "reach_goal", "--rig-configs", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "mass_kg" in err


# ---- end to end -------------------------------------------------------------------------------------
@pytest.mark.sim
@pytest.mark.slow
def test_tiny_campaign_end_to_end(tmp_path, capsys):
    # Invariant: a campaign runs every combination in worker processes and writes one row per run
    # (rig, seed, scenario, passed, cases, every metric), the markdown table and the PNG, with
    # progress lines counting runs done and failures.
    out = tmp_path / "c"
    rc = main(["campaign", "--scenarios", "stuck_sensor", "--rig-configs", str(FULL), "--seeds", "1-2",
               "--jobs", "2", "--quick", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert rc == (0 if summary["passed"] == 2 else 1)
    rows = summary["rows"]
    assert [(r["rig"], r["seed"], r["scenario"]) for r in rows] == [("full-scale", 1, "stuck_sensor"),
                                                                    ("full-scale", 2, "stuck_sensor")]
    for r in rows:
        assert r["cases"] == len(r["report"]["cases"]) > 0
        assert r["cases_passed"] == sum(c["passed"] for c in r["report"]["cases"])
        metrics = {k for c in r["report"]["cases"] for k, v in c["metrics"].items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None}
        assert set(r["worst"]) <= metrics and r["worst"]
    md = (out / "summary.md").read_text()
    assert re.search(r"\| stuck_sensor \| full-scale \| \d / 2 \|", md)
    assert (out / "summary.png").stat().st_size > 5000
    err = capsys.readouterr().err
    assert "1/2 done" in err and "2/2 done" in err and "failed so far" in err


@pytest.mark.sim
@pytest.mark.slow
def test_same_rig_and_seed_give_the_same_report(tmp_path):
    # Invariant: lock-step runs reproduce: the closed-loop reach_goal on one rig file and seed,
    # run twice at once (two worker processes competing for the machine), gives identical rows
    # apart from wall-clock time, down to every metric's last digit.
    spec = campaign.RunSpec("full-scale", str(FULL), 1, "reach_goal", quick=True)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        a, b = pool.map(campaign.run_one, [spec, spec], [tmp_path / "a", tmp_path / "b"])
    assert a["report"]["cases"], "the run must have produced cases"
    assert campaign.reproducible(a) == campaign.reproducible(b)


@pytest.mark.sim
@pytest.mark.slow
def test_a_shared_drive_reports_as_a_run_of_its_own(tmp_path):
    # Invariant: follow_trajectory evaluated on the drive it shares with reach_goal (run_group, what
    # a campaign does) gives the row a follow_trajectory run of its own gives, every metric to its
    # last digit; the shared one says whose drive it shared.
    rg = campaign.RunSpec("full-scale", str(FULL), 1, "reach_goal", quick=True)
    ft = campaign.RunSpec("full-scale", str(FULL), 1, "follow_trajectory", quick=True)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        grouped = pool.submit(campaign.run_group, [rg, ft], tmp_path / "g")
        alone = pool.submit(campaign.run_one, ft, tmp_path / "a")
        (g_rg, g_ft), a_ft = grouped.result(), alone.result()
    assert g_rg["report"]["cases"] and g_ft["report"]["cases"]
    assert g_ft.pop("drive_shared_with") == [rg.run_id]
    assert campaign.reproducible(g_ft) == campaign.reproducible(a_ft)
    stored = json.loads((tmp_path / "g" / "runs" / ft.run_id / "row.json").read_text())
    stored.pop("drive_shared_with")
    assert stored == json.loads(json.dumps(g_ft))        # the row on disk is the row returned, whole
