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
from hil.plant.sensors import CurrentSensors, Imus, frame_sensor_axes, wire_sensor_axes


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


def _inverse3(a: tuple[tuple[float, float, float], ...]) -> tuple[tuple[float, float, float], ...]:
    """Inverse of a 3x3 matrix by cofactors (the system matrix is symmetric positive definite)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    inv = 1.0 / det
    return ((c00 * inv, (a02 * a21 - a01 * a22) * inv, (a01 * a12 - a02 * a11) * inv),
            (c01 * inv, (a00 * a22 - a02 * a20) * inv, (a02 * a10 - a00 * a12) * inv),
            (c02 * inv, (a01 * a20 - a00 * a21) * inv, (a00 * a11 - a01 * a10) * inv))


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
        b = told.attachments_m[:, :2] - truth.com_offset_m
        self._bx, self._by = [float(v) for v in b[:, 0]], [float(v) for v in b[:, 1]]
        self._ax, self._ay, self._az = ([float(v) for v in told.anchors_m[:, k]] for k in range(3))
        self._zatt = [float(v) for v in told.com_standoff_m + told.attachments_m[:, 2]]
        self.mass = truth.mass_kg
        self.inertia = truth.inertia_kg_m2
        self.mu = told.friction_coefficient
        self.pad_r = sec.pad_radius_m
        self.ea = sec.wire_ea_n
        self.damp_s = sec.wire_damping_s

        # Winches: motor speed = line speed * G / r; line pull = eta * G * Kt * i / r.
        g, r, eta = told.gear_ratio, told.drum_radius_m, sec.gear_efficiency
        self._gr = g / r
        self._kt = [float(v) for v in truth.kt_nm_per_a]
        self._ppa = [eta * g * float(v) / r for v in truth.kt_nm_per_a]
        self._fric = [float(v) for v in truth.friction_n]
        self._drag = sec.payout_drag_fraction
        self._line_mass = sec.rotor_inertia_kg_m2 * (g / r) ** 2     # rotor inertia referred to the line (kg)
        self._res = [float(v) for v in truth.resistance_ohm]
        self.inductance = sec.motor_inductance_h
        self.supply_v = told.supply_v
        self.pwm_steps = float(told.duty_max + 1)
        self.duty_max = told.duty_max
        self._imax = told.max_current_a
        self._update_electrical()

        self._broken = [False] * N_WIRES
        self._short: list[float | None] = [None] * N_WIRES   # lead short resistance (ohm) per motor
        self._volts = [0.0] * N_WIRES                          # bridge output of the last tick (V)
        self.tick = 0
        self.pc = [0.0, 0.0]
        self.theta = 0.0
        self.v = [0.0, 0.0, 0.0]
        self._s = [0.0] * N_WIRES
        self._i = [0.0] * N_WIRES
        self._l0 = [1.0] * N_WIRES
        self._tension_list = [0.0] * N_WIRES
        self._accel_sum = [0.0, 0.0]
        self._accel = np.zeros(2)
        self._last_normal = 0.0
        self._sticking = True
        if start_pose is None:
            start_pose = (float(sec.start_m[0]), float(sec.start_m[1]), math.radians(sec.start_rotation_deg))
        self.rigged_tension_n = self.rig_at(start_pose, sec.start_tension_n)

    # ---- set-up -------------------------------------------------------------------------
    def _update_electrical(self) -> None:
        self._decay = [math.exp(-self.h * rr / self.inductance) for rr in self._res]

    def wire_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wire lengths (5,) m, unit directions attachment -> anchor (5, 3), and COM -> attachment (5, 2)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        bx, by = np.array(self._bx), np.array(self._by)
        rb = np.stack([c * bx - s * by, s * bx + c * by], axis=1)
        anchors = np.column_stack([self._ax, self._ay, self._az])
        d = anchors - np.column_stack([np.array(self.pc) + rb, self._zatt])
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
        self.theta = th
        self.pc = [x + c * ox - s * oy, y + s * ox + c * oy]
        self.v = [0.0, 0.0, 0.0]
        self._s = [0.0] * N_WIRES
        self._i = [0.0] * N_WIRES
        ell, u, rb = self.wire_geometry()
        told = self.params.told
        moment = rb[:, 0] * u[:, 1] - rb[:, 1] * u[:, 0]
        a = np.vstack([u[:, 0], u[:, 1], moment])
        wrench = np.array([0.0, self.mass * GRAVITY_M_S2, 0.0])
        weight = 1e3
        lhs = np.vstack([weight * a, np.eye(N_WIRES)])
        rhs = np.concatenate([weight * wrench, np.full(N_WIRES, pretension_n)])
        tension = lsq_linear(lhs, rhs, bounds=(told.tension_min_n, told.tension_max_n)).x
        self._l0 = [float(v) for v in self.ea * ell / (self.ea + tension)]
        hold = np.zeros(N_WIRES, dtype=np.uint8)
        for _ in range(int(round(0.5 / self.tick_s))):
            self.advance(hold, hold)
        self.tick = 0
        return tension

    # ---- faults the scenarios inject -------------------------------------------------------
    def break_wire(self, k: int) -> None:
        """Wire k snaps: it carries no tension from now on."""
        self._broken[k] = True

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

    # ---- physics ------------------------------------------------------------------------
    def _substep(self, volts: list[float]) -> None:
        # Scalar Python over the five wires: ~4x faster than numpy on arrays this small,
        # and the plant's cost sets the lock-step speed of the whole virtual rig.
        h = self.h
        th = self.theta
        c, sn = math.cos(th), math.sin(th)
        pcx, pcy = self.pc[0], self.pc[1]
        vx, vy, om = self.v[0], self.v[1], self.v[2]
        ea, damp_s, mu = self.ea, self.damp_s, self.mu
        s_all, i_all, l0_all = self._s, self._i, self._l0
        fx_t = fy_t = mz_t = normal = 0.0
        kxx_t = kxy_t = kyy_t = k0_t = k1_t = k2_t = 0.0
        cxx_t = cxy_t = cyy_t = c0_t = c1_t = c2_t = 0.0
        geo_rot = 0.0
        tensions = self._tension_list
        for w in range(5):
            bx, by = self._bx[w], self._by[w]
            rx = c * bx - sn * by
            ry = sn * bx + c * by
            dx = self._ax[w] - pcx - rx
            dy = self._ay[w] - pcy - ry
            dz = self._az[w] - self._zatt[w]
            ell = math.sqrt(dx * dx + dy * dy + dz * dz)
            ux, uy, uz = dx / ell, dy / ell, dz / ell
            ell_dot = -(ux * (vx - om * ry) + uy * (vy + om * rx))

            # Armature current, exact over h with the speed frozen.
            s = s_all[w]
            r_arm = self._res[w]
            v_motor = volts[w] if self._short[w] is None else 0.0      # a lead short bypasses it
            i_ss = (v_motor - self._kt[w] * s * self._gr) / r_arm
            i = i_ss + (i_all[w] - i_ss) * self._decay[w]
            i = self._imax if i > self._imax else (-self._imax if i < -self._imax else i)
            i_all[w] = i

            # Drum with the self-locking rule (tension alone never turns it).
            l0 = l0_all[w]
            broken = self._broken[w]
            stretch = ell - l0
            k_ax = ea / l0
            t = k_ax * (stretch + damp_s * (ell_dot + s)) if (stretch > 0.0 and not broken) else 0.0
            t = t if t > 0.0 else 0.0
            pull = self._ppa[w] * i
            resist_in = t + self._fric[w]
            resist_out = self._fric[w] + self._drag * t
            if s > 0.0:
                acc = pull - resist_in
            elif s < 0.0:
                acc = pull + resist_out
            elif pull > resist_in:
                acc = pull - resist_in
            elif pull < -resist_out:
                acc = pull + resist_out
            else:
                acc = 0.0
            s_new = s + h * acc / self._line_mass
            if (s > 0.0 and s_new < 0.0) or (s < 0.0 and s_new > 0.0):
                s_new = 0.0
            s_all[w] = s_new
            l0 -= h * s_new
            l0_all[w] = l0

            # Tension with the new length; stiffness and damping of the taut wire for the frame.
            stretch = ell - l0
            k_ax = ea / l0
            t = k_ax * (stretch + damp_s * (ell_dot + s_new)) if (stretch > 0.0 and not broken) else 0.0
            tensions[w] = t if t > 0.0 else 0.0
            if t <= 0.0:
                continue
            fx, fy = t * ux, t * uy
            fx_t += fx
            fy_t += fy
            mz_t += rx * fy - ry * fx
            normal += t * abs(uz)
            geo_rot += rx * fx + ry * fy
            geo = t / ell
            # Wire stiffness k u u^T + (T/l)(I - u u^T) and damping c u u^T (2x2), mapped to
            # (x, y, theta) by J = [[1, 0, -ry], [0, 1, rx]]: J^T u u^T J and J^T J terms.
            pxx, pxy, pyy = ux * ux, ux * uy, uy * uy
            p0 = -pxx * ry + pxy * rx
            p1 = -pxy * ry + pyy * rx
            p2 = pxx * ry * ry - 2.0 * pxy * rx * ry + pyy * rx * rx
            wk, cd = k_ax - geo, k_ax * damp_s
            kxx_t += wk * pxx + geo
            kxy_t += wk * pxy
            kyy_t += wk * pyy + geo
            k0_t += wk * p0 - geo * ry
            k1_t += wk * p1 + geo * rx
            k2_t += wk * p2 + geo * (rx * rx + ry * ry)
            cxx_t += cd * pxx
            cxy_t += cd * pxy
            cyy_t += cd * pyy
            c0_t += cd * p0
            c1_t += cd * p1
            c2_t += cd * p2

        # Frame: (M + hC + h^2 K) v' = (M + hC) v + h F, then wall friction.
        m, inertia = self.mass, self.inertia
        h2 = h * h
        mhc = ((m + h * cxx_t, h * cxy_t, h * c0_t),
               (h * cxy_t, m + h * cyy_t, h * c1_t),
               (h * c0_t, h * c1_t, inertia + h * c2_t))
        a_mat = ((mhc[0][0] + h2 * kxx_t, mhc[0][1] + h2 * kxy_t, mhc[0][2] + h2 * k0_t),
                 (mhc[1][0] + h2 * kxy_t, mhc[1][1] + h2 * kyy_t, mhc[1][2] + h2 * k1_t),
                 (mhc[2][0] + h2 * k0_t, mhc[2][1] + h2 * k1_t, mhc[2][2] + h2 * (k2_t + geo_rot)))
        force = (fx_t, fy_t - m * GRAVITY_M_S2, mz_t)
        rhs = tuple(mhc[r][0] * vx + mhc[r][1] * vy + mhc[r][2] * om + h * force[r] for r in range(3))
        inv = _inverse3(a_mat)
        v_free = [inv[r][0] * rhs[0] + inv[r][1] * rhs[1] + inv[r][2] * rhs[2] for r in range(3)]

        cap = h * mu * normal
        imp = [a_mat[r][0] * v_free[0] + a_mat[r][1] * v_free[1] + a_mat[r][2] * v_free[2] for r in range(3)]
        pad = self.pad_r
        if math.sqrt(imp[0] * imp[0] + imp[1] * imp[1] + (imp[2] / pad) ** 2) <= cap:
            v_new = [0.0, 0.0, 0.0]          # static friction can stop the frame within this step
            self._sticking = True
        else:
            wn = math.sqrt(v_free[0] ** 2 + v_free[1] ** 2 + (pad * v_free[2]) ** 2)
            fr = (-cap * v_free[0] / wn, -cap * v_free[1] / wn, -cap * pad * pad * v_free[2] / wn)
            v_new = [v_free[r] + inv[r][0] * fr[0] + inv[r][1] * fr[1] + inv[r][2] * fr[2] for r in range(3)]
            self._sticking = False
        self._accel_sum[0] += v_new[0] - vx
        self._accel_sum[1] += v_new[1] - vy
        self.v = v_new
        self.pc = [pcx + h * v_new[0], pcy + h * v_new[1]]
        self.theta = th + h * v_new[2]
        self._last_normal = normal

    # ---- the firmware's view ----------------------------------------------------------------
    def advance(self, duty: np.ndarray, direction: np.ndarray) -> None:
        """Apply the firmware's H-bridge outputs (duty 0..duty_max, dir 1 = reel in) for one tick."""
        scale = self.supply_v / self.pwm_steps
        dmax = self.duty_max
        volts = [scale * min(max(int(d), 0), dmax) * (1.0 if int(di) != 0 else -1.0)
                 for d, di in zip(duty, direction)]
        self._volts = volts
        self._accel_sum = [0.0, 0.0]
        for _ in range(self.substeps):
            self._substep(volts)
        self._accel = np.array(self._accel_sum) / self.tick_s
        self.tick += 1

    def sense(self) -> tuple[np.ndarray, np.ndarray]:
        """Raw ADC counts (5,) uint16 and accelerometer vectors (3, 3) float32 in g, now."""
        raw = self.current_sensors.read(self.sensed_current())
        c, s = math.cos(self.theta), math.sin(self.theta)
        axes = []
        for w in self._imu_wires:
            bx, by = self._bx[w], self._by[w]
            axes.append(wire_sensor_axes(self._ax[w] - self.pc[0] - (c * bx - s * by),
                                         self._ay[w] - self.pc[1] - (s * bx + c * by),
                                         self._az[w] - self._zatt[w]))
        axes.append(frame_sensor_axes(self.theta))
        accel = np.zeros((3, 3))
        accel[:, :2] = self._accel
        return raw, self.imus.read(np.array(axes), accel)

    def tensions(self) -> tuple[float, ...]:
        """True wire tensions (N) after the last step."""
        return tuple(self._tension_list)

    def sensed_current(self) -> list[float]:
        """What each current sensor (in the H-bridge output) carries now, A: the armature current,
        or for shorted leads the short's V / R, limited by the supply."""
        out = list(self._i)
        for k, r in enumerate(self._short):
            if r is not None:
                out[k] = max(-self._imax, min(self._imax, self._volts[k] / r))
        return out

    def origin(self) -> np.ndarray:
        """Pose (x m, y m, theta rad) of the frame origin, the point the planner calls the COM."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        ox, oy = self.com_offset
        return np.array([self.pc[0] - (c * ox - s * oy), self.pc[1] - (s * ox + c * oy), self.theta])

    def state(self) -> PlantState:
        p = self.origin()
        return PlantState(tick=self.tick, x_m=float(p[0]), y_m=float(p[1]), theta_rad=float(p[2]),
                          vx_m_s=self.v[0], vy_m_s=self.v[1], omega_rad_s=self.v[2],
                          tension_n=np.array(self._tension_list), current_a=np.array(self._i),
                          line_speed_m_s=np.array(self._s), unstretched_m=np.array(self._l0),
                          normal_force_n=self._last_normal, sticking=self._sticking)
