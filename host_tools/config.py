"""Rig configuration: TOML file -> validated, typed dataclasses.

`load_rig_config(path)` is the one entry point. Every key is documented with
its unit in docs/rig-config.md. Unknown keys are errors (they are usually
typos), except the `[plant]` section, which belongs to the virtual rig (hil/)
and is accepted and ignored here.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from host_tools.link.params import PARAM_RANGES, PARAM_UNITS, RIG_KEYS, Param

# Standard gravity (ISO 80000-3). The plant (hil/plant/params.py) has its own, equal one: it
# shares no code with the planner, so a modelling error shows instead of cancelling out.
GRAVITY_M_S2 = 9.80665

N_WIRES = 5
DEFAULT_RIG = Path(__file__).resolve().parent / "rigs" / "full_scale.toml"


class RigConfigError(ValueError):
    """A rig configuration file that cannot be used; the message names file, key and reason."""


@dataclass(frozen=True)
class FrameConfig:
    mass_kg: float
    inertia_zz_kg_m2: float
    com_standoff_m: float          # COM distance from the anchor plane, +z
    rotation_tolerance_deg: float  # rotation the tool holder absorbs, each way
    outline_m: tuple[float, float, float, float]  # x_min, y_min, x_max, y_max around the COM

    @property
    def rotation_tolerance_rad(self) -> float:
        return math.radians(self.rotation_tolerance_deg)


@dataclass(frozen=True)
class WallConfig:
    width_m: float
    height_m: float
    friction_coefficient: float


@dataclass(frozen=True)
class TensionLimits:
    min_n: float
    max_n: float


@dataclass(frozen=True)
class WireConfig:
    name: str
    anchor_m: tuple[float, float, float]      # wall frame
    attachment_m: tuple[float, float, float]  # frame coordinates, from the COM


@dataclass(frozen=True)
class WinchConfig:
    supply_v: float
    gear_ratio: float
    drum_diameter_m: float
    max_current_a: float
    k_tau_n_per_a: float
    stall_current_a: float
    k_pwm_a_per_step: float
    duty_max: int
    back_emf_v_s_per_rad: float   # motor back-EMF constant (V per rad/s of the armature)
    rotor_inertia_kg_m2: float = 0.0  # armature inertia (datasheet); 0: the drums' inertia is not fed forward

    @property
    def line_mass_kg(self) -> float:
        """The armature's inertia referred to the wire: rotor inertia x (gear ratio / drum radius)^2."""
        return self.rotor_inertia_kg_m2 * (self.gear_ratio / (self.drum_diameter_m / 2.0)) ** 2

    @property
    def resistance_ohm(self) -> float:
        """Armature resistance the current model implies: full duty stalls at supply / R."""
        return self.supply_v / ((self.duty_max + 1) * self.k_pwm_a_per_step)


@dataclass(frozen=True)
class WinchCalibration:
    """Per winch (motor order), the figures the controller's speed estimate uses (link parameters
    ARMATURE_R_OHM_<m>, BACK_EMF_V_S_PER_RAD_<m>): the optional [winch_calibration] section, which
    `host_tools calibrate` measures and writes; without it every winch gets the told model
    (winch.resistance_ohm, winch.back_emf_v_s_per_rad)."""
    resistance_ohm: tuple[float, ...]        # armature resistance, ohm
    back_emf_v_s_per_rad: tuple[float, ...]  # back-EMF constant, motor side, V per rad/s
    measured: bool                           # True: from the section; False: the told model


@dataclass(frozen=True)
class FaultsConfig:
    """The controller's fault thresholds (link parameters 11, 14, 16, 17; lib/mc_core)."""
    overcurrent_a: float    # drive-direction current that latches over-current
    slack_current_a: float  # below this while pulling hard: slack or broken wire
    slack_force_n: float    # least commanded tension at which the slack check arms
    slack_time_s: float     # how long the slack condition must hold


@dataclass(frozen=True)
class CurrentSensorConfig:
    sensitivity_v_per_a: float
    supply_v: float
    adc_bits: int


