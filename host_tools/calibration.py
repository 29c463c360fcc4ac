"""Per-winch armature resistance R and back-EMF constant Ke, measured over the link.

`python -m host_tools calibrate` (host_tools/__main__.py, docs/operator.md "calibrate").
The motor's electrical equation at the drum, averaged over the current filter's window,

    V = R * I + V0 + Ke * omega,    V = duty * direction * supply / (duty_max + 1),
                                    omega = line speed (reel in +) * gear_ratio / drum radius,

is linear in R, V0 (the current sensor's zero error times R) and Ke, and it holds for any
load. So the procedure needs only what every controller reports (duty, direction, the
filtered current) and the pose estimate, on the hanging frame:

1. Stall: every wire's set-point is stepped DOWN from its static hold tension through
   STALL_LEVELS. A self-locking drum whose motor pulls less than the wire's tension holds
   still (omega = 0), so each level gives V = R * I + V0 per winch, with the frame locked by
   all five brakes: it cannot move and no tension rises. A line through the levels gives R
   and V0; its residual says whether the drums really stood still.
2. Motion: small closed-loop moves out and back (up, down, sideways, back). Over a move from
   rest to rest the integral of V - R * I - V0 is Ke times the drum's travel, and the drum's
   travel is the change of the wire's length between the two rests (kinematics of the pose
   estimate; a wire that went slack on the way is taut again after the hold at the end, so
   slack does not bias it). Each move gives one equation per wire; their least squares is
   Ke, and their spread says how far to trust it.

The fit is checked (residuals, ranges, number of equations) before anything is written;
`write_winch_calibration` then replaces only the rig file's [winch_calibration] section
(tomlkit keeps every other line and comment).
"""
from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
from numpy.typing import NDArray

from .config import RigConfig, RigConfigError, load_rig_config
from .kinematics import wire_lengths
from .link import Reason, State, Telemetry
from .planner import solve_points

if TYPE_CHECKING:
    from .loop import ClosedLoop

F64 = NDArray[np.float64]

# Stall levels: shares of each wire's static hold tension, then of the controller's slack-check
# arming force (faults.slack_force_n). Only downward steps after the first (the hold itself): a
# drum then never reels in, so the frame stays where it is. A level whose current would sit
# near the slack threshold while the check is armed (the controller restarts such a loop at its
# ceiling: a wire that "pulls nothing") is moved just below the arming force.
HOLD_LEVELS = (1.0, 0.75, 0.55)
UNARMED_LEVELS = (0.9, 0.6, 0.35, 0.1)
SLACK_MARGIN_A = 1.0            # an armed level's current stays this far above faults.slack_current_a
STALL_SETTLE_TICKS = 150        # > the current filter's window (100): the reading is of this level
STALL_MEASURE_TICKS = 200       # then this many ticks are averaged
STALL_MAX_MOTION_M = 0.005      # the frame moved more than this after the first level: not stalled
# Checks of the fit (a bad one writes nothing).
RESISTANCE_RESIDUAL_MAX_V = 0.03   # rms of a winch's stall points about its line (duty step: 0.047 V)
MIN_CURRENT_SPAN_A = 2.0           # the stall levels must spread a winch's current this much
OFFSET_MAX_V = 0.25                # |V0|: a current sensor's zero error of ~1.5 A at 0.16 ohm
RANGE_FACTOR = 3.0                 # R and Ke within [told / 3, told * 3]
MIN_DRUM_TRAVEL_M = 0.02           # a move gives a wire an equation if its length changed this much
MIN_EQUATIONS = 2                  # equations (moves) per winch for Ke
BACK_EMF_SPREAD_MAX = 0.08         # rms of the per-move Ke about the fit, relative to it
MOVE_HOLD_S = 4.0                  # hold after each move: slack is reeled in, the rest is long enough
MOVE_TIMEOUT_S = 180.0
DIRECTIONS = ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))   # first-choice out-and-back moves


