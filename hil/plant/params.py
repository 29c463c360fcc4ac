"""Plant parameters: what the firmware and planner are told, and the plant's truth.

Read straight from the rig TOML with tomllib (the plant shares only this file
and the wire protocol with the planner and the firmware). The told figures are
the ones in the file's planner/firmware sections; the truth adds the `[plant]`
section (figures nobody else needs: wire stiffness, motor inductance, rotor
inertia, sensor noise...) and a declared mismatch drawn from a seed: every
mismatched constant is off by exactly its declared size, in a direction the
seed picks, so a run is reproducible from its seed and differs across seeds.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

GRAVITY_M_S2 = 9.80665  # standard gravity; equal to host_tools.config's (test_plant_params.py)
N_WIRES = 5
N_IMUS = 3


class PlantConfigError(ValueError):
    """A rig file the plant cannot use; the message names the key."""


def _get(table: dict[str, Any], dotted: str) -> Any:
    node: Any = table
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise PlantConfigError(f"rig config: missing key '{dotted}'")
        node = node[part]
    return node


def _num(table: dict[str, Any], dotted: str, lo: float | None = None, hi: float | None = None) -> float:
    value = _get(table, dotted)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PlantConfigError(f"rig config: '{dotted}' must be a finite number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise PlantConfigError(f"rig config: '{dotted}' = {value} outside [{lo}, {hi}]")
    return float(value)


def _vec(table: dict[str, Any], dotted: str, n: int) -> np.ndarray:
    value = _get(table, dotted)
    if not isinstance(value, list) or len(value) != n:
        raise PlantConfigError(f"rig config: '{dotted}' must be a list of {n} numbers")
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise PlantConfigError(f"rig config: '{dotted}' has a non-finite entry")
    return arr


@dataclass(frozen=True)
class Mismatch:
    """Declared size of the plant-vs-told mismatch (the seed picks directions)."""

    motor: float          # relative error of R, Kt (= Ke) and friction, each motor, each constant
    mass: float           # relative error of the frame mass
    com_m: float          # centre-of-mass offset in the frame plane (m)
    imu_mount_deg: float  # IMU mounting rotation about a random axis (deg)


@dataclass(frozen=True)
class Told:
    """The figures the firmware and the planner work with (from the rig file)."""

    name: str
    mass_kg: float
    inertia_kg_m2: float
    com_standoff_m: float
    wall_width_m: float
    wall_height_m: float
    friction_coefficient: float
    tension_min_n: float
    tension_max_n: float
    anchors_m: np.ndarray        # (5, 3) wall frame
    attachments_m: np.ndarray    # (5, 3) frame coordinates, relative to the nominal COM
    wire_names: tuple[str, ...]
    supply_v: float
    gear_ratio: float
    drum_radius_m: float
    max_current_a: float
    k_tau_n_per_a: float
    stall_current_a: float
    k_pwm_a_per_step: float
    duty_max: int
    sensor_v_per_a: float
    sensor_supply_v: float
    adc_bits: int
    rate_hz: float
    wire_imus: tuple[str, ...]


@dataclass(frozen=True)
class PlantSection:
    """The `[plant]` section: figures only the plant uses (units in the names)."""

    substeps: int
    wire_ea_n: float
    wire_damping_s: float
    gear_efficiency: float
    rotor_inertia_kg_m2: float
    motor_inductance_h: float
    payout_drag_fraction: float
    pad_radius_m: float
    adc_knee_low_v: float
    adc_knee_high_v: float
    adc_knee_low_width_v: float
    adc_knee_high_width_v: float
    adc_device_spread_v: float
    adc_noise_counts: float
    sensor_offset_v: float
    imu_noise_g: float
    imu_bias_g: float
    start_m: np.ndarray          # (2,) initial position of the frame origin, wall frame
    start_rotation_deg: float
    start_tension_n: float       # pre-tension the rig is rigged to at start (per wire, target)
    mismatch: Mismatch


def _read_plant_section(raw: dict[str, Any]) -> PlantSection:
    p = "plant"
    return PlantSection(
        substeps=int(_num(raw, f"{p}.substeps", 1, 100)),
        wire_ea_n=_num(raw, f"{p}.wire_ea_n", 1e3, 1e9),
        wire_damping_s=_num(raw, f"{p}.wire_damping_s", 0.0, 0.1),
        gear_efficiency=_num(raw, f"{p}.gear_efficiency", 0.05, 1.0),
        rotor_inertia_kg_m2=_num(raw, f"{p}.rotor_inertia_kg_m2", 1e-7, 1e-2),
        motor_inductance_h=_num(raw, f"{p}.motor_inductance_h", 1e-6, 1e-1),
        payout_drag_fraction=_num(raw, f"{p}.payout_drag_fraction", 0.0, 1.0),
        pad_radius_m=_num(raw, f"{p}.pad_radius_m", 0.01, 5.0),
        adc_knee_low_v=_num(raw, f"{p}.adc_knee_low_v", 0.0, 1.0),
        adc_knee_high_v=_num(raw, f"{p}.adc_knee_high_v", 2.0, 3.3),
        adc_knee_low_width_v=_num(raw, f"{p}.adc_knee_low_width_v", 1e-3, 0.5),
        adc_knee_high_width_v=_num(raw, f"{p}.adc_knee_high_width_v", 1e-3, 0.5),
        adc_device_spread_v=_num(raw, f"{p}.adc_device_spread_v", 0.0, 0.2),
        adc_noise_counts=_num(raw, f"{p}.adc_noise_counts", 0.0, 100.0),
        sensor_offset_v=_num(raw, f"{p}.sensor_offset_v", 0.0, 0.2),
        imu_noise_g=_num(raw, f"{p}.imu_noise_g", 0.0, 0.5),
        imu_bias_g=_num(raw, f"{p}.imu_bias_g", 0.0, 0.5),
        start_m=_vec(raw, f"{p}.start_m", 2),
        start_rotation_deg=_num(raw, f"{p}.start_rotation_deg", -45.0, 45.0),
        start_tension_n=_num(raw, f"{p}.start_tension_n", 0.0, 1e5),
        mismatch=Mismatch(
            motor=_num(raw, f"{p}.mismatch.motor", 0.0, 0.9),
            mass=_num(raw, f"{p}.mismatch.mass", 0.0, 0.9),
            com_m=_num(raw, f"{p}.mismatch.com_m", 0.0, 0.5),
            imu_mount_deg=_num(raw, f"{p}.mismatch.imu_mount_deg", 0.0, 30.0),
        ),
    )


def _read_told(raw: dict[str, Any]) -> Told:
    wires = _get(raw, "wire")
    if not isinstance(wires, list) or len(wires) != N_WIRES:
        raise PlantConfigError(f"rig config: expected {N_WIRES} [[wire]] tables")
    anchors = np.array([_vec(w, "anchor_m", 3) for w in wires])
    attach = np.array([_vec(w, "attachment_m", 3) for w in wires])
    names = tuple(str(_get(w, "name")) for w in wires)
    wire_imus = tuple(str(n) for n in _get(raw, "imu.wire_imus"))
    if len(wire_imus) != 2 or any(n not in names for n in wire_imus):
        raise PlantConfigError("rig config: 'imu.wire_imus' must name two of the wires")
    return Told(
        name=str(_get(raw, "name")),
        mass_kg=_num(raw, "frame.mass_kg", 0.1, 1e4),
        inertia_kg_m2=_num(raw, "frame.inertia_zz_kg_m2", 1e-3, 1e4),
        com_standoff_m=_num(raw, "frame.com_standoff_m", 0.0, 2.0),
        wall_width_m=_num(raw, "wall.width_m", 0.1, 1e3),
        wall_height_m=_num(raw, "wall.height_m", 0.1, 1e3),
        friction_coefficient=_num(raw, "wall.friction_coefficient", 0.0, 2.0),
        tension_min_n=_num(raw, "tension.min_n", 0.0, 1e6),
        tension_max_n=_num(raw, "tension.max_n", 1.0, 1e6),
        anchors_m=anchors,
        attachments_m=attach,
        wire_names=names,
        supply_v=_num(raw, "winch.supply_v", 1.0, 100.0),
        gear_ratio=_num(raw, "winch.gear_ratio", 1.0, 1e4),
        drum_radius_m=_num(raw, "winch.drum_diameter_m", 1e-3, 1.0) / 2.0,
        max_current_a=_num(raw, "winch.max_current_a", 1.0, 1e4),
        k_tau_n_per_a=_num(raw, "winch.k_tau_n_per_a", 1e-3, 1e5),
        stall_current_a=_num(raw, "winch.stall_current_a", 0.0, 1e3),
        k_pwm_a_per_step=_num(raw, "winch.k_pwm_a_per_step", 1e-4, 1e3),
        duty_max=int(_num(raw, "winch.duty_max", 1, 65535)),
        sensor_v_per_a=_num(raw, "current_sensor.sensitivity_v_per_a", 1e-4, 10.0),
        sensor_supply_v=_num(raw, "current_sensor.supply_v", 1.0, 10.0),
        adc_bits=int(_num(raw, "current_sensor.adc_bits", 8, 16)),
        rate_hz=_num(raw, "control.rate_hz", 1.0, 1e4),
        wire_imus=wire_imus,
    )


@dataclass(frozen=True)
class Truth:
    """The plant's own constants after the seeded mismatch (per motor arrays are (5,))."""

    mass_kg: float
    inertia_kg_m2: float
    com_offset_m: np.ndarray          # (2,) true COM minus nominal COM, frame coordinates
    resistance_ohm: np.ndarray        # armature resistance
    kt_nm_per_a: np.ndarray           # motor torque constant (= back-EMF constant, V s/rad)
    friction_n: np.ndarray            # Coulomb friction of gear + drum, referred to the wire (N)
    imu_mount: np.ndarray             # (3, 3, 3) rotation of each IMU's true axes vs its nominal axes
    imu_bias_g: np.ndarray            # (3, 3)
    adc_knee_low_v: np.ndarray        # (5,) per ADC channel
    adc_knee_high_v: np.ndarray       # (5,)
    sensor_offset_v: np.ndarray       # (5,) Hall sensor zero error


