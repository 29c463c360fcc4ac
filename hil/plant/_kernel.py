"""The plant's per-tick arithmetic, compiled with numba (no fast-math: IEEE results, deterministic).

The plant's cost sets the lock-step speed of the whole virtual rig; as plain
Python the five-wire step took ~200 us a tick, compiled it takes a few. The
model itself is documented in hil/plant/model.py and hil/plant/sensors.py;
this module holds only the arithmetic of one tick, on flat arrays:

  frame  (8,)    pcx, pcy, theta, vx, vy, omega, normal force, sticking (0/1)
  wires  (4, 5)  line speed s, armature current i, unstretched length L0, tension
  geo    (6, 5)  attachment relative to the true COM bx, by; anchor ax, ay, az; attachment z
  winch  (5, 5)  armature resistance, Kt, line pull per amp, drum friction, current decay over h
                 (rows RES, KT, PULL_PER_A, FRICTION, DECAY)
  consts (12,)   h, EA, damping s, wall mu, pad radius, mass, inertia, G/r, pay-out drag share,
                 rotor inertia at the line, current limit, g

`cache=True` keeps the compiled code beside this file, so only the first run
on a machine compiles (a few seconds).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# consts indices
H, EA, DAMP_S, MU, PAD_R, MASS, INERTIA, GR, DRAG, LINE_MASS, IMAX, G = range(12)
PCX, PCY, THETA, VX, VY, OMEGA, NORMAL, STICKING = range(8)
S, I, L0, TENSION = range(4)
RES, KT, PULL_PER_A, FRICTION, DECAY = range(5)       # winch rows


@njit(cache=True)
def _substep(frame, wires, accel_sum, geo, winch, short_r, broken, volts, c):  # type: ignore[no-untyped-def]
    h = c[H]
    th = frame[THETA]
    cs, sn = math.cos(th), math.sin(th)
    pcx, pcy = frame[PCX], frame[PCY]
    vx, vy, om = frame[VX], frame[VY], frame[OMEGA]
    ea, damp_s = c[EA], c[DAMP_S]
    fx_t = fy_t = mz_t = normal = 0.0
    kxx_t = kxy_t = kyy_t = k0_t = k1_t = k2_t = 0.0
    cxx_t = cxy_t = cyy_t = c0_t = c1_t = c2_t = 0.0
    geo_rot = 0.0
    for w in range(5):
        bx, by = geo[0, w], geo[1, w]
        rx = cs * bx - sn * by
        ry = sn * bx + cs * by
        dx = geo[2, w] - pcx - rx
        dy = geo[3, w] - pcy - ry
        dz = geo[4, w] - geo[5, w]
        ell = math.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / ell, dy / ell, dz / ell
        ell_dot = -(ux * (vx - om * ry) + uy * (vy + om * rx))

        # Armature current, exact over h with the speed frozen.
        s = wires[S, w]
        v_motor = volts[w] if short_r[w] == 0.0 else 0.0          # a lead short bypasses it
        i_ss = (v_motor - winch[1, w] * s * c[GR]) / winch[0, w]
        i = i_ss + (wires[I, w] - i_ss) * winch[4, w]
        i = c[IMAX] if i > c[IMAX] else (-c[IMAX] if i < -c[IMAX] else i)
        wires[I, w] = i

        # Drum with the self-locking rule (tension alone never turns it).
        l0 = wires[L0, w]
        taut_ok = broken[w] == 0
        stretch = ell - l0
        k_ax = ea / l0
        t = k_ax * (stretch + damp_s * (ell_dot + s)) if (stretch > 0.0 and taut_ok) else 0.0
        t = t if t > 0.0 else 0.0
        pull = winch[2, w] * i
        resist_in = t + winch[3, w]
        resist_out = winch[3, w] + c[DRAG] * t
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
        s_new = s + h * acc / c[LINE_MASS]
        if (s > 0.0 and s_new < 0.0) or (s < 0.0 and s_new > 0.0):
            s_new = 0.0
        wires[S, w] = s_new
        l0 -= h * s_new
        wires[L0, w] = l0

        # Tension with the new length; stiffness and damping of the taut wire for the frame.
        stretch = ell - l0
        k_ax = ea / l0
        t = k_ax * (stretch + damp_s * (ell_dot + s_new)) if (stretch > 0.0 and taut_ok) else 0.0
        wires[TENSION, w] = t if t > 0.0 else 0.0
        if t <= 0.0:
            continue
        fx, fy = t * ux, t * uy
        fx_t += fx
        fy_t += fy
        mz_t += rx * fy - ry * fx
        normal += t * abs(uz)
        geo_rot += rx * fx + ry * fy
        gk = t / ell
        # Wire stiffness k u u^T + (T/l)(I - u u^T) and damping c u u^T (2x2), mapped to
        # (x, y, theta) by J = [[1, 0, -ry], [0, 1, rx]]: J^T u u^T J and J^T J terms.
        pxx, pxy, pyy = ux * ux, ux * uy, uy * uy
        p0 = -pxx * ry + pxy * rx
        p1 = -pxy * ry + pyy * rx
        p2 = pxx * ry * ry - 2.0 * pxy * rx * ry + pyy * rx * rx
        wk, cd = k_ax - gk, k_ax * damp_s
        kxx_t += wk * pxx + gk
        kxy_t += wk * pxy
        kyy_t += wk * pyy + gk
        k0_t += wk * p0 - gk * ry
        k1_t += wk * p1 + gk * rx
        k2_t += wk * p2 + gk * (rx * rx + ry * ry)
        cxx_t += cd * pxx
        cxy_t += cd * pxy
        cyy_t += cd * pyy
        c0_t += cd * p0
        c1_t += cd * p1
        c2_t += cd * p2

    # Frame: (M + hC + h^2 K) v' = (M + hC) v + h F, then wall friction.
    m, inertia = c[MASS], c[INERTIA]
    h2 = h * h
    mhc = np.empty((3, 3))
    mhc[0, 0], mhc[0, 1], mhc[0, 2] = m + h * cxx_t, h * cxy_t, h * c0_t
    mhc[1, 0], mhc[1, 1], mhc[1, 2] = h * cxy_t, m + h * cyy_t, h * c1_t
    mhc[2, 0], mhc[2, 1], mhc[2, 2] = h * c0_t, h * c1_t, inertia + h * c2_t
    a = np.empty((3, 3))
    a[0, 0], a[0, 1], a[0, 2] = mhc[0, 0] + h2 * kxx_t, mhc[0, 1] + h2 * kxy_t, mhc[0, 2] + h2 * k0_t
    a[1, 0], a[1, 1], a[1, 2] = mhc[1, 0] + h2 * kxy_t, mhc[1, 1] + h2 * kyy_t, mhc[1, 2] + h2 * k1_t
    a[2, 0], a[2, 1], a[2, 2] = mhc[2, 0] + h2 * k0_t, mhc[2, 1] + h2 * k1_t, mhc[2, 2] + h2 * (k2_t + geo_rot)
    force = (fx_t, fy_t - m * c[G], mz_t)
    rhs = np.empty(3)
    for r in range(3):
        rhs[r] = mhc[r, 0] * vx + mhc[r, 1] * vy + mhc[r, 2] * om + h * force[r]
    inv = _inverse3(a)
    v_free = np.empty(3)
    for r in range(3):
        v_free[r] = inv[r, 0] * rhs[0] + inv[r, 1] * rhs[1] + inv[r, 2] * rhs[2]

    cap = h * c[MU] * normal
    imp = np.empty(3)
    for r in range(3):
        imp[r] = a[r, 0] * v_free[0] + a[r, 1] * v_free[1] + a[r, 2] * v_free[2]
    pad = c[PAD_R]
    v_new = np.zeros(3)
    if math.sqrt(imp[0] * imp[0] + imp[1] * imp[1] + (imp[2] / pad) ** 2) <= cap:
        frame[STICKING] = 1.0             # static friction can stop the frame within this step
    else:
        wn = math.sqrt(v_free[0] ** 2 + v_free[1] ** 2 + (pad * v_free[2]) ** 2)
        fr = (-cap * v_free[0] / wn, -cap * v_free[1] / wn, -cap * pad * pad * v_free[2] / wn)
        for r in range(3):
            v_new[r] = v_free[r] + inv[r, 0] * fr[0] + inv[r, 1] * fr[1] + inv[r, 2] * fr[2]
        frame[STICKING] = 0.0
    accel_sum[0] += v_new[0] - vx
    accel_sum[1] += v_new[1] - vy
    frame[VX], frame[VY], frame[OMEGA] = v_new[0], v_new[1], v_new[2]
    frame[PCX] = pcx + h * v_new[0]
    frame[PCY] = pcy + h * v_new[1]
    frame[THETA] = th + h * v_new[2]
    frame[NORMAL] = normal


@njit(cache=True)
def _inverse3(a):  # type: ignore[no-untyped-def]
    """Inverse of a 3x3 matrix by cofactors (the system matrix is symmetric positive definite)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    inv_det = 1.0 / (a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02)
    out = np.empty((3, 3))
    out[0, 0] = c00 * inv_det
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv_det
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv_det
    out[1, 0] = c01 * inv_det
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv_det
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv_det
    out[2, 0] = c02 * inv_det
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv_det
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv_det
    return out


