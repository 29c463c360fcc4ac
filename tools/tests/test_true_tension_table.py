"""tools/true_tension_table.py: rows from campaign output, the goal count, the docs markers."""
from __future__ import annotations

import json
import sys
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]
FULL = TOP / "host_tools" / "rigs" / "full_scale.toml"   # tension.max_n 2300


sys.path.insert(0, str(TOP / "tools"))
import true_tension_table as true_tension_table_tool  # noqa: E402



def _move(band: float, top: float, slack: float) -> dict:
    return {"name": "move", "passed": True,
            "metrics": {"true_tension_in_band_fraction": band, "true_tension_max_n": top,
                        "true_slack_fraction": slack, "true_low_while_paying_out_share": 0.5,
                        "true_high_while_locked_share": None}}


def _run(out: Path, scenario: str, cases: list[dict]) -> None:
    d = out / "runs" / f"full_scale-s1-{scenario}"
    d.mkdir(parents=True)
    row = {"rig": "full_scale", "rig_file": str(FULL), "seed": 1, "scenario": scenario,
           "report": {"cases": cases}}
    (d / "row.json").write_text(json.dumps(row))


def test_rows_worst_median_and_goal(tmp_path: Path) -> None:
    # Invariant: one row per run with moves; worst = min in-band / max slack, median over the
    # moves; a move meets the goal only with in band >= 0.98 AND max <= 1.25 x max_n (2875 N
    # here): 0.99 at 2800 N does, 0.99 at 2900 N and 0.97 at 1000 N do not. Cases without
    # true tensions (the median case, wire_break) are not moves.
    tt = true_tension_table_tool
    _run(tmp_path, "reach_goal", [_move(0.99, 2800.0, 0.0), _move(0.99, 2900.0, 0.01),
                                  _move(0.97, 1000.0, 0.04),
                                  {"name": "median", "passed": True, "metrics": {"median_error_m": 0.01}}])
    _run(tmp_path, "wire_break", [{"name": "x", "passed": True, "metrics": {"detection_ticks": 4}}])
    rows = tt.load_rows([tmp_path])
    assert [r["scenario"] for r in rows] == ["reach_goal"]
    line = tt.table(rows).splitlines()[2]
    assert line == ("| full_scale | 1 | reach_goal | 3 | 0.97 / 0.99 | 2900 (1.26) | 0.04 / 0.01 |"
                    " 0.50 | - | 1 of 3 |"), line


def test_into_replaces_only_its_block_and_refuses_without_markers(tmp_path: Path) -> None:
    # Invariant: --into rewrites the text between its NAME's markers and nothing else; a file
    # without them is left unchanged and the run fails (2) with one line naming the markers.
    tt = true_tension_table_tool
    _run(tmp_path, "reach_goal", [_move(0.9, 2000.0, 0.02)])
    doc = tmp_path / "d.md"
    doc.write_text("a\n<!-- true-tension:x -->\nold\n<!-- /true-tension:x -->\nb\n")
    assert tt.main([str(tmp_path), "--into", str(doc), "--name", "x"]) == 0
    text = doc.read_text()
    assert text.startswith("a\n<!-- true-tension:x -->\n| rig |") and text.endswith("<!-- /true-tension:x -->\nb\n")
    assert "old" not in text
    plain = tmp_path / "p.md"
    plain.write_text("nothing\n")
    assert tt.main([str(tmp_path), "--into", str(plain), "--name", "x"]) == 2
    assert plain.read_text() == "nothing\n"
    assert tt.main([str(tmp_path / "none")]) == 2