def _random_rotation(rng: np.random.Generator, angle_rad: float) -> np.ndarray:
    """Rotation by exactly angle_rad about a uniformly random axis (Rodrigues)."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle_rad) * k + (1.0 - math.cos(angle_rad)) * (k @ k)


def draw_truth(told: Told, plant: PlantSection, seed: int) -> Truth:
    """Draw the plant's truth from the told figures and the declared mismatch."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x504C414E]))  # "PLAN(t)"
    mm = plant.mismatch

    def signs(n: int) -> np.ndarray:
        return rng.choice(np.array([-1.0, 1.0]), size=n)

    r_told = told.supply_v / ((told.duty_max + 1) * told.k_pwm_a_per_step)
    kt_told = told.k_tau_n_per_a * told.drum_radius_m / (told.gear_ratio * plant.gear_efficiency)
    friction_told = told.k_tau_n_per_a * told.stall_current_a
    resistance = r_told * (1.0 + mm.motor * signs(N_WIRES))
    kt = kt_told * (1.0 + mm.motor * signs(N_WIRES))
    friction = friction_told * (1.0 + mm.motor * signs(N_WIRES))
    mass = told.mass_kg * (1.0 + mm.mass * float(signs(1)[0]))
    phi = rng.uniform(0.0, 2.0 * math.pi)
    com = mm.com_m * np.array([math.cos(phi), math.sin(phi)])
    mounts = np.array([_random_rotation(rng, math.radians(mm.imu_mount_deg)) for _ in range(N_IMUS)])
    bias = rng.uniform(-plant.imu_bias_g, plant.imu_bias_g, size=(N_IMUS, 3))
    spread = plant.adc_device_spread_v
    return Truth(
        mass_kg=mass,
        inertia_kg_m2=told.inertia_kg_m2,
        com_offset_m=com,
        resistance_ohm=resistance,
        kt_nm_per_a=kt,
        friction_n=friction,
        imu_mount=mounts,
        imu_bias_g=bias,
        adc_knee_low_v=plant.adc_knee_low_v + rng.uniform(-spread, spread, N_WIRES),
        adc_knee_high_v=plant.adc_knee_high_v + rng.uniform(-spread, spread, N_WIRES),
        sensor_offset_v=rng.uniform(-plant.sensor_offset_v, plant.sensor_offset_v, N_WIRES),
    )