@dataclass(frozen=True)
class ControlConfig:
    rate_hz: float
    kp: float
    ki: float
    integral_clamp: float
    filter_window: int
    batch_points: int

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class ImuConfig:
    wire_imus: tuple[str, ...]     # the frame IMU (node 2) always gives the rotation
    wire_angle_sigma_rad: float
    frame_rotation_sigma_rad: float
    filter_window: int             # readings (100 Hz) each IMU node averages per sample


@dataclass(frozen=True)
class PlannerConfig:
    max_accel_m_s2: float
    speed_margin: float            # share of the winch model's line speed a move may use
    max_angular_accel_rad_s2: float
    max_angular_speed_rad_s: float
    replan_hz: float
    lead_ticks: int
    position_tolerance_m: float
    rotation_tolerance_deg: float
    stop_speed_m_s: float
    payout_n_per_m_s: float
    payout_breakaway_n: float
    payout_gain_per_s: float
    payout_max_error_m: float
    payout_max_n: float
    payout_period_ticks: int
    payout_take_up_ticks: int
    feedback_force_n_per_m: float
    feedback_moment_nm_per_rad: float
    feedback_max_force_n: float
    feedback_max_moment_nm: float
    process_accel_sigma_m_s2: float
    payout_speed_share: float = 1.0  # share of the planned pay-out speed the controller is asked for
    payout_ramp_ticks: int = 0     # pay-out effort ramps up over the first and down over the last this many ticks of a stretch
    tension_floor_margin_n: float = 0.0  # commanded tensions keep this far above tension.min_n where the wires can hold that
    reference_max_lag_m: float = 0.0   # the move's reference waits for a frame this far behind it (0: it keeps the clock's time)

    @property
    def payout_controller_n_per_m_s(self) -> float:
        """What the controller gets as PAYOUT_N_PER_M_S: it pays out at |F| / this, i.e.
        payout_speed_share of the speed the planner's effort |F| = speed x payout_n_per_m_s stands for."""
        return self.payout_n_per_m_s / self.payout_speed_share


@dataclass(frozen=True)
class RigConfig:
    name: str
    path: Path
    frame: FrameConfig
    wall: WallConfig
    tension: TensionLimits
    wires: tuple[WireConfig, ...]
    winch: WinchConfig
    winch_calibration: WinchCalibration
    faults: FaultsConfig
    current_sensor: CurrentSensorConfig
    control: ControlConfig
    imu: ImuConfig
    planner: PlannerConfig
    anchors: NDArray[np.float64] = field(repr=False, compare=False)      # (5, 3) m, wall frame
    attachments: NDArray[np.float64] = field(repr=False, compare=False)  # (5, 3) m, frame coords

    def wire_index(self, name: str) -> int:
        for i, w in enumerate(self.wires):
            if w.name == name:
                return i
        raise KeyError(f"no wire named {name!r} (wires: {', '.join(w.name for w in self.wires)})")

    @property
    def gravity_force_n(self) -> float:
        return self.frame.mass_kg * GRAVITY_M_S2



