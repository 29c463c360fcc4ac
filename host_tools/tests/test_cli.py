"""python -m host_tools: exit codes, JSON output, the workspace PNG/data, bench line format."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from host_tools.__main__ import main
from host_tools.config import DEFAULT_RIG

FIGURE = re.compile(r"^([a-z][a-z0-9_]*\.[a-z0-9_.]+) (-?[0-9.]+(?:e[-+]?[0-9]+)?) (\S+)$")  # tools/bench.py


def test_plan_json_and_refusal(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # Invariant: a feasible plan exits 0 with its figures; an infeasible goal exits 1 with the reason.
    csv = tmp_path / "pts.csv"
    assert main(["plan", "--from", "1.675", "2.2", "--to", "1.8", "2.1", "--json", "--samples", str(csv)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] and out["points"] == len(np.loadtxt(csv, delimiter=",", ndmin=2))
    assert 500.0 <= out["min_tension_n"] <= out["max_tension_n"] <= 3000.0
    assert main(["plan", "--from", "1.675", "2.2", "--to", "0.2", "3.8", "--json"]) == 1
    assert "outside the wrench-feasible workspace" in json.loads(capsys.readouterr().out)["reason"]


def test_bad_config_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # Invariant: an unusable rig file is reported as such (exit 2), not as a traceback.
    bad = tmp_path / "rig.toml"
    bad.write_text(DEFAULT_RIG.read_text().replace("min_n = 500.0", "min_n = 5000.0"))
    assert main(["plan", "--from", "1", "2", "--to", "1.2", "2", "--rig-config", str(bad)]) == 2
    assert "min_n (5000.0) must be below max_n" in capsys.readouterr().err


def test_workspace_writes_png_and_data(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # Invariant: the map command writes a PNG and loadable data for both anchor layouts, and with
    # the report's 500-3000 N limits it finds the reference's 39 % at rotation 0 (the shipped
    # rig caps tensions at 2300 N, the sensor's range: docs/planner.md).
    rig = tmp_path / "report_limits.toml"
    text = DEFAULT_RIG.read_text()
    assert "\nmax_n = 2300.0" in text
    rig.write_text(text.replace("\nmax_n = 2300.0", "\nmax_n = 3000.0", 1))
    png, npz = tmp_path / "map.png", tmp_path / "map.npz"
    assert main(["workspace", "--rig-config", str(rig), "--out", str(png), "--data", str(npz), "--step", "0.25",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000
    data = np.load(npz)
    assert data["layout0_peak_free_n"].shape == (len(data["layout0_ys"]), len(data["layout0_xs"]))
    assert [s["layout"] for s in out["layouts"]] == ["anchors as configured", "centre anchor raised 0.5 m"]
    assert out["layouts"][0]["inner_grid_coverage_rot0"] == pytest.approx(0.392, abs=0.01)


def test_bench_cycle_prints_bench_lines(capsys: pytest.CaptureFixture[str]) -> None:
    # Invariant: bench output is `name value unit` lines that tools/bench.py collects.
    assert main(["bench", "cycle", "--lines"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = {FIGURE.match(line).group(1) for line in lines}  # type: ignore[union-attr]
    assert "planner.cycle_ms" in names
