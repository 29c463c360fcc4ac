"""tools/control_figures.py table: one row per rig and seed from the scenario reports."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]
TOOL = TOP / "tools" / "control_figures.py"


def _tool():  # noqa: ANN202
    spec = importlib.util.spec_from_file_location("control_figures", TOOL)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _write(d: Path, name: str, cases: list[tuple[str, bool, dict]]) -> None:  # type: ignore[type-arg]
    rep = {"scenario": name.split("_full")[0], "passed": all(c[1] for c in cases),
           "cases": [{"name": n, "passed": p, "metrics": m} for n, p, m in cases]}
    (d / f"{name}.json").write_text(json.dumps(rep))


def test_table_reads_the_reports_it_names(tmp_path: Path) -> None:
    # Invariant: the row for a rig and seed shows the moves passed, the reach_goal median / max,
    # the pace of the arrived moves (120 s over 1.5 m; the unarrived one is not counted) and
    # follow_trajectory's worst cross-track in mm, and the worst move's true-tension figures,
    # straight from the reports (nothing typed), and files of other scenarios are ignored.
    worst = {"worst_true_tension_in_band_fraction": 0.5, "worst_true_tension_max_n": 2812.4,
             "worst_true_slack_fraction": 0.25}
    _write(tmp_path, "reach_goal_full_scale_2", [("move 1: a", True, {"arrived": True, "seconds": 90.0, "distance_m": 1.0}),
                                                ("move 2: b", False, {"arrived": True, "seconds": 30.0, "distance_m": 0.5}),
                                                ("move 3: c", False, {"arrived": False, "seconds": 500.0, "distance_m": 1.0}),
                                                ("median final error", False,
                                                 {"median_error_m": 0.0123, "max_error_m": 0.05, **worst})])
    _write(tmp_path, "follow_trajectory_full_scale_2", [("move 1: a", True, {}),
                                                       ("worst cross-track", True, {"max_cross_track_m": 0.0331})])
    _write(tmp_path, "wire_break_full_scale_2", [("x", True, {})])
    table = _tool().table([tmp_path]).splitlines()
    assert len(table) == 3
    assert table[2] == "| full_scale, 2 | 1 of 3 | 12.3 / 50.0 | 80 | 1 of 1 | 33.1 | 0.50 | 2812 | 0.25 |"


def test_run_refuses_a_missing_rig_file(tmp_path: Path) -> None:
    # Invariant: bad input is one clear line naming the file, exit status 2, and nothing runs.
    proc = subprocess.run([sys.executable, str(TOOL), "run", "--rig-configs", str(tmp_path / "nope.toml"),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "nope.toml" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_table_goes_between_its_markers_and_nowhere_else(tmp_path: Path) -> None:
    # Invariant: --into replaces exactly the text between the named marker lines (twice gives the
    # same file), and a file without them is refused with exit 2 and left unchanged.
    doc = tmp_path / "page.md"
    doc.write_text("intro\n<!-- control-figures:x -->\nold\n<!-- /control-figures:x -->\nend\n")
    tool = _tool()
    assert tool.write_into(doc, "x", "| t |") == 0
    assert doc.read_text() == "intro\n<!-- control-figures:x -->\n| t |\n<!-- /control-figures:x -->\nend\n"
    assert tool.write_into(doc, "x", "| t |") == 0
    assert doc.read_text().count("| t |") == 1
    before = doc.read_text()
    assert tool.write_into(doc, "y", "| u |") == 2
    assert doc.read_text() == before
