"""Helpers shared by the rig and scenario tests (not a test module)."""
from __future__ import annotations

from pathlib import Path

from host_tools.config import DEFAULT_RIG
from hil.scenarios import Options, Report

TOP = Path(__file__).resolve().parents[2]
FULL = DEFAULT_RIG
MOCKUP = DEFAULT_RIG.parent / "mockup.toml"


def check_report_shape(rep: Report) -> None:
    """The JSON report contract: scenario, passed, cases with name/passed/metrics, and
    not_checked (name/why) only when a check could not be made."""
    d = rep.as_dict()
    assert set(d) == {"scenario", "passed", "cases"} | ({"not_checked"} if rep.not_checked else set())
    for c in d.get("not_checked", []):
        assert set(c) == {"name", "why"} and c["why"]
    assert d["cases"], "a scenario must report at least one case"
    for c in d["cases"]:
        assert set(c) == {"name", "passed", "metrics"}
        assert isinstance(c["passed"], bool) and isinstance(c["metrics"], dict)
    assert d["passed"] == all(c["passed"] for c in d["cases"])


def other_rig(tmp_path: Path) -> Path:
    """A rig file unlike the two that ship: a 4.2 x 3.6 m wall, the centre anchor raised 0.5 m
    and moved off-centre, a 45 kg frame."""
    text = FULL.read_text()
    swaps = [
        ('name = "full-scale"', 'name = "generated-other"'),
        ("mass_kg = 59.49", "mass_kg = 45.0"),
        ("inertia_zz_kg_m2 = 6.167", "inertia_zz_kg_m2 = 4.8"),
        ("width_m = 3.35", "width_m = 4.2"),
        ("height_m = 4.0", "height_m = 3.6"),
        ("anchor_m = [0.0, 4.0, 0.0]", "anchor_m = [0.0, 3.6, 0.0]"),
        ("anchor_m = [1.675, 4.0, 0.0]", "anchor_m = [2.3, 4.1, 0.0]"),
        ("anchor_m = [3.35, 4.0, 0.0]", "anchor_m = [4.2, 3.6, 0.0]"),
        ("anchor_m = [3.35, 0.0, 0.0]", "anchor_m = [4.2, 0.0, 0.0]"),
        ("start_m = [1.675, 2.2]", "start_m = [2.1, 2.0]"),
        ("start_rotation_deg = 0.0", "start_rotation_deg = 5.75"),   # the planner's choice there
    ]
    for old, new in swaps:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "other_rig.toml"
    path.write_text(text)
    return path


def quick(address: str, tmp_path: Path, rig_config: Path = FULL, seed: int = 1) -> Options:
    return Options(address=address, rig_config=rig_config, seed=seed, quick=True, out_dir=tmp_path)


def loaded_full_scale(tmp_path: Path) -> Path:
    """full_scale.toml with a 9-tick planner lead for real-time streaming on a loaded 2-core
    machine: the 5-tick (50 ms) lead is for the bench; a host stalled longer by other jobs sends a
    batch for a tick already past (refused, not spliced). 9 ticks stay below the 10-tick replan
    period at 10 Hz, so a batch is not superseded before it starts."""
    import re
    loaded = tmp_path / "full_scale_loaded.toml"
    text, n = re.subn(r"(?m)^lead_ticks = 5\b", "lead_ticks = 9", FULL.read_text())
    assert n == 1, "full_scale.toml's planner.lead_ticks moved: update this helper"
    loaded.write_text(text)
    return loaded


def assert_streaming_spliced(cases: list[dict]) -> None:
    """The streaming report's verdicts that hold on a loaded machine: every batch at 1 Hz and 10 Hz
    took effect at exactly its stated tick, none refused, no telemetry lost; the tick clock keeps
    10 ms on average; jitter is reported (its size is the bench figure sim.rt_tick_late_p99, and
    the scenario's own zero-underrun rule is a host-pace figure under load)."""
    import math
    splices = [c for c in cases if c["name"].endswith("splices")]
    timing = [c for c in cases if c["name"].endswith("timing")]
    assert len(splices) == len(timing) == 2
    for c in splices:
        m = c["metrics"]
        assert m["splices_checked"] >= 2 and m["splices_exact"] == m["splices_checked"], (c["name"], m)
        assert m["rejected"] == 0 and m["apply_minus_start_ticks_max"] == 0 and m["missing_telemetry"] == 0, (c["name"], m)
    for c in timing:
        m = c["metrics"]
        assert m["clock"] == "wall"
        assert abs(m["tick_period_ms"] - 10.0) <= 0.5
        assert math.isfinite(m["tick_jitter_p99_ms"]) and m["tick_jitter_p99_ms"] >= 0.0, m
