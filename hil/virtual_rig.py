"""The virtual rig: the `sim` firmware program and the plant model, joined by the step interface.

The sim program (src/sim, started through hil.sim_process) is the real
motor-controller firmware and IMU-node role built for the host; it exposes the
real link on a pty (or a loopback TCP port), exactly as the board exposes its
serial port. This module feeds it the plant's sensor readings and applies its
H-bridge outputs to the plant, tick by tick:

  lock-step  one tick per STEP record, only while the harness waits for a tick
             (`run_until`): virtual time stands still while the host computes,
             so the run is deterministic and as fast as the machine allows;
  real time  the sim ticks at 100 Hz from its own clock (times `speed`: the firmware's
             clock runs that much faster, 10 ms per tick still); a thread answers
             every OUTP record by advancing the plant one tick and sending the next STEP.

Before the sim starts, the rig runs the calibration station's DAC-to-ADC sweep
through the plant's ADC model and hands the table to the sim (`--storage`),
as the calibration mode stores it in NVS on a board.
"""
from __future__ import annotations

import math
import os
import secrets
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from host_tools.config import DEFAULT_RIG
from hil.plant import Plant, PlantState, load_plant_params
from hil.plant.params import GRAVITY_M_S2
from hil.plant.adc_calibration import calibration_image
from hil.sim_process import OUTP_MAGIC, STEP_MAGIC, Outputs, SimError, SimLibrary, SimProcess

FAULTS = ("wire_break", "stuck_sensor", "short_leads")
# Lock-step in process runs ticks through hil/virtual_rig_kernel.py; False: every tick in Python
# (_step_once), the reference hil/tests/test_virtual_rig_kernel.py compares it with.
COMPILED_TICKS = True


class VirtualRigError(RuntimeError):
    """The virtual rig could not start, or was asked for something it cannot do."""