class CalibrationError(RuntimeError):
    """The measurement or its fit is not good enough: one line saying which winch and why."""


@dataclass(frozen=True)
class ResistanceFit:
    resistance_ohm: F64       # (5,)
    offset_v: F64             # (5,) V0
    residual_v: F64           # (5,) rms of the points about the line
    current_span_a: F64       # (5,) largest minus smallest stall current


@dataclass(frozen=True)
class BackEmfFit:
    back_emf_v_s_per_rad: F64  # (5,)
    spread: F64                # (5,) rms of the per-move Ke about the fit, relative (NaN: < 2 moves)
    equations: NDArray[np.int64]  # (5,) moves that gave the winch an equation


@dataclass
class CalibrationResult:
    resistance: ResistanceFit
    back_emf: BackEmfFit
    stall_points: list[tuple[F64, F64]] = field(default_factory=list)   # (V (5,), I (5,)) per level
    segments: list[tuple[F64, F64]] = field(default_factory=list)       # (volt-seconds (5,), drum rad (5,))

    def as_dict(self) -> dict[str, list[float] | list[int]]:
        return {"resistance_ohm": [float(v) for v in self.resistance.resistance_ohm],
                "back_emf_v_s_per_rad": [float(v) for v in self.back_emf.back_emf_v_s_per_rad],
                "offset_v": [float(v) for v in self.resistance.offset_v],
                "resistance_residual_v": [float(v) for v in self.resistance.residual_v],
                "back_emf_spread": [float(v) for v in self.back_emf.spread],
                "back_emf_equations": [int(v) for v in self.back_emf.equations]}


def volts(cfg: RigConfig, t: Telemetry) -> F64:
    """Bridge voltage per winch (V, + reels in) of one telemetry frame."""
    w = cfg.winch
    return np.asarray(t.duty, dtype=float) * np.asarray(t.direction, dtype=float) * (w.supply_v / (w.duty_max + 1))


def motor_rad_per_m(cfg: RigConfig) -> float:
    """Armature radians per metre of wire on the drum."""
    return cfg.winch.gear_ratio / (cfg.winch.drum_diameter_m / 2.0)


def fit_resistance(points: list[tuple[F64, F64]]) -> ResistanceFit:
    """Least-squares line V = R * I + V0 per winch through the stall points (V (5,), I (5,))."""
    v = np.array([p[0] for p in points], dtype=float)
    i = np.array([p[1] for p in points], dtype=float)
    if v.shape[0] < 3:
        raise CalibrationError(f"{v.shape[0]} stall level(s): a line through them needs at least 3")
    r, off, res = np.zeros(5), np.zeros(5), np.zeros(5)
    for m in range(5):
        a = np.column_stack([i[:, m], np.ones(len(i))])
        (r[m], off[m]), *_ = np.linalg.lstsq(a, v[:, m], rcond=None)
        res[m] = math.sqrt(float(np.mean((v[:, m] - a @ np.array([r[m], off[m]])) ** 2)))
    return ResistanceFit(r, off, res, i.max(axis=0) - i.min(axis=0))


def fit_back_emf(segments: list[tuple[F64, F64]], rad_per_m: float) -> BackEmfFit:
    """Ke per winch from moves (volt-seconds (5,), drum travel m (5,), + reeled in): the integral
    of V - R I - V0 over a move is Ke * rad_per_m * travel.

    A move gives a winch an equation when its drum moved at least MIN_DRUM_TRAVEL_M of wire;
    Ke is their least squares through the origin, the spread the rms of each move's own Ke
    about it, relative to it (NaN with fewer than two equations)."""
    ke, spread, count = np.full(5, np.nan), np.full(5, np.nan), np.zeros(5, dtype=np.int64)
    if not segments:
        return BackEmfFit(ke, spread, count)
    vs = np.array([s[0] for s in segments], dtype=float)
    rad = np.array([s[1] for s in segments], dtype=float) * rad_per_m
    for m in range(5):
        use = np.abs(rad[:, m]) >= MIN_DRUM_TRAVEL_M * rad_per_m
        count[m] = int(use.sum())
        if count[m] == 0:
            continue
        x, y = rad[use, m], vs[use, m]
        ke[m] = float(x @ y / (x @ x))
        if count[m] >= 2:
            spread[m] = math.sqrt(float(np.mean((y / x - ke[m]) ** 2))) / abs(ke[m])
    return BackEmfFit(ke, spread, count)


