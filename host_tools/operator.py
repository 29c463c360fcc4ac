"""The operator's commands against a live controller: move, status, hold, clear-faults.

`python -m host_tools move|status|hold|clear-faults --rig ADDRESS ...` (host_tools/__main__.py
parses the arguments; docs/operator.md is the manual). Each opens a Session, does its one
job and closes it. Exit status: 0 done (move: arrived), 1 refused or faulted (the reason is
printed), 2 bad input (one line, nothing sent), 130 interrupted (move: after the controller
acknowledged the safe-hold).
"""
from __future__ import annotations

import json
import math
import signal
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, TextIO

import numpy as np

from host_tools.cli import BadInput, check_reachable, finite
from host_tools.config import RigConfig
from host_tools.estimation import PoseEstimate
from host_tools.link import FaultBit, Reason, State, Telemetry
from host_tools.loop import ClosedLoop, ImuCalibration, MoveResult, PoseSource
from host_tools.session import RigError, Session, check_address, load_key

EXIT_OK, EXIT_REFUSED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
PROGRESS_EVERY_S = 2.0          # controller time between progress lines
OPERATOR_CAUSE = 0              # SAFE_HOLD cause code: the operator
MOTORS = ("M1", "M2", "M3", "M4", "M5")




def fault_names(flags: int) -> list[str]:
    """Telemetry fault flags in words: 'stuck sensor M3', 'link loss', ..."""
    out = []
    for base, what in ((FaultBit.OVERCURRENT_BASE, "over-current"), (FaultBit.STUCK_SENSOR_BASE, "stuck sensor"),
                       (FaultBit.SLACK_WIRE_BASE, "slack wire")):
        out += [f"{what} {MOTORS[m]}" for m in range(5) if flags >> (base + m) & 1]
    for bit, what in ((FaultBit.LINK_LOSS, "link loss"), (FaultBit.UNDERRUN, "underrun"),
                      (FaultBit.COMMANDED_HOLD, "commanded hold")):
        if flags & bit:
            out.append(what)
    return out


@dataclass
class Connection:
    """What every command needs before it opens the rig: checked up front (bad input: exit 2)."""

    address: str
    key: bytes
    rig_config: Path
    cfg: RigConfig


def prepare(address: str, key_file: str | None, rig_config: Path, cfg: RigConfig) -> Connection:
    """Checks the address form and reads the key; BadInput naming what is wrong."""
    try:
        check_address(address)
        key = load_key(key_file)
    except RigError as exc:
        raise BadInput(str(exc)) from None
    return Connection(address, key, rig_config, cfg)


def open_session(conn: Connection, configure: bool) -> Session:
    """The session (BadInput when nothing answers at the address: exit 2; RigError when the
    controller does not answer the link: exit 1). A move pushes the
    rig file's figures (configure); status, hold and clear-faults change no configuration."""
    check_reachable(conn.address)          # unreachable: bad input (exit 2), after the values were checked
    return Session.open(conn.address, key=conn.key, rig_config=conn.rig_config, configure=configure)


def _pose_text(pose: np.ndarray) -> str:
    return f"x {pose[0]:.3f} m, y {pose[1]:.3f} m, rotation {math.degrees(pose[2]):+.2f} deg"


def telemetry_dict(t: Telemetry) -> dict[str, Any]:
    return {"tick": t.tick, "state": State(t.state).name, "fault_flags": t.fault_flags,
            "faults": fault_names(t.fault_flags), "current_a": [round(float(c), 3) for c in t.current_a],
            "target_force_n": [round(float(f), 1) for f in t.target_force_n], "duty": list(t.duty),
            "batch_id": t.batch_id, "batch_index": None if t.batch_index == 0xFFFF else t.batch_index,
            "underruns": t.underruns, "line_speed_m_s": [round(float(v), 5) for v in t.line_speed_m_s],
            "paid_out_m": [round(float(v), 5) for v in t.paid_out_m]}


def _currents(t: Telemetry | None) -> str:
    return "-" if t is None else " ".join(f"{c:.1f}" for c in t.current_a) + " A"