@dataclass(frozen=True)
class PlantParams:
    """Everything the plant needs: the told figures, its own section and the seeded truth."""

    path: Path
    seed: int
    told: Told
    plant: PlantSection
    truth: Truth = field(repr=False)


def load_plant_params(path: str | Path, seed: int = 1, mismatch_scale: float = 1.0) -> PlantParams:
    """Read a rig TOML and draw the plant truth for `seed`.

    mismatch_scale multiplies every declared mismatch (0 gives a plant that
    matches the told figures exactly; tests use it to separate effects).
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise PlantConfigError(f"rig config {path}: {exc}") from exc
    if "plant" not in raw:
        raise PlantConfigError(f"rig config {path}: no [plant] section (the virtual rig needs it)")
    if not (0.0 <= mismatch_scale <= 10.0):
        raise PlantConfigError(f"mismatch_scale {mismatch_scale} outside [0, 10]")
    try:
        told = _read_told(raw)
        section = _read_plant_section(raw)
    except PlantConfigError as exc:     # name the file, as host_tools.config does
        raise PlantConfigError(f"{path}: {str(exc).removeprefix('rig config: ')}") from None
    mm = section.mismatch
    section = PlantSection(**{**section.__dict__, "mismatch": Mismatch(
        motor=mm.motor * mismatch_scale, mass=mm.mass * mismatch_scale,
        com_m=mm.com_m * mismatch_scale, imu_mount_deg=mm.imu_mount_deg * mismatch_scale)})
    return PlantParams(path=path, seed=seed, told=told, plant=section, truth=draw_truth(told, section, seed))