def check_fit(cfg: RigConfig, res: ResistanceFit, emf: BackEmfFit) -> None:
    """CalibrationError (one line, the first winch and check that fails) unless every winch's
    R and Ke are finite, positive, within RANGE_FACTOR of the told model, and their fits are
    tight enough to trust (residual, current span, offset, equations, spread)."""
    names = [w.name for w in cfg.wires]
    r_told, ke_told = cfg.winch.resistance_ohm, cfg.winch.back_emf_v_s_per_rad
    for m, name in enumerate(names):
        r, ke = float(res.resistance_ohm[m]), float(emf.back_emf_v_s_per_rad[m])
        if not res.current_span_a[m] >= MIN_CURRENT_SPAN_A:
            raise CalibrationError(f"{name}: the stall levels spread its current by only"
                                   f" {res.current_span_a[m]:.2f} A (need {MIN_CURRENT_SPAN_A:g} A)")
        _check_near_told(name, "resistance", r, r_told, "ohm")
        if not res.residual_v[m] <= RESISTANCE_RESIDUAL_MAX_V:
            raise CalibrationError(f"{name}: stall points {res.residual_v[m]:.3f} V rms off their line"
                                   f" (limit {RESISTANCE_RESIDUAL_MAX_V:g} V): the drum did not stand still")
        if not abs(res.offset_v[m]) <= OFFSET_MAX_V:
            raise CalibrationError(f"{name}: stall line offset {res.offset_v[m]:+.3f} V (limit"
                                   f" {OFFSET_MAX_V:g} V): current sensor zero error too large")
        if emf.equations[m] < MIN_EQUATIONS:
            raise CalibrationError(f"{name}: {int(emf.equations[m])} move(s) turned its drum by"
                                   f" {MIN_DRUM_TRAVEL_M * 1000:.0f} mm or more (need {MIN_EQUATIONS})")
        _check_near_told(name, "back-EMF", ke, ke_told, "V s/rad")
        if not emf.spread[m] <= BACK_EMF_SPREAD_MAX:
            raise CalibrationError(f"{name}: back-EMF of the moves spread {100 * emf.spread[m]:.1f} %"
                                   f" (limit {100 * BACK_EMF_SPREAD_MAX:g} %)")


def _check_near_told(name: str, what: str, value: float, told: float, unit: str) -> None:
    """CalibrationError unless value is finite and within RANGE_FACTOR of the told model's."""
    if not (math.isfinite(value) and told / RANGE_FACTOR <= value <= told * RANGE_FACTOR):
        raise CalibrationError(f"{name}: {what} {value:.4g} {unit} outside [{told / RANGE_FACTOR:.4g},"
                               f" {told * RANGE_FACTOR:.4g}] (told {told:.4g})")