@njit(cache=True)
def advance(frame, wires, accel_sum, geo, winch, short_r, broken, duty, direction, volts, volt_per_step,  # type: ignore[no-untyped-def]
            duty_max, c, substeps):
    """One tick of `substeps` steps of h with the bridge outputs duty (0..duty_max) and direction
    (1 = reel in); volts gets the bridge voltages, accel_sum the tick's summed velocity change."""
    for w in range(5):
        steps = min(max(float(duty[w]), 0.0), float(duty_max))
        volts[w] = volt_per_step * steps * (1.0 if direction[w] != 0 else -1.0)
    accel_sum[0] = 0.0
    accel_sum[1] = 0.0
    for _ in range(substeps):
        _substep(frame, wires, accel_sum, geo, winch, short_r, broken, volts, c)


@njit(cache=True)
def softplus1(x: float) -> float:
    """log(1 + e^x) without overflow."""
    return x + math.log1p(math.exp(-x)) if x > 0.0 else math.log1p(math.exp(x))


@njit(cache=True)
def adc_transfer(v: float, v_lo: float, v_hi: float, w_lo: float, w_hi: float, scale: float,
                 full: float) -> float:
    """Noise-free ADC transfer (float counts) of one channel for a pin voltage v (V)."""
    cnt = scale * (w_lo * softplus1((v - v_lo) / w_lo) - w_hi * softplus1((v - v_hi) / w_hi))
    return 0.0 if cnt < 0.0 else (full if cnt > full else cnt)


