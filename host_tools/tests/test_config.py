"""Rig configuration loader: shipped files load with the report's figures; bad files fail
with a specific message."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from host_tools.config import DEFAULT_RIG, RigConfig, RigConfigError, load_rig_config, parse_rig_config


def _raw() -> dict[str, Any]:
    with DEFAULT_RIG.open("rb") as f:
        return tomllib.load(f)


def _fails(data: dict[str, Any], *fragments: str) -> None:
    with pytest.raises(RigConfigError) as e:
        parse_rig_config(data, Path("rig.toml"))
    for frag in fragments:
        assert frag in str(e.value), str(e.value)


def test_full_scale_carries_the_report_figures(rig: RigConfig) -> None:
    # Invariant: the shipped full-scale file holds the DESIGN.md figures in motor order M1..M5.
    assert rig.frame.mass_kg == pytest.approx(59.49)
    assert rig.frame.inertia_zz_kg_m2 == pytest.approx(6.167)
    assert rig.frame.com_standoff_m == pytest.approx(0.120)
    assert [w.name for w in rig.wires] == ["M1", "M2", "M3", "M4", "M5"]
    assert rig.attachments[2] == pytest.approx([0.4199, 0.16827, -0.00996])
    assert rig.anchors[:, :2].tolist() == [[0, 4], [1.675, 4], [3.35, 4], [3.35, 0], [0, 0]]
    # One deliberate departure: DESIGN.md's 3000 N needs 41 A, beyond what the 40 mV/A sensor on
    # the ESP32 ADC measures (~32.5 A); the file caps at 2300 N (docs/rig-config.md).
    assert (rig.tension.min_n, rig.tension.max_n) == (500.0, 2300.0)


def test_mockup_loads(mockup: RigConfig) -> None:
    # Invariant: both shipped rigs are valid and distinct.
    assert mockup.name == "mockup" and mockup.frame.mass_kg < 59.49


def test_plant_section_is_accepted_and_ignored() -> None:
    # Invariant: whatever the virtual rig puts in [plant] never changes or breaks the planner's view.
    data = _raw()
    data["plant"] = {"anything": 1, "nested": {"x": [1, 2]}}
    base = {k: v for k, v in _raw().items() if k != "plant"}
    assert parse_rig_config(data) == parse_rig_config(base)


def test_missing_anchor_is_named() -> None:
    # Invariant: a wire without an anchor is an error naming that wire and key.
    data = _raw()
    del data["wire"][2]["anchor_m"]
    _fails(data, "wire M3.anchor_m", "missing")


def test_attachment_outside_the_frame_is_refused() -> None:
    # Invariant: attachment points must lie within the frame outline around the COM.
    data = _raw()
    data["wire"][0]["attachment_m"] = [-0.9, 0.25, -0.01]
    _fails(data, "wire M1.attachment_m", "outside the frame outline")


def test_attachment_behind_the_anchor_plane_is_refused() -> None:
    # Invariant: an attachment z that puts the point into the wall is refused.
    data = _raw()
    data["wire"][1]["attachment_m"] = [0.0, 0.25, -0.2]
    _fails(data, "wire M2.attachment_m", "behind the anchor plane")


def test_inverted_tension_limits_are_refused() -> None:
    # Invariant: min_n must be below max_n.
    data = _raw()
    data["tension"] = {"min_n": 3000.0, "max_n": 500.0}
    _fails(data, "tension", "min_n (3000.0) must be below max_n (500.0)")


@pytest.mark.parametrize("n", [4, 6])
def test_wrong_wire_count_is_refused(n: int) -> None:
    # Invariant: exactly five wires (the structure matrix is 3x5).
    data = _raw()
    wires = data["wire"]
    data["wire"] = wires[:n] if n < 5 else wires + [copy.deepcopy(wires[0])]
    _fails(data, "exactly 5 wires", f"found {n}")


@pytest.mark.parametrize("section,key,value,fragment", [
    ("frame", "mass_kg", -1.0, "must be > 0"),
    ("frame", "mass_kg", "60", "must be a finite number"),
    ("frame", "mass_kg", True, "must be a finite number"),
    ("control", "batch_points", 1.5, "must be an integer"),
    ("planner", "speed_margin", 0.0, "must be > 0"),
    ("winch", "back_emf_v_s_per_rad", 0.0, "must be > 0"),
    ("planner", "lead_ticks", 100, "must be below control.batch_points"),
    ("planner", "replan_hz", 200.0, "cannot exceed control.rate_hz"),
    ("planner", "payout_max_n", 3500.0, "cannot exceed tension.max_n"),
    ("planner", "payout_n_per_m_s", -1.0, "must be > 0"),
    ("planner", "payout_take_up_ticks", 300, "must be below planner.payout_period_ticks"),
    ("planner", "payout_ramp_ticks", 125, "must be below half of planner.payout_period_ticks"),
    ("planner", "payout_ramp_ticks", -1, "payout_ramp_ticks"),
    ("planner", "tension_floor_margin_n", 1800.0, "must leave tension.min_n + it below tension.max_n"),
    ("frame", "outline_m", [0.1, -0.3, 0.4, 0.3], "x_min < 0 < x_max"),
])
def test_bad_values_are_refused(section: str, key: str, value: Any, fragment: str) -> None:
    # Invariant: out-of-range or mistyped values fail with the key named.
    data = _raw()
    data[section][key] = value
    _fails(data, fragment)


def test_fault_thresholds_load(rig: RigConfig, mockup: RigConfig) -> None:
    # Invariant: both shipped rigs carry their own fault thresholds (the mock-up's slack check arms
    # below its 150 N minimum, unlike the firmware's 400 N default).
    assert (rig.faults.overcurrent_a, rig.faults.slack_current_a, rig.faults.slack_force_n,
            rig.faults.slack_time_s) == (41.0, 6.75, 400.0, 3.0)
    assert (mockup.faults.overcurrent_a, mockup.faults.slack_current_a, mockup.faults.slack_force_n,
            mockup.faults.slack_time_s) == (41.0, 4.3, 200.0, 3.0)
    for r in (rig, mockup):
        assert r.faults.slack_force_n <= r.tension.min_n


@pytest.mark.parametrize("key,value,fragments", [
    # over-current at or below the largest target current (2 + 2300 / 77 = 31.87 A)
    ("overcurrent_a", 31.8, ("faults.overcurrent_a (31.8) must exceed the largest target current", "31.87 A")),
    ("overcurrent_a", 201.0, ("faults.overcurrent_a (201.0) must be within 0..200", "OVERCURRENT_A")),
    ("overcurrent_a", 0.0, ("faults.overcurrent_a", "must be > 0")),
    # slack current at the stall current (2 A): a free drum draws more, the check never trips
    ("slack_current_a", 2.0, ("faults.slack_current_a (2.0) must be above winch.stall_current_a (2.0)",)),
    ("slack_current_a", 45.0, ("faults.slack_current_a (45.0) must be below faults.overcurrent_a (41.0)",)),
    ("slack_current_a", "6", ("faults.slack_current_a", "must be a finite number")),
    ("slack_force_n", 2300.5, ("faults.slack_force_n (2300.5) must not exceed tension.max_n (2300.0)",)),
    ("slack_force_n", -1.0, ("faults.slack_force_n", "must be >= 0")),
    ("slack_time_s", 0.005, ("faults.slack_time_s (0.005) must be within 0.01..60", "SLACK_TIME_MS")),
    ("slack_time_s", 61.0, ("faults.slack_time_s (61.0) must be within 0.01..60",)),
    ("slack_time_s", 0.0, ("faults.slack_time_s", "must be > 0")),
])
def test_bad_fault_thresholds_are_refused(key: str, value: Any, fragments: tuple[str, ...]) -> None:
    # Invariant: a threshold that would trip on a valid set-point, leave a check silently off or fall
    # outside the link's range is refused at load, naming the key and the rule.
    data = _raw()
    data["faults"][key] = value
    _fails(data, *fragments)


def test_faults_section_is_required_and_closed() -> None:
    # Invariant: a rig file without [faults], or missing one of its keys, is refused (the
    # thresholds are never left to the firmware's defaults); unknown keys there are typos.
    data = _raw()
    del data["faults"]
    _fails(data, "[faults] section missing")
    for key in ("overcurrent_a", "slack_current_a", "slack_force_n", "slack_time_s"):
        data = _raw()
        del data["faults"][key]
        _fails(data, f"faults.{key}", "missing")
    data = _raw()
    data["faults"]["slack_ticks"] = 300
    _fails(data, "[faults]", "unknown key(s) slack_ticks")


def test_retired_unreel_current_is_an_unknown_key() -> None:
    # Invariant: an old file that still sets winch.unreel_current_a (retired: pay-out is open-loop
    # voltage drive) gets the usual unknown-key error, not a silent pass.
    data = _raw()
    data["winch"]["unreel_current_a"] = 8.0
    _fails(data, "[winch]", "unknown key(s) unreel_current_a")


def test_unknown_keys_and_sections_are_refused() -> None:
    # Invariant: typos do not pass silently (outside [plant]).
    data = _raw()
    data["planner"]["max_sped_m_s"] = 1.0
    _fails(data, "[planner]", "unknown key(s) max_sped_m_s")
    data = _raw()
    data["planer"] = {}
    _fails(data, "unknown top-level key(s) planer")


def test_imu_on_unknown_wire_and_duplicate_names_are_refused() -> None:
    # Invariant: IMU placement refers to real wires; wire names are unique.
    data = _raw()
    data["imu"]["wire_imus"] = ["M1", "M9"]
    _fails(data, "imu.wire_imus", "'M9' is not a wire")
    data = _raw()
    data["wire"][1]["name"] = "M1"
    _fails(data, "names must be unique")


def test_missing_section_and_unreadable_files(tmp_path: Path) -> None:
    # Invariant: missing sections, unreadable and malformed files raise RigConfigError, not
    # KeyError or a TOML exception.
    data = _raw()
    del data["planner"]
    _fails(data, "[planner] section missing")
    with pytest.raises(RigConfigError, match="cannot read"):
        load_rig_config(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(RigConfigError, match="not valid TOML"):
        load_rig_config(bad)


def test_arrays_match_the_wire_list(rig: RigConfig) -> None:
    # Invariant: the numpy views used by the kinematics are the wire table, in order.
    assert np.array_equal(rig.anchors, np.array([w.anchor_m for w in rig.wires]))
    assert np.array_equal(rig.attachments, np.array([w.attachment_m for w in rig.wires]))
