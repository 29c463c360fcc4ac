"""The rig-file -> controller-parameter map (host_tools.config.rig_param_values, generated RIG_KEYS)."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from host_tools.config import RigConfigError, load_rig_config, parse_rig_config, rig_param_values
from host_tools.link.params import PARAM_RANGES, RIG_KEYS, Param

RIGS = sorted((Path(__file__).resolve().parents[1] / "rigs").glob("*.toml"))


@pytest.mark.parametrize("path", RIGS, ids=[p.stem for p in RIGS])
def test_values_are_the_rig_files_keys_times_their_scale(path: Path) -> None:
    # Invariant: what configure() sends for each parameter is the rig file's own value under the
    # key lib/link/params.toml names, scaled to the wire's unit (e.g. slack_time_s 3.0 -> 3000 ms),
    # and lies inside the link's range: a wrong key, attribute or scale shows up here.
    raw = tomllib.loads(path.read_text())
    rig = load_rig_config(path)
    values = rig_param_values(rig)
    assert set(values) == set(RIG_KEYS)
    for param, (key, scale) in RIG_KEYS.items():
        section, name = key.split(".")
        if section == "winch_calibration":   # per winch, name[m]; absent: the told model
            name, m = name[:-3], int(name[-2])
            told = {"resistance_ohm": rig.winch.resistance_ohm, "back_emf_v_s_per_rad": rig.winch.back_emf_v_s_per_rad}
            want = raw[section][name][m] if section in raw else told[name]
            assert values[param] == pytest.approx(float(want) * scale), key
            continue
        assert values[param] == pytest.approx(float(raw[section][name]) * scale), key
        lo, hi = PARAM_RANGES[param]
        assert lo <= values[param] <= hi
    assert values[Param.SLACK_TIME_MS] == pytest.approx(1000.0 * raw["faults"]["slack_time_s"])


@pytest.mark.parametrize("section,key,value,fragment", [
    ("control", "filter_window", 101, "control.filter_window (101.0) must be within 1..100"),
    ("control", "ki", 150.0, "control.ki (150.0) must be within 0..100, the range of link parameter KI"),
    ("winch", "k_tau_n_per_a", 2000.0, "winch.k_tau_n_per_a (2000.0) must be within 1..1000"),
])
def test_a_value_outside_its_link_range_is_refused_at_load(section: str, key: str, value: float,
                                                           fragment: str) -> None:
    # Invariant: every rig-file value the controller gets is checked against its link range when
    # the file is loaded (one line naming file, key and value), not only the fault thresholds:
    # otherwise configure() would stop half-way through on the rig with the controller part-set.
    raw = tomllib.loads(RIGS[0].read_text())
    raw[section][key] = value
    with pytest.raises(RigConfigError) as e:
        parse_rig_config(raw, Path("rig.toml"))
    assert str(e.value).startswith("rig.toml: ") and fragment in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


def _calibration(**section: object) -> dict:
    raw = tomllib.loads(RIGS[0].read_text())
    raw["winch_calibration"] = section
    return raw


def test_winch_calibration_absent_gives_the_told_model_and_present_is_sent() -> None:
    # Invariant: without [winch_calibration] every winch gets R = supply / ((duty_max + 1) k_pwm) and the
    # told Ke; with it, configure() sends each winch's own R and Ke as ARMATURE_R_OHM_<m> /
    # BACK_EMF_V_S_PER_RAD_<m>.
    rig = load_rig_config(RIGS[0])
    r = rig.winch.supply_v / ((rig.winch.duty_max + 1) * rig.winch.k_pwm_a_per_step)
    assert rig.winch_calibration.resistance_ohm == (r,) * 5 and not rig.winch_calibration.measured
    assert rig.winch_calibration.back_emf_v_s_per_rad == (rig.winch.back_emf_v_s_per_rad,) * 5
    cal = parse_rig_config(_calibration(resistance_ohm=[0.1, 0.2, 0.3, 0.4, 0.5],
                                        back_emf_v_s_per_rad=[0.011, 0.012, 0.013, 0.014, 0.015]), Path("rig.toml"))
    assert cal.winch_calibration.measured
    values = rig_param_values(cal)
    for m in range(5):
        assert values[Param[f"ARMATURE_R_OHM_{m}"]] == pytest.approx(0.1 * (m + 1))
        assert values[Param[f"BACK_EMF_V_S_PER_RAD_{m}"]] == pytest.approx(0.011 + 0.001 * m)


@pytest.mark.parametrize("section,fragment", [
    ({"resistance_ohm": [0.1] * 5}, "winch_calibration.back_emf_v_s_per_rad: missing"),
    ({"resistance_ohm": [0.1] * 4, "back_emf_v_s_per_rad": [0.01] * 5}, "winch_calibration.resistance_ohm: must be a list of 5"),
    ({"resistance_ohm": [0.1, 0.1, 0.0, 0.1, 0.1], "back_emf_v_s_per_rad": [0.01] * 5},
     "winch_calibration.resistance_ohm: every value must be > 0, got 0.0"),
    ({"resistance_ohm": [0.1] * 5, "back_emf_v_s_per_rad": [0.01, -0.01, 0.01, 0.01, 0.01]},
     "winch_calibration.back_emf_v_s_per_rad: every value must be > 0, got -0.01"),
    ({"resistance_ohm": [0.1] * 5, "back_emf_v_s_per_rad": [0.01, 0.01, float("nan"), 0.01, 0.01]},
     "winch_calibration.back_emf_v_s_per_rad: must be a list of 5 finite numbers"),
    ({"resistance_ohm": [0.1] * 5, "back_emf_v_s_per_rad": [0.01] * 5, "kt": 1.0}, "unknown key(s) kt"),
    ({"resistance_ohm": [200.0] * 5, "back_emf_v_s_per_rad": [0.01] * 5},
     "winch_calibration.resistance_ohm[0] (200.0) must be within 0.001..100"),
])
def test_bad_winch_calibration_is_one_line_naming_file_key_and_value(section: dict, fragment: str) -> None:
    # Invariant: a [winch_calibration] that is not two lists of 5 finite positive numbers inside the link
    # ranges is refused at load with one line naming the file, the key and the value.
    with pytest.raises(RigConfigError) as e:
        parse_rig_config(_calibration(**section), Path("rig.toml"))
    assert str(e.value).startswith("rig.toml: ") and fragment in str(e.value), str(e.value)
    assert "\n" not in str(e.value)