@njit(cache=True)
def adc_read(current_a, noise_counts, draws, v_lo, v_hi, w_lo, w_hi, scale, full, offset, v_per_a, supply,  # type: ignore[no-untyped-def]
             stuck, raw):
    """Raw counts into raw (uint16, (5,)) for the five currents (A) with noise_counts x draws
    (standard normal, (5,)) of noise; stuck[ch] >= 0 replaces a reading. The caller allocates
    raw: an array this kernel allocated and returned would be boxed at every call, and numba's
    boxing unpickles its dtype each time (a Python call a read)."""
    for ch in range(5):
        v = 0.5 * supply + offset[ch] + v_per_a * current_a[ch]
        v = 0.0 if v < 0.0 else (supply if v > supply else v)
        cnt = np.rint(adc_transfer(v, v_lo[ch], v_hi[ch], w_lo, w_hi, scale[ch], full) + noise_counts * draws[ch])
        if stuck[ch] >= 0:
            raw[ch] = stuck[ch]
        else:
            raw[ch] = 0 if cnt < 0.0 else (int(full) if cnt > full else int(cnt))


@njit(cache=True)
def wire_sensor_axes(dx: float, dy: float, dz: float):  # type: ignore[no-untyped-def]
    """Nominal axes (rows x, y, z, wall frame) of an IMU riding on a wire along (dx, dy, dz).

    x along the wire towards its anchor; z the wall normal made orthogonal to
    x (out of the wall); y = z cross x completes the right-handed frame.
    """
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    x0, x1, x2 = dx / n, dy / n, dz / n
    zn = math.sqrt(1.0 - x2 * x2)
    z0, z1, z2 = -x2 * x0 / zn, -x2 * x1 / zn, (1.0 - x2 * x2) / zn
    out = np.empty((3, 3))
    out[0, 0], out[0, 1], out[0, 2] = x0, x1, x2
    out[1, 0], out[1, 1], out[1, 2] = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
    out[2, 0], out[2, 1], out[2, 2] = z0, z1, z2
    return out


@njit(cache=True)
def frame_sensor_axes(theta: float):  # type: ignore[no-untyped-def]
    """Nominal axes (rows, wall frame) of the frame-centre IMU: the frame's x, y and the wall normal."""
    c, s = math.cos(theta), math.sin(theta)
    out = np.zeros((3, 3))
    out[0, 0], out[0, 1] = c, s
    out[1, 0], out[1, 1] = -s, c
    out[2, 2] = 1.0
    return out


@njit(cache=True)
def imu_read(frame, geo, wire_a, wire_b, accel_sum, tick_s, mount, bias, noise_g, draws, g, out):  # type: ignore[no-untyped-def]
    """Accelerometer vectors into out ((3, 3) float32, in g): IMUs on wires wire_a, wire_b and at
    the frame centre, reading the tick's mean acceleration (accel_sum / tick_s) plus gravity in
    their mounted axes, plus bias and noise_g x draws (standard normal, (9,), row by row). The
    caller allocates out (as adc_read's raw)."""
    c, s = math.cos(frame[THETA]), math.sin(frame[THETA])
    axes = np.empty((3, 3, 3))
    for k, w in enumerate((wire_a, wire_b)):
        bx, by = geo[0, w], geo[1, w]
        axes[k] = wire_sensor_axes(geo[2, w] - frame[PCX] - (c * bx - s * by),
                                   geo[3, w] - frame[PCY] - (s * bx + c * by), geo[4, w] - geo[5, w])
    axes[2] = frame_sensor_axes(frame[THETA])
    specific = np.array([accel_sum[0] / tick_s / g, (accel_sum[1] / tick_s + g) / g, 0.0])
    for k in range(3):
        for i in range(3):
            acc = 0.0
            for j in range(3):
                row = 0.0
                for m in range(3):
                    row += mount[k, i, m] * axes[k, m, j]
                acc += row * specific[j]
            out[k, i] = acc + bias[k, i] + noise_g * draws[3 * k + i]