def moving_mean(ticks: NDArray[np.int64], values: F64, window: int) -> F64:
    """Mean of each sample and those before it within `window` ticks (rows of values (n, k)):
    the controller's current filter applied to another signal, so the two line up (a linear
    relation between raw signals holds between their moving means)."""
    c = np.vstack([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    first = np.searchsorted(ticks, ticks - window + 1)
    idx = np.arange(len(ticks))
    return (c[idx + 1] - c[first]) / (idx + 1 - first)[:, None]


def segment_equation(cfg: RigConfig, tel: list[Telemetry], a: int, b: int, res: ResistanceFit,
                     rest_a: F64, rest_b: F64) -> tuple[F64, F64]:
    """One move's equation per winch: (integral over ticks [a, b) of the moving means of
    V - R I - V0 in V s, the drum's travel in m, + reeled in). rest_a / rest_b: mean pose over
    the filter window before a and before b (the frame at rest). The filtered current and the
    moving mean of V cover the same window, so the drum travel that matches their integral is
    the change of the wire length between those two rests."""
    w = cfg.control.filter_window
    tel = [t for t in tel if a - w <= t.tick < b]
    ticks = np.array([t.tick for t in tel], dtype=np.int64)
    if len(ticks) < 2 or ticks[0] > a - w + 2 * w // 10 or ticks[-1] < b - 2:
        raise CalibrationError(f"telemetry of ticks {a - w}..{b} incomplete ({len(ticks)} frames)")
    v = moving_mean(ticks, np.array([volts(cfg, t) for t in tel]), w)
    i = np.array([t.current_a for t in tel], dtype=float)
    inside = ticks >= a
    step = np.diff(np.concatenate([ticks, [b]]))[inside] * cfg.control.dt_s
    e = v[inside] - res.resistance_ohm * i[inside] - res.offset_v
    volt_s = (e * step[:, None]).sum(axis=0)
    travel = wire_lengths(cfg, rest_a) - wire_lengths(cfg, rest_b)
    return volt_s, travel


class _Recorder:
    """The pose estimates the procedure saw, by tick (the rests' mean poses come from here)."""

    def __init__(self) -> None:
        self.ticks: list[int] = []
        self.poses: list[F64] = []

    def __call__(self, est: object) -> None:
        self.ticks.append(int(est.tick))           # type: ignore[attr-defined]
        self.poses.append(np.asarray(est.pose, dtype=float).copy())   # type: ignore[attr-defined]

    def mean_pose(self, lo: int, hi: int) -> F64:
        sel = [p for t, p in zip(self.ticks, self.poses) if lo <= t < hi]
        if not sel:
            raise CalibrationError(f"no pose estimate between ticks {lo} and {hi}")
        return np.mean(sel, axis=0)


def _check_controller(tel: Telemetry | None, what: str) -> None:
    if tel is not None and (tel.state == State.FAULT or tel.fault_flags & 0x7FFF):
        from .operator import fault_names
        raise CalibrationError(f"{what}: controller {State(tel.state).name}, faults"
                               f" {', '.join(fault_names(tel.fault_flags)) or hex(tel.fault_flags)}")


def _hold_setpoints(loop: "ClosedLoop", setpoints: F64, ticks: int, record: _Recorder) -> None:
    """Streams constant set-points (N, (5,)) for `ticks`: a 100-point batch every half batch."""
    rig, cfg = loop.rig, loop.cfg
    n = cfg.control.batch_points
    end = rig.next_tick() + ticks
    batch = np.repeat(np.asarray(setpoints, dtype=np.float32)[None, :], n, axis=0)
    while rig.next_tick() < end:
        start = rig.next_tick() + cfg.planner.lead_ticks
        rec = rig.submit_batch(start, batch)
        reason = Reason.OK if rec.ack is None else rec.ack.reason
        if reason not in (Reason.OK, Reason.START_TICK_PAST):
            raise CalibrationError(f"stall stage: the controller refused a batch ({reason.name})")
        record(loop.estimate())
        rig.wait_until_tick(start + n // 2)
        _check_controller(rig.latest_telemetry(), "stall stage")


def _rest(loop: "ClosedLoop", seconds: float, record: _Recorder) -> None:
    """The closed loop's hold for `seconds`: slack is reeled in, the frame comes to rest."""
    end = loop.rig.next_tick() + int(round(seconds * loop.cfg.control.rate_hz))
    while loop.rig.next_tick() < end:
        record(loop.step())
    _check_controller(loop.rig.latest_telemetry(), "hold")


def stall_setpoints(cfg: RigConfig, hold_n: F64) -> list[F64]:
    """The stall stage's set-points (N, (5,) each), from the hold tensions hold_n down."""
    f = cfg.faults
    current = cfg.winch.stall_current_a + np.asarray(hold_n, dtype=float) / cfg.winch.k_tau_n_per_a
    below = UNARMED_LEVELS[0] * f.slack_force_n
    out = []
    for share in HOLD_LEVELS:
        sp = np.asarray(hold_n, dtype=float) * share
        i = cfg.winch.stall_current_a + sp / cfg.winch.k_tau_n_per_a
        near = (sp >= f.slack_force_n) & (i < f.slack_current_a + SLACK_MARGIN_A)
        out.append(np.where(near | (sp < below), np.minimum(sp, below), sp) if share < 1.0 else sp)
    out += [np.full(len(current), share * f.slack_force_n) for share in UNARMED_LEVELS]
    return out


def stall_stage(loop: "ClosedLoop", record: _Recorder, say: Callable[[str], None]) -> list[tuple[F64, F64]]:
    """The frame's hold tensions stepped down (stall_setpoints): (mean V (5,), mean filtered
    current (5,)) per level. CalibrationError if the frame moved (a drum was not still)."""
    rig, cfg = loop.rig, loop.cfg
    est = loop.estimate()
    hold = solve_points(cfg, est.pose)
    if not hold.feasible[0]:
        raise CalibrationError(f"the frame's pose {est.pose[0]:.3f}, {est.pose[1]:.3f} m cannot be held"
                               " with tensions in the rig file's limits: move it into the workspace first")
    levels = stall_setpoints(cfg, hold.tensions[0])
    points = []
    w = cfg.control.filter_window
    for k, setpoints in enumerate(levels):
        say(f"calibrate: stall {k + 1}/{len(levels)}, set-points {' '.join(f'{t:.0f}' for t in setpoints)} N")
        t0 = rig.next_tick()
        _hold_setpoints(loop, setpoints, STALL_SETTLE_TICKS + STALL_MEASURE_TICKS, record)
        tel = [t for t in rig.telemetry_since(t0 - w)]
        ticks = np.array([t.tick for t in tel], dtype=np.int64)
        v = moving_mean(ticks, np.array([volts(cfg, t) for t in tel]), w)
        i = np.array([t.current_a for t in tel], dtype=float)
        sel = ticks >= t0 + STALL_SETTLE_TICKS
        if not sel.any():
            raise CalibrationError(f"stall stage: no telemetry after tick {t0 + STALL_SETTLE_TICKS}")
        if any(d != 1 for t, s in zip(tel, sel) if s for d in t.direction):
            raise CalibrationError("stall stage: a winch was not driven to pull (direction) while its set-point was")
        points.append((v[sel].mean(axis=0), i[sel].mean(axis=0)))
        if k == 0:                    # the hold itself may take a wire up to its tension: from here on
            est = loop.estimate()     # nothing reels in
    moved = float(np.hypot(*(loop.estimate().pose[:2] - est.pose[:2])))
    if moved > STALL_MAX_MOTION_M:
        raise CalibrationError(f"stall stage: the frame moved {1000 * moved:.1f} mm (limit"
                               f" {1000 * STALL_MAX_MOTION_M:.0f} mm): the drums were not still")
    return points


def motion_stage(loop: "ClosedLoop", res: ResistanceFit, travel_m: float, record: _Recorder,
                 say: Callable[[str], None], pairs: int = 2) -> list[tuple[F64, F64]]:
    """Out-and-back moves of travel_m from where the frame is: one vertical pair and one
    horizontal (the first feasible of DIRECTIONS' two senses), each move an equation per
    winch (segment_equation). Ends where it started."""
    cfg, rig = loop.cfg, loop.rig
    w = cfg.control.filter_window
    _rest(loop, MOVE_HOLD_S, record)
    home = loop.estimate().pose.copy()
    segments = []
    axes = [(DIRECTIONS[0], DIRECTIONS[2]), (DIRECTIONS[1], DIRECTIONS[3])][:pairs]
    for senses in axes:
        for sense in senses:
            goal = home[:2] + travel_m * np.asarray(sense)
            a = rig.next_tick()
            say(f"calibrate: move to x {goal[0]:.3f} m, y {goal[1]:.3f} m")
            result = loop.move_to(float(goal[0]), float(goal[1]), float(home[2]), timeout_s=MOVE_TIMEOUT_S,
                                  on_step=record)
            if result.reached:
                break
            if result.ticks > 0 or result.faulted:
                raise CalibrationError(f"move to {goal[0]:.3f}, {goal[1]:.3f} m: {result.message}")
            say(f"calibrate: {result.message}; trying the other way")
        else:
            raise CalibrationError(f"no out-and-back move of {travel_m:.3f} m along this axis is feasible"
                                   f" from {home[0]:.3f}, {home[1]:.3f} m")
        _rest(loop, MOVE_HOLD_S, record)
        b = rig.next_tick()
        segments.append(segment_equation(cfg, rig.telemetry_since(a - w), a, b, res,
                                         record.mean_pose(a - w, a), record.mean_pose(b - w, b)))
        say(f"calibrate: move back to x {home[0]:.3f} m, y {home[1]:.3f} m")
        result = loop.move_to(float(home[0]), float(home[1]), float(home[2]), timeout_s=MOVE_TIMEOUT_S,
                              on_step=record)
        if not result.reached:
            raise CalibrationError(f"move back to {home[0]:.3f}, {home[1]:.3f} m: {result.message}")
        _rest(loop, MOVE_HOLD_S, record)
        a, b = b, rig.next_tick()
        segments.append(segment_equation(cfg, rig.telemetry_since(a - w), a, b, res,
                                         record.mean_pose(a - w, a), record.mean_pose(b - w, b)))
    return segments


def calibrate(loop: "ClosedLoop", travel_m: float = 0.15,
              say: Callable[[str], None] = lambda _line: None) -> CalibrationResult:
    """The whole procedure on a started loop (its IMUs calibrated): stall stage, R and V0,
    moves, Ke, checks. CalibrationError when a stage or a check fails (nothing is written)."""
    record = _Recorder()
    points = stall_stage(loop, record, say)
    res = fit_resistance(points)
    segments = motion_stage(loop, res, travel_m, record, say)
    emf = fit_back_emf(segments, motor_rad_per_m(loop.cfg))
    result = CalibrationResult(res, emf, points, segments)
    check_fit(loop.cfg, res, emf)
    return result


def write_winch_calibration(path: str | Path, resistance_ohm: F64, back_emf_v_s_per_rad: F64) -> None:
    """Sets the rig file's [winch_calibration] (both lists, 5 significant digits), keeping every
    other line and comment (tomlkit), and replaces the file only after the result loads as a
    rig file (host_tools.config); RigConfigError naming the file otherwise, the file unchanged."""
    import tomlkit

    path = Path(path)
    doc = tomlkit.parse(path.read_text())
    table = tomlkit.table()
    table.comment("measured by `python -m host_tools calibrate` (docs/operator.md)")
    for key, values in (("resistance_ohm", resistance_ohm), ("back_emf_v_s_per_rad", back_emf_v_s_per_rad)):
        arr = tomlkit.array()
        arr.extend(float(f"{float(v):.5g}") for v in values)
        table.add(key, arr)
    if "winch_calibration" in doc:
        old = doc["winch_calibration"]
        for key in ("resistance_ohm", "back_emf_v_s_per_rad"):
            old[key] = table[key]                   # type: ignore[index]
    else:
        doc.add(tomlkit.nl())
        doc.add("winch_calibration", table)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(tomlkit.dumps(doc))
        try:
            load_rig_config(tmp)                    # a file the tools cannot read is never written
        except RigConfigError as exc:
            raise RigConfigError(f"{path}: not written: {str(exc).replace(tmp, 'the result')}") from None
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