class Progress:
    """One line at least every PROGRESS_EVERY_S of controller time during a move."""

    def __init__(self, session: Session, loop: ClosedLoop, goal_xy: tuple[float, float], out: TextIO) -> None:
        self.session, self.loop, self.goal, self.out = session, loop, np.asarray(goal_xy), out
        self.every = int(round(PROGRESS_EVERY_S * loop.cfg.control.rate_hz))
        self.start = session.next_tick()
        self.last: int | None = None

    def eta_s(self) -> float:
        b = self.loop.controller.last_batch
        if b is None or b.mode != "move":
            return 0.0
        return max(0.0, b.duration_s - (self.session.next_tick() - b.start_tick) * self.loop.cfg.control.dt_s)

    def __call__(self, est: PoseEstimate) -> None:
        now = self.session.next_tick()
        if self.last is not None and now - self.last < self.every:
            return
        self.last = now
        t = self.session.latest_telemetry()
        state = State(t.state).name if t is not None else "?"
        togo = float(np.hypot(*(est.pose[:2] - self.goal)))
        print(f"t {(now - self.start) * self.loop.cfg.control.dt_s:6.1f} s  {_pose_text(est.pose)}  to go "
              f"{togo:.3f} m  ETA {self.eta_s():.1f} s  currents {_currents(t)}  state {state}",
              file=self.out, flush=True)


def drive(session: Session, loop: ClosedLoop, x: float, y: float, rotation_rad: float | None, timeout_s: float,
          out: TextIO) -> MoveResult:
    """One move of the closed loop with progress lines: what `move` runs, and `make demo`."""
    progress = Progress(session, loop, (x, y), out)
    result = loop.move_to(x, y, rotation_rad, timeout_s=timeout_s, on_step=progress)
    progress.last = None                   # the last line: where it ended
    progress(loop.estimate())
    return result


def _interrupted(session: Session, out: TextIO, name: str) -> int:
    """Ctrl-C: safe-hold (no drive, the brakes hold the wires), wait for its ack, exit 130."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C must not stop the safe-hold
    print("interrupted: sending safe-hold", file=out, flush=True)
    try:
        ack = session.safe_hold(True, cause=OPERATOR_CAUSE)
    except RigError as exc:
        print(f"{name}: safe-hold NOT acknowledged: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    if ack.reason != Reason.OK:
        print(f"{name}: safe-hold refused: {ack.reason.name}", file=sys.stderr)
        return EXIT_REFUSED
    print("safe-hold acknowledged; `python -m host_tools move` releases it", file=out, flush=True)
    return EXIT_INTERRUPTED


def move(conn: Connection, x: float, y: float, rotation_deg: float | None, start_pose: list[float] | None,
         calibration: str | None, timeout_s: float, as_json: bool) -> int:
    """Opens the rig, calibrates (start pose) or loads the calibration, plans, streams,
    re-plans and stops at the goal."""
    finite("--to", x, y)
    if rotation_deg is not None:
        finite("--rotation", rotation_deg)
    if not (math.isfinite(timeout_s) and timeout_s > 0):
        raise BadInput(f"--timeout must be > 0 s, got {timeout_s:g}")
    out = sys.stderr if as_json else sys.stdout
    try:
        with _driving(conn, "move", start_pose, calibration, as_json, out) as (session, loop, est):
            if start_pose is not None and calibration is not None:
                loop.pose.cal.save(calibration, conn.cfg.name)
                print(f"calibration written to {calibration}", file=out, flush=True)
            print(f"from {_pose_text(est.pose)} to x {x:.3f} m, y {y:.3f} m", file=out, flush=True)
            result = drive(session, loop, x, y, None if rotation_deg is None else math.radians(rotation_deg),
                           timeout_s, out)
    except _Ended as ended:
        return ended.code
    extra = {"goal": [float(result.goal[0]), float(result.goal[1]), math.degrees(float(result.goal[2]))]
             if np.all(np.isfinite(result.goal)) else None,
             "final_estimate": [float(result.final_estimate[0]), float(result.final_estimate[1]),
                                math.degrees(float(result.final_estimate[2]))],
             "seconds": result.ticks * conn.cfg.control.dt_s, "batches": loop.batches_sent}
    if result.reached:
        return _report(as_json, EXIT_OK, f"arrived: {_pose_text(result.final_estimate)}"
                       f" after {extra['seconds']:.1f} s", extra)
    return _report(as_json, EXIT_REFUSED, result.message or "not arrived", extra)


class _Ended(Exception):
    """A driving command ended before its own work: refused, or interrupted (the exit code)."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


