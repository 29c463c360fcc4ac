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
    values = rig_param_values(load_rig_config(path))
    assert set(values) == set(RIG_KEYS)
    for param, (key, scale) in RIG_KEYS.items():
        section, name = key.split(".")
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
