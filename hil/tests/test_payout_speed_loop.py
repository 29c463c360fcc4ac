"""The firmware's sensorless speed and pay-out speed loop on the virtual rig (lib/motor_model, lib/mc_core).

A pay-out set-point F < 0 asks for |F| / planner.payout_n_per_m_s of wire speed (docs/force-setpoints.md);
the controller closes that on its back-EMF estimate of the drum's speed, with each winch's R and Ke from
the rig file's [winch_calibration]. The plant's winches are +-15 % off the told model (seeded), so an
open-loop drive (a fixed duty per |F|, the firmware before) pays out 15-18 % off the asked speed on them.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from host_tools.config import load_rig_config
from host_tools.link import State
from hil.plant import Plant
from hil.plant.params import load_plant_params
from hil.rig import open_rig

pytestmark = pytest.mark.sim

RIGS = Path(__file__).resolve().parents[2] / "host_tools" / "rigs"
EFFORT_N = 780.0          # 15 mm/s at 52000 N per m/s
TENSION_N = 500.0         # the other wires: taut, reeling in what the frame gives them
TICKS = 400


def _calibrated(tmp_path: Path, rig: str, seed: int) -> Path:
    """The rig file with a [winch_calibration] of the plant's true R and Ke for this seed (what
    `host_tools calibrate` measures on a bench)."""
    src = RIGS / rig
    truth = load_plant_params(src, seed=seed).truth
    out = tmp_path / rig
    out.write_text(src.read_text() + "\n[winch_calibration]\n"
                   f"resistance_ohm = {[float(x) for x in truth.resistance_ohm]}\n"
                   f"back_emf_v_s_per_rad = {[float(x) for x in truth.kt_nm_per_a]}\n")
    return out


def _open_loop_speeds(cfg: Path, seed: int, wires: tuple[int, ...]) -> np.ndarray:
    """The mean pay-out speed (m/s, > 0) the firmware's open-loop drive of before gave these winches:
    the duty that stalls at |F|, round((stall + |F| / k_tau) / k_pwm), on the plant alone (the other
    drums locked), after 1 s of spin-up."""
    rig = load_rig_config(cfg)
    w = rig.winch
    plant = Plant(load_plant_params(cfg, seed=seed))
    duty = np.zeros(5, np.uint8)
    direction = np.ones(5, np.uint8)
    duty[list(wires)] = int((w.stall_current_a + EFFORT_N / w.k_tau_n_per_a) / w.k_pwm_a_per_step + 0.5)
    direction[list(wires)] = 0
    speeds = []
    for k in range(300):
        plant.advance(duty, direction)
        if k >= 100:
            speeds.append(-plant.state().line_speed_m_s[list(wires)])
    return np.mean(speeds, axis=0)


def _pay_out(cfg: Path, seed: int, wires: tuple[int, ...]) -> dict[str, np.ndarray]:
    """TICKS of pay-out at EFFORT_N on `wires`, TENSION_N on the others; per tick the plant's true
    line speed and unstretched length and the controller's telemetry speed and paid-out length."""
    rec: dict[str, list[np.ndarray]] = {"truth_speed": [], "truth_l0": [], "speed": [], "paid": []}
    session, vrig = open_rig("sim", rig_config=cfg, seed=seed)
    assert vrig is not None
    with session:
        session.configure()
        forces = np.full((100, 5), TENSION_N, np.float32)
        forces[:, list(wires)] = -EFFORT_N
        start = session.next_tick() + 5
        session.wait_until_tick(start - 1)
        l0_start = vrig.truth().unstretched_m.copy()
        paid_start = np.array(session.latest_telemetry().paid_out_m)
        for k in range(TICKS // 100):
            session.send_batch(start + 100 * k, forces)
            for tick in range(start + 100 * k, start + 100 * (k + 1)):
                tel = session.wait_until_tick(tick + 1)   # the telemetry of `tick`
                assert tel.state == State.RUNNING and tel.fault_flags == 0, tel
                truth = vrig.truth()
                rec["truth_speed"].append(truth.line_speed_m_s.copy())
                rec["truth_l0"].append(truth.unstretched_m - l0_start)
                rec["speed"].append(np.array(tel.line_speed_m_s))
                rec["paid"].append(np.array(tel.paid_out_m) - paid_start)
    return {k: np.array(v) for k, v in rec.items()}


@pytest.mark.parametrize("rig,seed", [("full_scale.toml", 1), ("mockup.toml", 2)])
def test_pay_out_follows_the_asked_speed_despite_the_winch_spread(tmp_path: Path, rig: str, seed: int) -> None:
    # Invariant: a calibrated winch pays out at |F| / payout_n_per_m_s within 3 % (mean true speed after
    # the 0.5 s spin-up), on winches whose Ke is 15 % off the told model: the open-loop drive of before
    # paid out 9 % and 29 % slow on them (13.7 and 10.7 mm/s of 15 on full scale, seed 1). Its telemetry speed is the drum's true speed within 0.4 mm/s on average (the
    # plant's Hall zero error, up to 10 mV = 0.25 A, is 0.3 mm/s of IR drop) and 1 mm/s at any tick (the
    # sensor's 4 counts rms of noise are ~0.1 mm/s), its paid-out length the wire's true lengthening
    # within 3 %.
    cfg = _calibrated(tmp_path, rig, seed)
    truth = load_plant_params(cfg, seed=seed).truth
    told_ke = load_rig_config(RIGS / rig).winch.back_emf_v_s_per_rad
    target = EFFORT_N / tomllib.loads(cfg.read_text())["planner"]["payout_n_per_m_s"]
    wires = (1, 3)
    off = np.abs(truth.kt_nm_per_a[list(wires)] / told_ke - 1.0)
    assert np.all(off > 0.1), off    # the test is only worth something on winches off the model
    open_loop = _open_loop_speeds(cfg, seed, wires)
    assert np.all(np.abs(open_loop / target - 1.0) > 0.05), open_loop   # what it would fail on
    rec = _pay_out(cfg, seed, wires)
    settled = slice(50, TICKS)
    for w in wires:
        mean = -float(np.mean(rec["truth_speed"][settled, w]))
        assert mean == pytest.approx(target, rel=0.03), (w, mean, target)
        err = rec["speed"][settled, w] - rec["truth_speed"][settled, w]
        assert abs(float(np.mean(err))) < 0.4e-3 and float(np.max(np.abs(err))) < 1e-3, (w, err)
        assert rec["paid"][-1, w] == pytest.approx(rec["truth_l0"][-1, w], rel=0.03), w
    assert rec["truth_l0"][-1, 1] > 0.8 * target * TICKS * 0.01     # it did pay out ~6 cm
