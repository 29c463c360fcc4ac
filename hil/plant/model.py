"""Plant model of the virtual rig: frame, five elastic wires, self-locking winches, sensors.

Written independently of the planner's kinematics/tension code and of the
firmware's motor model: it shares only the rig file and the wire protocol.
The duplicates check may point at the geometry and motor physics written here
a second time; that duplication is deliberate, so a modelling error on one
side shows up as error instead of cancelling out.

State: the true COM (x, y) and rotation theta of the rigid frame on the wall,
their rates, and per winch the unstretched wire length L0 between drum and
anchor, the drum's line speed s (+ = reeling in) and the armature current i.

Integration (per 10 ms tick, `substeps` steps of h):
- armature current: exact first-order solution over h with the speed frozen
  (tau = L/R is ~0.5 ms, shorter than h, so an explicit step would be unstable);
- drum: explicit, with the self-locking rule: tension never drives a drum;
  it reels in only while motor pull exceeds tension + friction, pays out only
  while driven backwards harder than friction + drag, and otherwise holds;
- frame: linearly implicit Euler in the wire stiffness and damping
  ((M + hC + h^2 K) v' = (M + hC) v + h F), stable for the stiff steel wires
  (frame-on-wire mode ~50 Hz) at any h, then wall friction as an impulse
  bounded by mu*N on an elliptic limit surface (stick when it can stop the
  frame within the step). The default 2 substeps agree with 20 to well under a
  millimetre (hil/tests/test_plant_integrator.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from hil.plant.params import GRAVITY_M_S2, N_WIRES, PlantParams
from hil.plant import _kernel as _k
from hil.plant.sensors import CurrentSensors, Imus


@dataclass(frozen=True)
class PlantState:
    """A snapshot of the plant's truth (SI units; pose of the frame origin = nominal COM)."""

    tick: int
    x_m: float
    y_m: float
    theta_rad: float
    vx_m_s: float
    vy_m_s: float
    omega_rad_s: float
    tension_n: np.ndarray       # (5,)
    current_a: np.ndarray       # (5,) + = reeling in
    line_speed_m_s: np.ndarray  # (5,) + = reeling in
    unstretched_m: np.ndarray   # (5,)
    normal_force_n: float
    sticking: bool

    @property
    def pose(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.theta_rad])