@contextmanager
def _driving(conn: Connection, name: str, start_pose: list[float] | None, calibration: str | None,
             as_json: bool, out: TextIO) -> Iterator[tuple[Session, ClosedLoop, PoseEstimate]]:
    """What every command that drives does around its work: checks the IMU start (BadInput),
    opens the rig, refuses or releases as `_ready_to_drive` says, starts the closed loop; a
    Ctrl-C anywhere ends in an acknowledged safe-hold; the session is closed either way.
    Raises _Ended with the exit code when the command cannot go on."""
    known, cal = _imu_start(conn, start_pose, calibration)
    # Ctrl-C must safe-hold whatever started us: a process inherits an ignored SIGINT (a background
    # job of a non-interactive shell, as a CI launcher may be), and Python then leaves it ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        session = open_session(conn, configure=True)
    except KeyboardInterrupt:
        print(f"{name}: interrupted while opening the rig; nothing was driven", file=sys.stderr)
        raise _Ended(EXIT_INTERRUPTED) from None
    try:
        try:
            refused = _ready_to_drive(session, as_json, out, name)
            if refused is not None:
                raise _Ended(refused)
            loop = ClosedLoop(session, conn.cfg)
            yield session, loop, loop.start(known_pose=known, calibration=cal)
        except KeyboardInterrupt:
            raise _Ended(_interrupted(session, out, name)) from None
    finally:
        session.close()


def _ready_to_drive(session: Session, as_json: bool, out: TextIO, name: str) -> int | None:
    """Before a command drives: refuses (the exit code) while the controller is in FAULT, and
    releases an operator's commanded safe-hold (the command itself is the operator's intent)."""
    tel = session.latest_telemetry()
    if tel is not None and tel.state == State.FAULT:
        return _report(as_json, EXIT_REFUSED, f"refused: controller in FAULT ({', '.join(fault_names(tel.fault_flags))});"
                       " find the cause, then `clear-faults`", {"telemetry": telemetry_dict(tel)}, name)
    if tel is not None and tel.fault_flags & FaultBit.COMMANDED_HOLD:
        print("releasing the commanded safe-hold", file=out, flush=True)
        ack = session.safe_hold(False, cause=OPERATOR_CAUSE)
        if ack.reason != Reason.OK:
            return _report(as_json, EXIT_REFUSED, f"refused: release of the safe-hold: {ack.reason.name}", {}, name)
    return None


def _report(as_json: bool, status: int, text: str, extra: dict[str, Any], name: str = "move") -> int:
    if as_json:
        print(json.dumps({"exit": status, "result": text, **extra}, indent=2))
    elif status == EXIT_OK:
        print(text)
    else:
        print(f"{name}: {text}", file=sys.stderr)
    return status


def _imu_start(conn: Connection, start_pose: list[float] | None,
               calibration: str | None) -> tuple[np.ndarray | None, ImuCalibration | None]:
    """The known pose to calibrate the IMUs at, or the stored calibration (BadInput if neither)."""
    if start_pose is not None:
        finite("--start-pose", *start_pose)
        return np.array([start_pose[0], start_pose[1], math.radians(start_pose[2])]), None
    if calibration is not None:
        try:
            return None, ImuCalibration.load(calibration, conn.cfg.name)
        except ValueError as exc:
            raise BadInput(str(exc)) from None
    raise BadInput("the pose to calibrate the IMUs at is needed: --start-pose X Y DEG (surveyed),"
                   " or --calibration FILE written by an earlier move")


