"""The plant's parameters: read from the rig file, seeded mismatch of exactly the declared size."""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from hil.plant import PlantConfigError, load_plant_params
from hil.tests._rig_helpers import FULL, MOCKUP


@pytest.mark.parametrize("path", [FULL, MOCKUP])
def test_every_mismatch_has_its_declared_size(path):
    # Invariant: each mismatched constant is off by exactly the declared share (>= 15 % motors,
    # 5 % mass, 2 cm COM, 1 deg IMU): a plant that quietly matched the told figures would pass
    # every scenario for the wrong reason.
    p = load_plant_params(path, seed=7)
    told, mm, truth = p.told, p.plant.mismatch, p.truth
    assert mm.motor >= 0.15
    r_told = told.supply_v / ((told.duty_max + 1) * told.k_pwm_a_per_step)
    np.testing.assert_allclose(np.abs(truth.resistance_ohm / r_told - 1.0), mm.motor, rtol=1e-12)
    kt_told = told.k_tau_n_per_a * told.drum_radius_m / (told.gear_ratio * p.plant.gear_efficiency)
    np.testing.assert_allclose(np.abs(truth.kt_nm_per_a / kt_told - 1.0), mm.motor, rtol=1e-12)
    f_told = told.k_tau_n_per_a * told.stall_current_a
    np.testing.assert_allclose(np.abs(truth.friction_n / f_told - 1.0), mm.motor, rtol=1e-12)
    assert abs(abs(truth.mass_kg / told.mass_kg - 1.0) - mm.mass) < 1e-12
    assert abs(np.linalg.norm(truth.com_offset_m) - mm.com_m) < 1e-12
    for rot in truth.imu_mount:
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
        angle = math.degrees(math.acos((np.trace(rot) - 1.0) / 2.0))
        assert abs(angle - mm.imu_mount_deg) < 1e-6


def test_same_seed_same_truth_other_seed_other_truth():
    # Invariant: a run is reproducible from its seed and differs across seeds.
    a, b, c = (load_plant_params(FULL, seed=s).truth for s in (3, 3, 4))
    for field in ("resistance_ohm", "kt_nm_per_a", "friction_n", "com_offset_m", "imu_mount", "imu_bias_g"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.allclose(a.com_offset_m, c.com_offset_m)
    assert not np.allclose(a.imu_mount, c.imu_mount)
    signs = {tuple(np.sign(load_plant_params(FULL, seed=s).truth.kt_nm_per_a - a.kt_nm_per_a.mean()))
             for s in range(8)}
    assert len(signs) > 1, "motor mismatch directions never change with the seed"


def test_mismatch_scale_zero_gives_the_told_plant():
    # Invariant: mismatch_scale=0 removes the declared mismatch (tests use it to isolate effects).
    p = load_plant_params(FULL, seed=5, mismatch_scale=0.0)
    assert p.truth.mass_kg == p.told.mass_kg
    assert np.all(p.truth.com_offset_m == 0.0)
    np.testing.assert_allclose(p.truth.imu_mount, np.tile(np.eye(3), (3, 1, 1)), atol=1e-15)


def _write(tmp_path, text):
    f = tmp_path / "rig.toml"
    f.write_text(text)
    return f


def test_missing_plant_section_is_a_clear_error(tmp_path):
    # Invariant: a rig file without [plant] is refused with a message that says so, not a KeyError.
    text = FULL.read_text().split("\n[plant]")[0]
    with pytest.raises(PlantConfigError, match=r"no \[plant\] section"):
        load_plant_params(_write(tmp_path, text))


@pytest.mark.parametrize("key,bad,needle", [
    ("wire_ea_n = 7.5e5", "wire_ea_n = -1.0", "plant.wire_ea_n"),
    ("substeps = 2", "substeps = 0", "plant.substeps"),
    ("motor = 0.15", 'motor = "lots"', "plant.mismatch.motor"),
    ("start_m = [1.675, 2.2]", "start_m = [1.675]", "plant.start_m"),
])
def test_bad_plant_value_names_its_key(tmp_path, key, bad, needle):
    # Invariant: each bad value is refused naming the offending key.
    text = FULL.read_text()
    assert key in text
    with pytest.raises(PlantConfigError, match=needle.replace(".", r"\.")):
        load_plant_params(_write(tmp_path, text.replace(key, bad, 1)))


def test_wrong_wire_count_is_refused(tmp_path):
    # Invariant: the plant models exactly five wires and says so when the file has another count.
    text = FULL.read_text()
    cut = text.index("[[wire]]\nname = \"M5\"")
    end = text.index("[winch]")
    with pytest.raises(PlantConfigError, match="5 \\[\\[wire\\]\\]"):
        load_plant_params(_write(tmp_path, text[:cut] + text[end:]))


def test_unreadable_toml_is_a_plant_config_error(tmp_path):
    # Invariant: a syntax error surfaces as PlantConfigError with the path, not a bare TOMLDecodeError.
    with pytest.raises(PlantConfigError, match="rig.toml"):
        load_plant_params(_write(tmp_path, textwrap.dedent("name = [unterminated")))


def test_plant_shares_no_code_with_planner_or_firmware():
    # Invariant: the plant is written independently (shares only the rig file and the wire
    # protocol), so a modelling error on one side shows up as error instead of cancelling out:
    # no module of hil/plant imports host_tools or loads lib/ code.
    import ast
    from pathlib import Path
    for src in (Path(__file__).resolve().parents[1] / "plant").glob("*.py"):
        tree = ast.parse(src.read_text())
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not any(m.startswith(("host_tools", "ctypes", "cffi")) for m in names), (src.name, names)


def test_plant_and_planner_use_the_same_gravity():
    # Invariant: gravity is a constant of nature, not a modelling choice: the plant's copy (kept
    # because the plant imports nothing from host_tools) equals the planner's. Guards the two
    # drifting apart again (they were 9.80665 and 9.81: a 0.26 N bias on the frame's weight).
    from hil.plant.params import GRAVITY_M_S2 as plant_g
    from host_tools.config import GRAVITY_M_S2 as planner_g
    assert plant_g == planner_g == 9.80665