class Plant:
    """The virtual frame on the wall. `sense()` gives the firmware's inputs, `advance()` applies its outputs."""

    def __init__(self, params: PlantParams, start_pose: tuple[float, float, float] | None = None) -> None:
        told, sec, truth = params.told, params.plant, params.truth
        self.params = params
        rng_sensors, rng_imu = (np.random.default_rng(s) for s in
                                np.random.SeedSequence([params.seed, 0x4E4F4953]).spawn(2))  # "NOIS"
        self.current_sensors = CurrentSensors(params, rng_sensors)
        self.imus = Imus(params, rng_imu)
        self.tick_s = 1.0 / told.rate_hz
        self.substeps = sec.substeps
        self.h = self.tick_s / self.substeps
        names = told.wire_names
        self._imu_wires = (names.index(told.wire_imus[0]), names.index(told.wire_imus[1]))

        # Geometry: anchors (wall frame) and attachments relative to the TRUE COM.
        self.com_offset = truth.com_offset_m.copy()
        self._com_offset_xy = (float(self.com_offset[0]), float(self.com_offset[1]))
        b = told.attachments_m[:, :2] - truth.com_offset_m
        self._geo = np.vstack([b[:, 0], b[:, 1], told.anchors_m[:, 0], told.anchors_m[:, 1], told.anchors_m[:, 2],
                               told.com_standoff_m + told.attachments_m[:, 2]]).astype(np.float64)
        self.ea = sec.wire_ea_n

        # Winches: motor speed = line speed * G / r; line pull = eta * G * Kt * i / r.
        g, r, eta = told.gear_ratio, told.drum_radius_m, sec.gear_efficiency
        res = np.asarray(truth.resistance_ohm, dtype=np.float64)
        kt = np.asarray(truth.kt_nm_per_a, dtype=np.float64)
        decay = np.exp(-self.h * res / sec.motor_inductance_h)       # armature current over one step
        self._winch = np.vstack([res, kt, eta * g * kt / r, np.asarray(truth.friction_n, dtype=np.float64), decay])
        line_mass = sec.rotor_inertia_kg_m2 * (g / r) ** 2          # rotor inertia referred to the line (kg)
        self._consts = np.array([self.h, sec.wire_ea_n, sec.wire_damping_s, told.friction_coefficient,
                                 sec.pad_radius_m, truth.mass_kg, truth.inertia_kg_m2, g / r, sec.payout_drag_fraction,
                                 line_mass, told.max_current_a, GRAVITY_M_S2])
        self._imax = told.max_current_a
        self._gr = g / r
        self.supply_v = told.supply_v
        self.pwm_steps = float(told.duty_max + 1)
        self._volt_per_step = self.supply_v / self.pwm_steps
        self.duty_max = told.duty_max

        self._broken = np.zeros(N_WIRES, dtype=np.uint8)
        self._short = np.zeros(N_WIRES)                 # lead short resistance (ohm) per motor, 0 = none
        self._any_short = False
        self._volts = np.zeros(N_WIRES)                 # bridge output of the last tick (V)
        self.tick = 0
        self._frame = np.zeros(8)                       # _kernel's frame layout
        self._frame[_k.STICKING] = 1.0
        self._wires = np.zeros((4, N_WIRES))            # _kernel's wire layout
        self._wires[_k.L0] = 1.0
        self._accel_sum = np.zeros(2)
        if start_pose is None:
            start_pose = (float(sec.start_m[0]), float(sec.start_m[1]), math.radians(sec.start_rotation_deg))
        self.rigged_tension_n = self.rig_at(start_pose, sec.start_tension_n)

    # Per-winch truth by name (rows of the kernel's winch table).
    _res = property(lambda self: self._winch[_k.RES])
    _kt = property(lambda self: self._winch[_k.KT])
    _ppa = property(lambda self: self._winch[_k.PULL_PER_A])
    _fric = property(lambda self: self._winch[_k.FRICTION])

    @property
    def mass(self) -> float:
        """The frame's true mass (kg); a test may change it."""
        return float(self._consts[_k.MASS])

    @mass.setter
    def mass(self, kg: float) -> None:
        self._consts[_k.MASS] = kg

    # ---- set-up -------------------------------------------------------------------------
    @property
    def theta(self) -> float:
        return float(self._frame[_k.THETA])

    @property
    def pc(self) -> tuple[float, float]:
        """Where the true COM is (wall frame, m)."""
        return float(self._frame[_k.PCX]), float(self._frame[_k.PCY])

    def wire_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wire lengths (5,) m, unit directions attachment -> anchor (5, 3), and COM -> attachment (5, 2)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        bx, by = self._geo[0], self._geo[1]
        rb = np.stack([c * bx - s * by, s * bx + c * by], axis=1)
        anchors = self._geo[2:5].T
        d = anchors - np.column_stack([np.array(self.pc) + rb, self._geo[5]])
        ell = np.sqrt(np.einsum("ij,ij->i", d, d))
        return ell, d / ell[:, None], rb

    def rig_at(self, pose: tuple[float, float, float], pretension_n: float) -> np.ndarray:
        """Rig the frame at `pose` (origin x, y m, theta rad): wire lengths for a static split.

        The split is the plant's own bounded least squares (closest to the
        rigger's pre-tension with the wrench balanced), then the frame settles
        for 0.5 s with the brakes on. Returns the rigged tensions (N).
        """
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        ox, oy = self.com_offset
        self._frame[[_k.PCX, _k.PCY, _k.THETA]] = x + c * ox - s * oy, y + s * ox + c * oy, th
        self._frame[[_k.VX, _k.VY, _k.OMEGA]] = 0.0
        self._wires[[_k.S, _k.I]] = 0.0
        ell, u, rb = self.wire_geometry()
        told = self.params.told
        moment = rb[:, 0] * u[:, 1] - rb[:, 1] * u[:, 0]
        a = np.vstack([u[:, 0], u[:, 1], moment])
        wrench = np.array([0.0, self.mass * GRAVITY_M_S2, 0.0])
        weight = 1e3
        lhs = np.vstack([weight * a, np.eye(N_WIRES)])
        rhs = np.concatenate([weight * wrench, np.full(N_WIRES, pretension_n)])
        tension = lsq_linear(lhs, rhs, bounds=(told.tension_min_n, told.tension_max_n)).x
        self._wires[_k.L0] = self.ea * ell / (self.ea + tension)
        hold = np.zeros(N_WIRES, dtype=np.uint8)
        for _ in range(int(round(0.5 / self.tick_s))):
            self.advance(hold, hold)
        self.tick = 0
        return tension

    # ---- faults the scenarios inject -------------------------------------------------------
    def break_wire(self, k: int) -> None:
        """Wire k snaps: it carries no tension from now on."""
        self._broken[k] = 1

    def stick_sensor(self, k: int, raw: int) -> None:
        """Current sensor k's ADC reading freezes at `raw` counts (e.g. 0 or 4095: a rail)."""
        self.current_sensors.stuck[k] = int(raw)

    def unstick_sensor(self, k: int) -> None:
        """Current sensor k reads the current again (the loose connector pushed home)."""
        self.current_sensors.stuck.pop(k, None)

    def short_leads(self, k: int, resistance_ohm: float) -> None:
        """Motor k's leads short together through resistance_ohm (a crushed cable): the H-bridge
        drives the short, the current sensor in its output sees V / R (up to the supply's limit),
        the motor gets nothing and its brake holds."""
        if not resistance_ohm > 0.0:
            raise ValueError(f"short resistance must be > 0, got {resistance_ohm}")
        self._short[k] = float(resistance_ohm)
        self._any_short = True

    # ---- the firmware's view ----------------------------------------------------------------
    def advance(self, duty: np.ndarray, direction: np.ndarray) -> None:
        """Apply the firmware's H-bridge outputs (duty 0..duty_max, dir 1 = reel in) for one tick."""
        _k.advance(self._frame, self._wires, self._accel_sum, self._geo, self._winch, self._short, self._broken,
                   np.asarray(duty), np.asarray(direction), self._volts, self._volt_per_step, self.duty_max,
                   self._consts, self.substeps)
        self.tick += 1

    def sense(self) -> tuple[np.ndarray, np.ndarray]:
        """Raw ADC counts (5,) uint16 and accelerometer vectors (3, 3) float32 in g, now."""
        raw = self.current_sensors.read(self.sensed_current())
        return raw, self.imus.read(self._frame, self._geo, self._imu_wires, self._accel_sum, self.tick_s)

    def tensions(self) -> tuple[float, ...]:
        """True wire tensions (N) after the last step."""
        return tuple(self._wires[_k.TENSION].tolist())

    def sensed_current(self) -> np.ndarray:
        """What each current sensor (in the H-bridge output) carries now, A: the armature current,
        or for shorted leads the short's V / R, limited by the supply."""
        if not self._any_short:
            return self._wires[_k.I]
        shorted = self._short > 0.0
        via_short = np.clip(self._volts / np.where(shorted, self._short, 1.0), -self._imax, self._imax)
        return np.where(shorted, via_short, self._wires[_k.I])

    def origin(self) -> np.ndarray:
        """Pose (x m, y m, theta rad) of the frame origin, the point the planner calls the COM."""
        return np.array(self.origin_tuple())

    def origin_tuple(self) -> tuple[float, float, float]:
        """origin() as Python floats (the virtual rig's trace takes one every tick)."""
        pcx, pcy, th = self._frame[:3].tolist()
        c, s = math.cos(th), math.sin(th)
        ox, oy = self._com_offset_xy
        return (pcx - (c * ox - s * oy), pcy - (s * ox + c * oy), th)

    def state(self) -> PlantState:
        p = self.origin()
        return PlantState(tick=self.tick, x_m=float(p[0]), y_m=float(p[1]), theta_rad=float(p[2]),
                          vx_m_s=float(self._frame[_k.VX]), vy_m_s=float(self._frame[_k.VY]),
                          omega_rad_s=float(self._frame[_k.OMEGA]),
                          tension_n=self._wires[_k.TENSION].copy(), current_a=self._wires[_k.I].copy(),
                          line_speed_m_s=self._wires[_k.S].copy(), unstretched_m=self._wires[_k.L0].copy(),
                          normal_force_n=float(self._frame[_k.NORMAL]), sticking=bool(self._frame[_k.STICKING]))