class _Section:
    """Reads one TOML table, remembering which keys were used so leftovers are reported."""

    def __init__(self, path: Path, where: str, table: Any) -> None:
        if not isinstance(table, dict):
            raise RigConfigError(f"{path}: [{where}] must be a table")
        self.path, self.where, self.table = path, where, table
        self.used: set[str] = set()

    def _fail(self, key: str, why: str) -> RigConfigError:
        return RigConfigError(f"{self.path}: {self.where}.{key}: {why}")

    def _get(self, key: str, default: Any) -> Any:
        self.used.add(key)
        if key in self.table:
            return self.table[key]
        if default is _REQUIRED:
            raise self._fail(key, "missing")
        return default

    def number(self, key: str, *, positive: bool = False, non_negative: bool = False,
               default: Any = None) -> float:
        v = self._get(key, _REQUIRED if default is None else default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self._fail(key, f"must be a finite number, got {v!r}")
        if positive and v <= 0:
            raise self._fail(key, f"must be > 0, got {v}")
        if non_negative and v < 0:
            raise self._fail(key, f"must be >= 0, got {v}")
        return float(v)

    def integer(self, key: str, *, minimum: int = 1, default: Any = None) -> int:
        v = self._get(key, _REQUIRED if default is None else default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._fail(key, f"must be an integer, got {v!r}")
        if v < minimum:
            raise self._fail(key, f"must be >= {minimum}, got {v}")
        return v

    def string(self, key: str) -> str:
        v = self._get(key, _REQUIRED)
        if not isinstance(v, str) or not v:
            raise self._fail(key, f"must be a non-empty string, got {v!r}")
        return v

    def boolean(self, key: str) -> bool:
        v = self._get(key, _REQUIRED)
        if not isinstance(v, bool):
            raise self._fail(key, f"must be true or false, got {v!r}")
        return v

    def vector(self, key: str, n: int) -> tuple[float, ...]:
        v = self._get(key, _REQUIRED)
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(e, bool) or not isinstance(e, (int, float)) or not math.isfinite(e)
                       for e in v)):
            raise self._fail(key, f"must be a list of {n} finite numbers, got {v!r}")
        return tuple(float(e) for e in v)

    def strings(self, key: str) -> tuple[str, ...]:
        v = self._get(key, _REQUIRED)
        if not isinstance(v, list) or not all(isinstance(e, str) for e in v):
            raise self._fail(key, f"must be a list of strings, got {v!r}")
        return tuple(v)

    def done(self) -> None:
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise RigConfigError(f"{self.path}: [{self.where}]: unknown key(s) {', '.join(extra)}")


_REQUIRED = object()
_TOP_LEVEL = {"name", "frame", "wall", "tension", "wire", "winch", "winch_calibration", "faults", "current_sensor",
              "control", "imu", "planner", "plant"}