def calibrate(conn: Connection, start_pose: list[float] | None, calibration: str | None, travel_m: float,
              as_json: bool) -> int:
    """Measures every winch's R and Ke on the hanging frame (host_tools.calibration) and writes
    them into the rig file's [winch_calibration]; a fit that fails its checks writes nothing."""
    from host_tools.calibration import CalibrationError, calibrate as measure, write_winch_calibration
    from host_tools.config import RigConfigError

    if not (math.isfinite(travel_m) and 0.02 <= travel_m <= 0.5):
        raise BadInput(f"--travel must be within 0.02-0.5 m, got {travel_m:g}")
    out = sys.stderr if as_json else sys.stdout
    try:
        with _driving(conn, "calibrate", start_pose, calibration, as_json, out) as (_, loop, _est):
            try:
                result = measure(loop, travel_m, say=lambda line: print(line, file=out, flush=True))
            except CalibrationError as exc:
                return _report(as_json, EXIT_REFUSED, f"not written: {exc}", {}, "calibrate")
    except _Ended as ended:
        return ended.code
    try:
        write_winch_calibration(conn.rig_config, result.resistance.resistance_ohm,
                                result.back_emf.back_emf_v_s_per_rad)
    except (OSError, RigConfigError) as exc:
        return _report(as_json, EXIT_REFUSED, f"not written: {exc}", result.as_dict(), "calibrate")
    names = [w.name for w in conn.cfg.wires]
    text = (f"[winch_calibration] written to {conn.rig_config}:\n" + "\n".join(
        f"  {n}: R {r:.4f} ohm (told {conn.cfg.winch.resistance_ohm:.4f}), Ke {k:.5f} V s/rad"
        f" (told {conn.cfg.winch.back_emf_v_s_per_rad:.5f})" for n, r, k in
        zip(names, result.resistance.resistance_ohm, result.back_emf.back_emf_v_s_per_rad)))
    return _report(as_json, EXIT_OK, text, {"rig_config": str(conn.rig_config), **result.as_dict()}, "calibrate")


def _status_once(session: Session, src: PoseSource | None) -> tuple[dict[str, Any], str]:
    t = session.latest_telemetry()
    assert t is not None                   # the session waits for telemetry when it opens
    d = telemetry_dict(t)
    pose = None
    if src is not None:
        samples = session.imu_latest()
        if len(samples) >= 3:
            try:
                pose = src.fix(samples).pose
            except Exception as exc:       # degenerate geometry, bad samples: say so, keep going
                d["pose_error"] = str(exc)
    d["pose"] = None if pose is None else [float(pose[0]), float(pose[1]), math.degrees(float(pose[2]))]
    batch = "none" if d["batch_index"] is None else f"batch {t.batch_id} point {d['batch_index']}"
    text = (f"tick {t.tick}  state {d['state']}  faults {', '.join(d['faults']) or 'none'}\n"
            f"  pose {_pose_text(pose) if pose is not None else 'unknown (no IMU samples)'}"
            f"{'' if src is None or src.calibrated else ' (IMUs uncalibrated)'}\n"
            f"  currents {_currents(t)}  duty {' '.join(str(x) for x in t.duty)}\n"
            f"  {batch}, underruns {t.underruns}")
    return d, text


def status(conn: Connection, watch: bool, interval_s: float, calibration: str | None, as_json: bool) -> int:
    """State, faults, pose estimate, currents and batch state, once or every interval_s."""
    if not (math.isfinite(interval_s) and interval_s > 0):
        raise BadInput(f"--interval must be > 0 s, got {interval_s:g}")
    cal = None
    if calibration is not None:
        try:
            cal = ImuCalibration.load(calibration, conn.cfg.name)
        except ValueError as exc:
            raise BadInput(str(exc)) from None
    session = open_session(conn, configure=False)
    try:
        src = PoseSource(session, conn.cfg, cal)
        session.wait_ticks(int(round(conn.cfg.control.rate_hz / 5)))   # a round of IMU samples
        while True:
            d, text = _status_once(session, src)
            print(json.dumps(d) if as_json else text, flush=True)
            if not watch:
                return EXIT_OK
            session.ping()                                            # the link stays alive
            time.sleep(interval_s)
    except KeyboardInterrupt:
        return EXIT_OK                                                # --watch ends on Ctrl-C
    finally:
        session.close()


def command(conn: Connection, name: str, send: Callable[[Session], Any], as_json: bool) -> int:
    """hold / clear-faults: one authenticated command, its acknowledgement, the state after."""
    session = open_session(conn, configure=False)
    try:
        ack = send(session)
        session.wait_ticks(2)
        t = session.latest_telemetry()
    finally:
        session.close()
    assert t is not None
    ok = ack.reason == Reason.OK
    faults = ", ".join(fault_names(t.fault_flags)) or "none"
    text = (f"{name}: {'done' if ok else 'refused: ' + ack.reason.name}; state {State(t.state).name},"
            f" faults {faults}")
    if ack.reason == Reason.FAULT_PERSISTS:
        text += " (a cause is still present: a sensor at a rail, or current with no drive)"
    if as_json:
        print(json.dumps({"command": name, "ack": ack.reason.name, **telemetry_dict(t)}))
    else:
        print(text, file=sys.stdout if ok else sys.stderr)
    return EXIT_OK if ok else EXIT_REFUSED