@dataclass
class Trace:
    """Per-tick record of the plant's truth and the firmware's outputs (lists; arrays on demand)."""

    tick: list[int] = field(default_factory=list)
    pose: list[tuple[float, float, float]] = field(default_factory=list)
    tension: list[tuple[float, ...]] = field(default_factory=list)
    duty: list[bytes] = field(default_factory=list)
    direction: list[bytes] = field(default_factory=list)
    state: list[int] = field(default_factory=list)
    fault_flags: list[int] = field(default_factory=list)

    # The arrays of the entries converted so far: a scenario asks for them after every move, and
    # converting a whole run's lists each time cost more than the run's plant (7 % of a full run).
    _done: dict[str, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @staticmethod
    def _convert(tick: list[int], pose: list[tuple[float, float, float]], tension: list[tuple[float, ...]],
                 duty: list[bytes], direction: list[bytes], state: list[int],
                 fault_flags: list[int]) -> dict[str, np.ndarray]:
        return {"tick": np.array(tick, dtype=np.int64), "pose": np.array(pose, dtype=np.float64).reshape(-1, 3),
                "tension": np.array(tension, dtype=np.float64).reshape(-1, 5),
                "duty": np.frombuffer(b"".join(duty), np.uint8).reshape(-1, 5),
                "direction": np.frombuffer(b"".join(direction), np.uint8).reshape(-1, 5),
                "state": np.array(state, dtype=np.int64), "fault_flags": np.array(fault_flags, np.int64)}

    def arrays(self) -> dict[str, np.ndarray]:
        """Every entry as arrays (fresh copies: a caller may change them). Entries are only ever
        appended, so the ones converted by an earlier call are kept and only the new ones converted."""
        n = len(self.tick)
        done = self._done
        k = 0 if done is None else len(done["tick"])
        if done is None or k > n:
            done = self._convert(self.tick, self.pose, self.tension, self.duty, self.direction, self.state,
                                 self.fault_flags)
        elif k < n:
            new = self._convert(self.tick[k:], self.pose[k:], self.tension[k:], self.duty[k:],
                                self.direction[k:], self.state[k:], self.fault_flags[k:])
            done = {name: np.concatenate([done[name], new[name]]) for name in done}
        self._done = done
        return {name: a.copy() for name, a in done.items()}


class VirtualRig:
    """Plant + sim program. `link_address` and `key` are what a Session connects with; in
    lock-step the VirtualRig is that session's Ticker (host_tools.session)."""

    def __init__(self, rig_config: str | Path = DEFAULT_RIG, seed: int = 1, mode: str = "lockstep",
                 link: str | None = None, imu_hz: float = 10.0, telemetry_every: int = 1,
                 start_pose: tuple[float, float, float] | None = None, mismatch_scale: float = 1.0,
                 calibrate_adc: bool = True, speed: float = 1.0, wait_plant: bool = False,
                 key: bytes | None = None,
                 keep_trace: bool = True, on_tick: Callable[["VirtualRig"], None] | None = None,
                 in_process: bool | None = None) -> None:
        """speed: real time only, controller seconds per wall second. wait_plant: real time only,
        each firmware tick waits for the plant's answer to the previous one (sensors never stale;
        a plant that cannot keep up makes ticks late rather than stale). key: the link key (default a
        fresh random one). keep_trace=False keeps no per-tick Trace (a long-running bench);
        on_tick(self) runs after every plant tick, in the thread that steps the plant.
        in_process: lock-step only, the firmware as a library in this process (SimLibrary, the
        default in lock-step) instead of the sim program (SimProcess, always in real time); the
        same results, without two context switches a tick. link: "pty" or "tcp:PORT"; in process
        also (and by default) "socketpair", whose writes are readable at once (a pty hands them on
        through a kernel worker, loopback TCP through softirqs, both late on a loaded machine);
        a pty for the program."""
        if mode not in ("lockstep", "realtime"):
            raise VirtualRigError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
        if in_process is None:
            in_process = mode == "lockstep"
        if in_process and mode != "lockstep":
            raise VirtualRigError("the firmware runs in process in lock-step only")
        if link is None:
            link = "socketpair" if in_process else "pty"
        if speed != 1.0 and mode != "realtime":
            raise VirtualRigError("speed applies to real time only (lock-step runs as fast as it can)")
        self.mode = mode
        self.speed = float(speed)
        self._keep_trace = keep_trace
        self._on_tick = on_tick
        self.imu_hz = imu_hz
        self.rig_config = Path(rig_config)
        self.params = load_plant_params(self.rig_config, seed=seed, mismatch_scale=mismatch_scale)
        self.plant = Plant(self.params, start_pose=start_pose)
        self.trace = Trace()
        self.key = secrets.token_bytes(32) if key is None else key
        self._tmp = tempfile.TemporaryDirectory(prefix="wallbot-vrig-")
        key_file = Path(self._tmp.name) / "link.key"
        key_file.write_text(self.key.hex() + "\n")
        os.chmod(key_file, 0o600)
        args = ["--key-file", str(key_file), "--telemetry-every", str(int(telemetry_every))]
        if mode == "realtime":
            args += ["--speed", f"{self.speed:g}"] + (["--wait-plant"] if wait_plant else [])
        if calibrate_adc:
            table = Path(self._tmp.name) / "adc_table.bin"
            table.write_bytes(calibration_image(self.plant.current_sensors,
                                                self.params.told.sensor_supply_v))
            args += ["--storage", str(table)]
        self._lock = threading.Lock()
        self._tick_cv = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self.last_outputs: Outputs | None = None
        self.ticks = 0                       # ticks the sim has run with this plant
        try:
            self.sim: SimProcess | SimLibrary = (SimLibrary(link=link, imu_hz=imu_hz, extra_args=args) if in_process
                                                 else SimProcess(mode=mode, link=link, imu_hz=imu_hz, extra_args=args))
        except BaseException:
            self._tmp.cleanup()
            raise
        self.link_address = self.sim.link_address
        # Lock-step in process: runs of ticks in one compiled call (hil/virtual_rig_kernel.py), the
        # same results as _step_once's Python; False runs every tick the Python way.
        self.compiled_ticks = COMPILED_TICKS and isinstance(self.sim, SimLibrary)
        self._compiled: tuple[object, ...] | None = None
        self._thread: threading.Thread | None = None
        if mode == "realtime":
            self._thread = threading.Thread(target=self._realtime_loop, name="virtual-rig", daemon=True)
            self._thread.start()
        # Lock-step: the first tick runs at the first run_until, when the session has opened the
        # link (the sim serves it before its first STEP record). Run here, tick 0's telemetry and
        # IMU round reached the host or were lost (a pty with no reader drops them, as a UART does)
        # by a race with the host opening its end, and every later decision followed that race.

    # ---- stepping -----------------------------------------------------------------------
    def _apply(self, out: Outputs) -> None:
        self.plant.advance(out.duty, out.dir)
        self.last_outputs = out
        if self._keep_trace:
            tr = self.trace
            tr.tick.append(out.tick)
            tr.pose.append(self.plant.origin_tuple())
            tr.tension.append(self.plant.tensions())
            tr.duty.append(out.duty.tobytes())
            tr.direction.append(out.dir.tobytes())
            tr.state.append(out.state)
            tr.fault_flags.append(out.fault_flags)
        if self._on_tick is not None:
            self._on_tick(self)

    def _step_once(self) -> None:
        raw, acc = self.plant.sense()
        out = self.sim.step(raw, acc)
        self._apply(out)
        self.ticks += 1

    def _run_compiled(self, n: int) -> None:
        """n lock-step ticks, each as _step_once would run it: through the compiled kernel, and a
        tick the kernel leaves to Python (a noise block to draw, a reading to refuse) by
        _step_once itself."""
        import hil.virtual_rig_kernel as vk       # numba loads its kernel at the first lock-step run
        sim = self.sim
        assert isinstance(sim, SimLibrary)
        if self._compiled is None:
            chunk = 64
            self._compiled = (sim.step_function(), np.zeros(56, np.uint8), np.zeros(32, np.uint8), chunk,
                              np.empty(chunk, np.int64), np.empty(chunk, np.int64), np.empty((chunk, 3)),
                              np.empty((chunk, 5)), np.empty((chunk, 5), np.uint8), np.empty((chunk, 5), np.uint8),
                              np.empty(chunk, np.int64), np.empty(chunk, np.int64))
        fn, rec, outp, chunk, t_seq, t_tick, t_frame, t_tension, t_duty, t_dir, t_state, t_faults = self._compiled
        p, cs, im = self.plant, self.plant.current_sensors, self.plant.imus
        while n > 0:
            stuck = (np.array([cs.stuck.get(ch, -1) for ch in range(5)]) if cs.stuck
                     else np.full(5, -1, dtype=np.int64))
            cur_blocks, imu_blocks = cs._noise, im._draws
            done, status, cur_next, imu_next = vk.run_ticks(
                min(n, chunk), fn, rec, outp, sim.seq, STEP_MAGIC, OUTP_MAGIC,
                p._frame, p._wires, p._accel_sum, p._geo, p._winch, p._short, p._broken, p._volts,
                p._volt_per_step, p.duty_max, p._consts, p.substeps, p._imax, p._any_short,
                cs.noise_counts, cur_blocks._buf, cur_blocks._next, cs._v_lo, cs._v_hi, cs._w_lo, cs._w_hi,
                cs._scale_arr, cs._full, cs._offset, cs._v_per_a, cs._supply, stuck,
                p._imu_wires[0], p._imu_wires[1], p.tick_s, im._mount, im._bias, im._noise, imu_blocks._buf,
                imu_blocks._next, GRAVITY_M_S2,
                t_seq, t_tick, t_frame, t_tension, t_duty, t_dir, t_state, t_faults)
            cur_blocks._next, imu_blocks._next = cur_next, imu_next
            applied = done if status in (vk.RAN, vk.NEEDS_PYTHON) else done - 1
            sim.seq += applied + (1 if status == vk.BAD_OUTP_MAGIC else 0)
            if applied > 0:
                self._record_compiled(applied)
            if status == vk.STEP_REFUSED:
                raise SimError("the sim library refused a STEP record (or is closed)")
            if status == vk.BAD_OUTP_MAGIC:
                raise SimError(f"bad OUTP magic 0x{int(outp[:4].view(np.uint32)[0]):08x}")
            n -= applied
            if status == vk.NEEDS_PYTHON:
                self._step_once()
                n -= 1

    def _record_compiled(self, k: int) -> None:
        """The bookkeeping of k ticks the kernel ran: as _apply's (and _step_once's) for each."""
        _, _, _, _, t_seq, t_tick, t_frame, t_tension, t_duty, t_dir, t_state, t_faults = self._compiled  # type: ignore[misc]
        self.plant.tick += k
        self.ticks += k
        duty, dirs = t_duty[:k].tobytes(), t_dir[:k].tobytes()
        last = 5 * (k - 1)
        self.last_outputs = Outputs(int(t_seq[k - 1]), int(t_tick[k - 1]),
                                    np.frombuffer(duty[last:last + 5], np.uint8),
                                    np.frombuffer(dirs[last:last + 5], np.uint8), int(t_state[k - 1]),
                                    int(t_faults[k - 1]))
        if not self._keep_trace:
            return
        tr = self.trace
        tr.tick.extend(t_tick[:k].tolist())
        ox, oy = self.plant._com_offset_xy
        for pcx, pcy, th in t_frame[:k].tolist():          # Plant.origin_tuple's arithmetic
            c, s = math.cos(th), math.sin(th)
            tr.pose.append((pcx - (c * ox - s * oy), pcy - (s * ox + c * oy), th))
        tr.tension.extend(map(tuple, t_tension[:k].tolist()))
        tr.duty.extend(duty[5 * j:5 * j + 5] for j in range(k))
        tr.direction.extend(dirs[5 * j:5 * j + 5] for j in range(k))
        tr.state.extend(t_state[:k].tolist())
        tr.fault_flags.extend(t_faults[:k].tolist())

    def _realtime_loop(self) -> None:
        try:
            raw, acc = self.plant.sense()
            self.sim.send_step(raw, acc)
            while not self._stop.is_set():
                out = self.sim.recv_outputs(timeout_s=1.0)
                with self._tick_cv:
                    self._apply(out)
                    self.ticks += 1
                    raw, acc = self.plant.sense()
                    self._tick_cv.notify_all()
                self.sim.send_step(raw, acc)
        except BaseException as exc:           # surfaced to the harness by run_until / truth
            if not self._stop.is_set():
                self._error = exc
            with self._tick_cv:
                self._tick_cv.notify_all()

    def service_link(self) -> None:
        """Lock-step in process: lets the firmware answer what the host sent, without a tick (the
        session calls it while it waits; the program reads its link by itself)."""
        if isinstance(self.sim, SimLibrary):
            self.sim.service()

    @property
    def imu_period_ticks(self) -> int:
        """Ticks between the IMU nodes' samples (0: no IMUs)."""
        return int(round(100.0 / self.imu_hz)) if self.imu_hz > 0 else 0

    @property
    def next_tick(self) -> int:
        """The controller tick the sim runs next."""
        out = self.last_outputs
        return 0 if out is None else out.tick + 1

    def run_until(self, tick: int, timeout_s: float = 60.0, on_ticks: Callable[[], None] | None = None,
                  every: int = 8) -> None:
        """Returns once the sim has run every tick before `tick`.

        Lock-step: runs them now, as fast as possible, calling on_ticks every `every`
        ticks (the harness drains its link there). Real time: waits for the clock.
        """
        self._check()
        if self.mode == "lockstep":
            if self.compiled_ticks and self._on_tick is None:
                n = 0                 # the same ticks, on_ticks after the same ones, in runs between
                while self.next_tick < tick:
                    k = min(tick - self.next_tick, every if on_ticks is not None else tick - self.next_tick)
                    self._run_compiled(k)
                    n += k
                    if on_ticks is not None and n % every == 0:
                        on_ticks()
                return
            n = 0
            while self.next_tick < tick:
                self._step_once()
                n += 1
                if on_ticks is not None and n % every == 0:
                    on_ticks()
            return
        deadline = time.monotonic() + timeout_s
        with self._tick_cv:
            while self.next_tick < tick:
                left = deadline - time.monotonic()
                if left <= 0 or self._error is not None:
                    break
                self._tick_cv.wait(min(left, 0.5))
        self._check()
        if self.next_tick < tick:
            raise VirtualRigError(f"tick {tick} not reached within {timeout_s} s (at {self.next_tick})")

    @property
    def failure(self) -> BaseException | None:
        """Real time: what stopped the plant's thread (the sim ended or broke the interface)."""
        return self._error

    def _check(self) -> None:
        if self._error is not None:
            raise VirtualRigError(f"virtual rig stopped: {self._error}") from self._error

    # ---- truth and faults ---------------------------------------------------------------
    def truth(self) -> PlantState:
        with self._lock:
            return self.plant.state()

    def inject(self, fault: str, motor: int, value: float | None = None) -> None:
        """Injects a plant fault: wire_break, stuck_sensor (value = raw counts, default 4095)
        or short_leads (value = short resistance in ohm, default 0.01)."""
        if fault not in FAULTS:
            raise VirtualRigError(f"unknown fault {fault!r}; one of {', '.join(FAULTS)}")
        if not 0 <= motor < 5:
            raise VirtualRigError(f"motor must be 0..4, got {motor}")
        with self._lock:
            if fault == "wire_break":
                self.plant.break_wire(motor)
            elif fault == "stuck_sensor":
                self.plant.stick_sensor(motor, int(4095 if value is None else value))
            else:
                self.plant.short_leads(motor, 0.01 if value is None else float(value))

    def repair(self, fault: str, motor: int) -> None:
        """Undoes a fault a person can put right on the bench: stuck_sensor (the sensor reads again)."""
        if fault != "stuck_sensor":
            raise VirtualRigError(f"only stuck_sensor can be repaired, not {fault!r}")
        with self._lock:
            self.plant.unstick_sensor(motor)

    def stats(self) -> dict[str, str]:
        """The sim's last `SIM STATS` fields (jitter in real time, speed in lock-step)."""
        return self.sim.stats()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        self.sim.close()
        self._tmp.cleanup()

    def __enter__(self) -> "VirtualRig":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