def load_rig_config(path: str | Path = DEFAULT_RIG) -> RigConfig:
    """Load and validate a rig TOML file. Raises RigConfigError with a specific message."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise RigConfigError(f"{path}: cannot read: {e.strerror}") from e
    except tomllib.TOMLDecodeError as e:
        raise RigConfigError(f"{path}: not valid TOML: {e}") from e
    return parse_rig_config(data, path)


def parse_rig_config(data: dict[str, Any], path: Path = Path("<memory>")) -> RigConfig:
    """Validate an already-parsed TOML document (see load_rig_config)."""
    unknown = sorted(set(data) - _TOP_LEVEL)
    if unknown:
        raise RigConfigError(f"{path}: unknown top-level key(s) {', '.join(unknown)}")
    if not isinstance(data.get("name"), str) or not data["name"]:
        raise RigConfigError(f"{path}: name: missing or not a string")

    def section(key: str) -> _Section:
        if key not in data:
            raise RigConfigError(f"{path}: [{key}] section missing")
        return _Section(path, key, data[key])

    s = section("frame")
    outline = s.vector("outline_m", 4)
    frame = FrameConfig(s.number("mass_kg", positive=True), s.number("inertia_zz_kg_m2", positive=True),
                        s.number("com_standoff_m", positive=True),
                        s.number("rotation_tolerance_deg", non_negative=True),
                        (outline[0], outline[1], outline[2], outline[3]))
    s.done()
    if not (outline[0] < 0.0 < outline[2] and outline[1] < 0.0 < outline[3]):
        raise RigConfigError(f"{path}: frame.outline_m: must be [x_min, y_min, x_max, y_max] around"
                             f" the COM (x_min < 0 < x_max, y_min < 0 < y_max), got {list(outline)}")
    if frame.rotation_tolerance_deg >= 45.0:
        raise RigConfigError(f"{path}: frame.rotation_tolerance_deg: must be < 45, got"
                             f" {frame.rotation_tolerance_deg}")

    s = section("wall")
    wall = WallConfig(s.number("width_m", positive=True), s.number("height_m", positive=True),
                      s.number("friction_coefficient", non_negative=True))
    s.done()

    s = section("tension")
    tension = TensionLimits(s.number("min_n", positive=True), s.number("max_n", positive=True))
    s.done()
    if tension.min_n >= tension.max_n:
        raise RigConfigError(f"{path}: tension: min_n ({tension.min_n}) must be below max_n"
                             f" ({tension.max_n})")

    raw_wires = data.get("wire")
    if not isinstance(raw_wires, list) or len(raw_wires) != N_WIRES:
        n = len(raw_wires) if isinstance(raw_wires, list) else 0
        raise RigConfigError(f"{path}: [[wire]]: exactly {N_WIRES} wires required (M1..M5 in"
                             f" motor order), found {n}")
    wires: list[WireConfig] = []
    for i, raw in enumerate(raw_wires):
        s = _Section(path, f"wire[{i}]", raw)
        name = s.string("name")
        s.where = f"wire {name}"
        anchor = s.vector("anchor_m", 3)
        att = s.vector("attachment_m", 3)
        s.done()
        if not (outline[0] <= att[0] <= outline[2] and outline[1] <= att[1] <= outline[3]):
            raise RigConfigError(f"{path}: wire {name}.attachment_m: ({att[0]}, {att[1]}) lies"
                                 f" outside the frame outline {list(outline)}")
        if frame.com_standoff_m + att[2] <= 0.0:
            raise RigConfigError(f"{path}: wire {name}.attachment_m: z = {att[2]} puts the"
                                 f" attachment behind the anchor plane (com_standoff_m ="
                                 f" {frame.com_standoff_m})")
        if anchor[2] != 0.0:
            raise RigConfigError(f"{path}: wire {name}.anchor_m: z must be 0 (anchors lie in the"
                                 f" anchor plane), got {anchor[2]}")
        wires.append(WireConfig(name, (anchor[0], anchor[1], anchor[2]), (att[0], att[1], att[2])))
    names = [w.name for w in wires]
    if len(set(names)) != N_WIRES:
        raise RigConfigError(f"{path}: [[wire]]: names must be unique, got {names}")
    anchors = np.array([w.anchor_m for w in wires])
    if len({(a[0], a[1]) for a in anchors}) != N_WIRES:
        raise RigConfigError(f"{path}: [[wire]]: two wires share an anchor")

    s = section("winch")
    winch = WinchConfig(s.number("supply_v", positive=True), s.number("gear_ratio", positive=True),
                        s.number("drum_diameter_m", positive=True),
                        s.number("max_current_a", positive=True),
                        s.number("k_tau_n_per_a", positive=True),
                        s.number("stall_current_a", non_negative=True),
                        s.number("k_pwm_a_per_step", positive=True), s.integer("duty_max"),
                        s.number("back_emf_v_s_per_rad", positive=True),
                        rotor_inertia_kg_m2=s.number("rotor_inertia_kg_m2", non_negative=True, default=0.0))
    s.done()
    calibration = _read_winch_calibration(path, data, winch)

    s = section("faults")
    faults = FaultsConfig(s.number("overcurrent_a", positive=True), s.number("slack_current_a", positive=True),
                          s.number("slack_force_n", non_negative=True), s.number("slack_time_s", positive=True))
    s.done()
    _check_faults(path, faults, winch, tension)

    s = section("current_sensor")
    sensor = CurrentSensorConfig(s.number("sensitivity_v_per_a", positive=True),
                                 s.number("supply_v", positive=True), s.integer("adc_bits"))
    s.done()

    s = section("control")
    control = ControlConfig(s.number("rate_hz", positive=True), s.number("kp", non_negative=True),
                            s.number("ki", non_negative=True),
                            s.number("integral_clamp", positive=True), s.integer("filter_window"),
                            s.integer("batch_points"))
    s.done()

    s = section("imu")
    imu = ImuConfig(s.strings("wire_imus"),
                    s.number("wire_angle_sigma_rad", positive=True, default=0.005),
                    s.number("frame_rotation_sigma_rad", positive=True, default=0.005),
                    s.integer("filter_window", default=10))
    s.done()
    for n in imu.wire_imus:
        if n not in names:
            raise RigConfigError(f"{path}: imu.wire_imus: {n!r} is not a wire (wires: {names})")

    s = section("planner")
    planner = PlannerConfig(
        s.number("max_accel_m_s2", positive=True), s.number("speed_margin", positive=True),
        s.number("max_angular_accel_rad_s2", positive=True),
        s.number("max_angular_speed_rad_s", positive=True), s.number("replan_hz", positive=True),
        s.integer("lead_ticks", minimum=0), s.number("position_tolerance_m", positive=True),
        s.number("rotation_tolerance_deg", positive=True), s.number("stop_speed_m_s", positive=True),
        s.number("payout_n_per_m_s", positive=True), s.number("payout_breakaway_n", non_negative=True),
        s.number("payout_gain_per_s", non_negative=True), s.number("payout_max_error_m", non_negative=True),
        s.number("payout_max_n", positive=True), s.integer("payout_period_ticks", minimum=1),
        s.integer("payout_take_up_ticks", minimum=0),
        s.number("feedback_force_n_per_m", non_negative=True),
        s.number("feedback_moment_nm_per_rad", non_negative=True),
        s.number("feedback_max_force_n", non_negative=True),
        s.number("feedback_max_moment_nm", non_negative=True),
        s.number("process_accel_sigma_m_s2", positive=True),
        s.number("payout_speed_share", positive=True, default=1.0),
        payout_ramp_ticks=s.integer("payout_ramp_ticks", minimum=0, default=0),
        tension_floor_margin_n=s.number("tension_floor_margin_n", non_negative=True, default=0.0),
        reference_max_lag_m=s.number("reference_max_lag_m", non_negative=True, default=0.0))
    s.done()
    if planner.payout_speed_share > 1.0:
        raise RigConfigError(f"{path}: planner.payout_speed_share: must be within (0, 1], got"
                             f" {planner.payout_speed_share}: more than planned pays a wire out slack")
    if planner.replan_hz > control.rate_hz:
        raise RigConfigError(f"{path}: planner.replan_hz ({planner.replan_hz}) cannot exceed"
                             f" control.rate_hz ({control.rate_hz})")
    if planner.payout_max_n > tension.max_n:
        raise RigConfigError(f"{path}: planner.payout_max_n ({planner.payout_max_n}) cannot exceed"
                             f" tension.max_n ({tension.max_n}): the firmware rejects such a set-point")
    if planner.payout_take_up_ticks >= planner.payout_period_ticks:
        raise RigConfigError(f"{path}: planner.payout_take_up_ticks ({planner.payout_take_up_ticks}) must be"
                             f" below planner.payout_period_ticks ({planner.payout_period_ticks})")
    if tension.min_n + planner.tension_floor_margin_n >= tension.max_n:
        raise RigConfigError(f"{path}: planner.tension_floor_margin_n ({planner.tension_floor_margin_n}) must leave"
                             f" tension.min_n + it below tension.max_n ({tension.min_n} + it >= {tension.max_n})")
    if 2 * planner.payout_ramp_ticks >= planner.payout_period_ticks - planner.payout_take_up_ticks:
        raise RigConfigError(f"{path}: planner.payout_ramp_ticks ({planner.payout_ramp_ticks}) must be below half"
                             " of planner.payout_period_ticks less planner.payout_take_up_ticks"
                             f" ({planner.payout_period_ticks} - {planner.payout_take_up_ticks})")
    if planner.lead_ticks >= control.batch_points:
        raise RigConfigError(f"{path}: planner.lead_ticks ({planner.lead_ticks}) must be below"
                             f" control.batch_points ({control.batch_points})")

    rig = RigConfig(data["name"], path, frame, wall, tension, tuple(wires), winch, calibration, faults, sensor,
                    control, imu, planner, anchors, np.array([w.attachment_m for w in wires]))
    _check_link_ranges(rig)
    return rig


def _rig_value(rig: RigConfig, key: str) -> float:
    """The value under a RIG_KEYS key: section.name, or section.name[m] for winch m of a list."""
    section, name = key.split(".")
    index = None
    if name.endswith("]"):
        name, _, rest = name.partition("[")
        index = int(rest[:-1])
    value = getattr(getattr(rig, section), name)
    return float(value if index is None else value[index])


def _read_winch_calibration(path: Path, data: dict[str, Any], winch: WinchConfig) -> WinchCalibration:
    """[winch_calibration]: absent, the told model for every winch; present, both lists of
    N_WIRES finite positive numbers (one line naming file, key and value otherwise)."""
    if "winch_calibration" not in data:
        return WinchCalibration((winch.resistance_ohm,) * N_WIRES, (winch.back_emf_v_s_per_rad,) * N_WIRES, False)
    s = _Section(path, "winch_calibration", data["winch_calibration"])
    lists = []
    for key in ("resistance_ohm", "back_emf_v_s_per_rad"):
        values = s.vector(key, N_WIRES)
        bad = [v for v in values if v <= 0.0]
        if bad:
            raise RigConfigError(f"{path}: winch_calibration.{key}: every value must be > 0, got {bad[0]!r}"
                                 f" in {list(values)}")
        lists.append(values)
    s.done()
    return WinchCalibration(lists[0], lists[1], True)


def rig_param_values(rig: RigConfig) -> dict[Param, float]:
    """The controller parameters the rig file sets, in the link's units: each rig-file key of
    RIG_KEYS (generated from lib/link/params.toml) times its scale. What configure() sends."""
    return {param: _rig_value(rig, key) * scale for param, (key, scale) in RIG_KEYS.items()}


# RIG_KEYS keys that are RigConfig properties, and the rig-file keys they come from (for messages).
_DERIVED_KEYS = {"planner.payout_controller_n_per_m_s": "planner.payout_n_per_m_s / planner.payout_speed_share"}


def _check_link_ranges(rig: RigConfig) -> None:
    """Every value the controller gets must lie in its link parameter's range (float32, as on the
    wire), or configure() would fail half-way through on the rig."""
    for param, (key, scale) in RIG_KEYS.items():
        value = _rig_value(rig, key)
        lo, hi = PARAM_RANGES[param]
        if not lo <= float(np.float32(value * scale)) <= hi:
            raise RigConfigError(f"{rig.path}: {_DERIVED_KEYS.get(key, key)} ({value}) must be within {lo / scale:g}..{hi / scale:g},"
                                 f" the range of link parameter {param.name} ({lo:g}..{hi:g} {PARAM_UNITS[param]})")


def _check_faults(path: Path, f: FaultsConfig, w: WinchConfig, t: TensionLimits) -> None:
    """What the thresholds must satisfy to mean anything (the firmware's rules, lib/mc_core; the link's
    ranges: _check_link_ranges): otherwise a check is silently off or trips on a valid set-point."""
    largest_a = w.stall_current_a + t.max_n / w.k_tau_n_per_a
    if not f.overcurrent_a > largest_a:
        raise RigConfigError(f"{path}: faults.overcurrent_a ({f.overcurrent_a}) must exceed the largest target"
                             f" current, winch.stall_current_a + tension.max_n / winch.k_tau_n_per_a ="
                             f" {largest_a:.2f} A: a valid set-point would trip it")
    if not f.slack_current_a > w.stall_current_a:
        raise RigConfigError(f"{path}: faults.slack_current_a ({f.slack_current_a}) must be above"
                             f" winch.stall_current_a ({w.stall_current_a}): a free-running drum draws at least"
                             f" that, so the broken-wire check could never trip")
    if not f.slack_current_a < f.overcurrent_a:
        raise RigConfigError(f"{path}: faults.slack_current_a ({f.slack_current_a}) must be below"
                             f" faults.overcurrent_a ({f.overcurrent_a})")
    if f.slack_force_n > t.max_n:
        raise RigConfigError(f"{path}: faults.slack_force_n ({f.slack_force_n}) must not exceed tension.max_n"
                             f" ({t.max_n}): the broken-wire check would never arm")
