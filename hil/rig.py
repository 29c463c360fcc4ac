"""One `Rig` from an address: the harness's single way to the bench or the virtual rig.

    sim | sim:lockstep | sim:realtime   the virtual rig (hil/virtual_rig.py) on a pty
    serial:PORT_OR_URL                  the bench over USB serial (pyserial URLs too)
    tcp:HOST:PORT                       the bench through the WiFi bridge
    can:INTERFACE:CHANNEL               the bench over CAN

Everything after opening is the same for all of them: the real link protocol
(host_tools.link) with an authenticated command stream, a reader thread collecting
telemetry, IMU samples, acknowledgements and pongs, and timing measured from
the firmware's own timestamps. Time is controller ticks: `wait_until_tick`
is the one way a script lets time pass, so the same script runs in real time
on the bench and faster than real time on the lock-step virtual rig.
Ground truth and fault injection exist only on the virtual rig (`truth()`,
`inject()`); on the bench they raise `RigError` naming what a person must do.
"""
from __future__ import annotations

import collections
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from host_tools.link import (Ack, Auth, ConfigGet, ConfigSet, ConfigValue, Decoder, Encoder, ForceBatch, ImuSample,
                      LinkError, MsgType, Param, Ping, Pong, Reason, SafeHold, Telemetry, is_command,
                      open_transport)
from hil.plant import PlantState
from hil.sim_process import TICK_US
from hil.virtual_rig import DEFAULT_RIG, VirtualRig

KEY_ENV = "WALLBOT_LINK_KEY"          # hex link key for a bench (never committed; docs/bench.md)
TELEMETRY_KEEP = 200_000              # ticks of telemetry kept (~33 min at 100 Hz)


class RigError(RuntimeError):
    """The rig cannot do what was asked (bad address, no answer, needs a person...)."""


class ConfigRefused(RigError):
    """The controller answered a config get/set with a refusal (reason: host_tools.link.Reason)."""

    def __init__(self, message: str, reason: Reason) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass
class BatchRecord:
    """One force batch the harness sent, and what became of it."""

    batch_id: int
    seq: int
    start_tick: int
    n_points: int
    sent_wall_s: float
    sent_tick: int                       # the controller's next tick when it was sent
    ack: Ack | None = None
    ack_wall_s: float | None = None
    applied_tick: int | None = None      # first telemetry tick showing this batch active
    applied_index: int | None = None     # its batch_index then (0 = spliced exactly at start)
    applied_wall_s: float | None = None


@dataclass
class Timing:
    """Timing figures of a stretch of a run (ms unless named otherwise)."""

    ticks: int
    tick_period_ms: float
    tick_jitter_p99_ms: float
    tick_jitter_max_ms: float
    batch_period_ms: float | None        # host wall clock between sends
    batch_period_ticks: float | None     # controller ticks between batch start ticks
    send_to_apply_ms_p50: float | None
    send_to_apply_ms_max: float | None
    ack_latency_ms_p50: float | None
    underruns: int
    missing_telemetry: int

    def as_dict(self) -> dict[str, float | int | None]:
        return dict(self.__dict__)


@dataclass
class _Inbox:
    telemetry: collections.deque[tuple[float, Telemetry]] = field(
        default_factory=lambda: collections.deque(maxlen=TELEMETRY_KEEP))
    imu: dict[int, tuple[float, ImuSample]] = field(default_factory=dict)
    imu_log: collections.deque[tuple[float, ImuSample]] = field(
        default_factory=lambda: collections.deque(maxlen=TELEMETRY_KEEP))
    acks: dict[int, tuple[float, Ack]] = field(default_factory=dict)
    ack_log: list[Ack] = field(default_factory=list)         # every ack in arrival order
    pongs: collections.deque[tuple[float, Pong]] = field(default_factory=lambda: collections.deque(maxlen=64))
    config: dict[int, ConfigValue] = field(default_factory=dict)
    imu_clock_offset: dict[int, float] = field(default_factory=dict)  # node -> controller ticks - node ticks
    rx_errors: collections.Counter[str] = field(default_factory=collections.Counter)
    telemetry_steps_seen: int = 0                            # bench: tick steps seen between frames


def _bench_key() -> bytes:
    text = os.environ.get(KEY_ENV, "")
    if not text:
        raise RigError(f"a bench link needs its key: set {KEY_ENV} to the provisioned hex key (docs/bench.md)")
    try:
        return bytes.fromhex(text.strip())
    except ValueError as exc:
        raise RigError(f"{KEY_ENV} is not hex") from exc


class Rig:
    """A connected rig. Use `Rig.open(address)`; close it (or use `with`)."""

    def __init__(self, address: str, rig_config: str | Path | None = None, seed: int = 1,
                 key: bytes | None = None, start_pose: tuple[float, float, float] | None = None,
                 mismatch_scale: float = 1.0, imu_hz: float = 10.0, telemetry_every: int = 1,
                 sim_link: str = "pty", configure: bool = True) -> None:
        self.address = address
        # The controller's telemetry period in ticks: the virtual rig is told it; on a bench it is
        # read from the telemetry itself (the least tick step seen), never assumed.
        self.telemetry_every = max(1, int(telemetry_every)) if address.startswith("sim") else 1
        self.rig_config = Path(rig_config) if rig_config is not None else DEFAULT_RIG
        self.virtual: VirtualRig | None = None
        self._imu_every = 0                   # ticks between the virtual rig's IMU samples
        kind, _, rest = address.partition(":")
        if kind == "sim":
            mode = rest or "lockstep"
            if mode not in ("lockstep", "realtime"):
                raise RigError(f"bad address {address!r}: sim, sim:lockstep or sim:realtime")
            self.virtual = VirtualRig(self.rig_config, seed=seed, mode=mode, start_pose=start_pose,
                                      mismatch_scale=mismatch_scale, imu_hz=imu_hz,
                                      telemetry_every=telemetry_every, link=sim_link)
            link_address, key = self.virtual.link_address, self.virtual.key
            self._imu_every = int(round(100.0 / imu_hz)) if imu_hz > 0 else 0
        elif kind in ("serial", "tcp", "can") and rest:
            link_address = address
            key = key if key is not None else _bench_key()
        else:
            raise RigError(f"bad rig address {address!r}: use sim, serial:PORT_OR_URL, tcp:HOST:PORT"
                           " or can:INTERFACE:CHANNEL")
        try:
            self.transport = open_transport(link_address)
        except Exception as exc:
            self._close_virtual()
            raise RigError(f"cannot open the link {link_address}: {exc}") from exc
        self._auth = Auth(key)
        # Sequence numbers only rise across host restarts on one controller session. Batch ids
        # must rise too (the controller refuses one not above the last it accepted, whichever
        # connection sent it): they start from the same base. Interim rule, until the
        # controller's PONG says where to start (issue 12 item 3).
        first = int(time.time() * 100) & 0x3FFFFFFF
        self._encoder = Encoder(self._auth, first_seq=first)
        self._decoder = Decoder(None)
        self._inbox = _Inbox()
        self._cv = threading.Condition()
        self._tx_lock = threading.RLock()
        self._stop = threading.Event()
        self._next_batch_id = max(1, first) if self.virtual is None else 1
        self.batches: list[BatchRecord] = []
        self._batch_by_id: dict[int, BatchRecord] = {}
        # Lock-step: frames are read in the harness's own thread while it lets ticks pass
        # (a reader thread would fight the stepping loop for the GIL); otherwise a reader thread.
        self._reader: threading.Thread | None = None
        if self.virtual is None or self.virtual.mode != "lockstep":
            self._reader = threading.Thread(target=self._read_loop, name="rig-reader", daemon=True)
            self._reader.start()
        try:
            self._auth.session = self.ping().session  # the MAC covers the controller's session id
            if self.virtual is not None:              # the sim ran ticks before this link was open
                self.wait_until_tick(self.next_tick() + self.telemetry_every)
            else:                                     # the tick count comes from telemetry
                self._wait(lambda: self._inbox.telemetry, 5.0, "the first telemetry frame")
            if configure:
                self.configure()
        except Exception:
            self.close()
            raise

    @classmethod
    def open(cls, address: str, **kw: object) -> "Rig":
        return cls(address, **kw)  # type: ignore[arg-type]

    # ---- receiving --------------------------------------------------------------------------
    def _pump(self, first_timeout_s: float) -> None:
        """Reads and files every frame that has arrived (waiting up to first_timeout_s for one)."""
        try:
            wire = self.transport.recv_frame(timeout=first_timeout_s)
        except Exception as exc:                            # transport closed or broken
            if not self._stop.is_set():
                self._inbox.rx_errors[f"transport: {exc}"] += 1
                time.sleep(0.05)
            return
        while wire is not None:
            now = time.monotonic()
            try:
                msg = self._decoder.decode(wire).message()
            except LinkError as exc:
                self._inbox.rx_errors[exc.reason.name] += 1
            else:
                with self._cv:
                    self._dispatch(now, msg)
                    self._cv.notify_all()
            wire = self.transport.recv_frame(timeout=0.0)

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            self._pump(0.2)

    def _dispatch(self, now: float, msg: object) -> None:
        box = self._inbox
        if isinstance(msg, Telemetry):
            if self.virtual is None and box.telemetry:
                step = msg.tick - box.telemetry[-1][1].tick
                if step > 0 and (box.telemetry_steps_seen == 0 or step < self.telemetry_every):
                    self.telemetry_every = step
                box.telemetry_steps_seen += 1
            box.telemetry.append((now, msg))
            rec = self._batch_by_id.get(msg.batch_id)
            if rec is not None and rec.applied_tick is None:
                rec.applied_tick, rec.applied_index, rec.applied_wall_s = msg.tick, msg.batch_index, now
        elif isinstance(msg, ImuSample):
            box.imu[msg.node_id] = (now, msg)
            box.imu_log.append((now, msg))
            if box.telemetry:           # the controller's tick at arrival, for sample_tick
                t_now, t = box.telemetry[-1]
                seen = t.tick + (now - t_now) * 1e6 / TICK_US - msg.timestamp_us / TICK_US
                box.imu_clock_offset[msg.node_id] = min(box.imu_clock_offset.get(msg.node_id, seen), seen)
        elif isinstance(msg, Ack):
            box.acks[msg.acked_seq] = (now, msg)
            box.ack_log.append(msg)
            rec = self._batch_by_id.get(msg.batch_id) if msg.acked_type == MsgType.FORCE_BATCH else None
            if rec is not None and rec.seq == msg.acked_seq:
                rec.ack, rec.ack_wall_s = msg, now
        elif isinstance(msg, Pong):
            box.pongs.append((now, msg))
        elif isinstance(msg, ConfigValue):
            box.config[int(msg.param_id)] = msg

    def _wait(self, pred: Callable[[], object], timeout_s: float, what: str) -> object:
        deadline = time.monotonic() + timeout_s
        while True:
            with self._cv:
                value = pred()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RigError(f"timed out after {timeout_s} s waiting for {what}")
                if self._reader is not None:
                    self._cv.wait(min(left, 0.2))
            if self._reader is None:
                self._pump(min(left, 0.005))

    # ---- sending ----------------------------------------------------------------------------
    def send_raw(self, wire: bytes) -> None:
        """Sends bytes as they are (corrupt or malicious frames for the bad_frames scenario)."""
        with self._tx_lock:
            self.transport.send_frame(wire)

    def _send(self, msg: object) -> int:
        """Sends msg with the next sequence number: commands carry the MAC, other frames
        (ping) go untagged, so the first ping works before the session id is known."""
        with self._tx_lock:
            seq = self._encoder.next_seq
            if is_command(msg.TYPE):  # type: ignore[attr-defined]
                wire = self._encoder.encode(msg)  # type: ignore[arg-type]
            else:
                wire = Encoder(None, first_seq=seq).encode(msg)  # type: ignore[arg-type]
                self._encoder.next_seq += 1
            self.transport.send_frame(wire)
        return seq

    @property
    def auth(self) -> Auth:
        """The link key and the controller's session id this rig signs commands with."""
        return self._auth

    def take_seq(self) -> int:
        """Reserves the next sequence number (for frames built by hand, as bad_frames does)."""
        with self._tx_lock:
            seq = self._encoder.next_seq
            self._encoder.next_seq += 1
        return seq

    def encode(self, msg: object, auth: Auth | None = None, seq: int | None = None) -> bytes:
        """Wire bytes of msg with this rig's key (or `auth`) and its next (or a given) sequence number."""
        if seq is None:
            seq = self.take_seq()
        return Encoder(self._auth if auth is None else auth, first_seq=seq).encode(msg)  # type: ignore[arg-type]

    def ping(self, timeout_s: float = 2.0) -> Pong:
        """Heartbeat round trip; the pong carries the device time, tick and session."""
        t_us = int(time.monotonic() * 1e6)
        self._send(Ping(t_us))
        found = self._wait(lambda: next((p for _, p in self._inbox.pongs if p.host_time_us == t_us), None),
                           timeout_s, "a pong")
        return found  # type: ignore[return-value]

    def ping_rtt_ms(self) -> float:
        t0 = time.monotonic()
        self.ping()
        return (time.monotonic() - t0) * 1e3

    def send_batch(self, start_tick: int, setpoints: np.ndarray, batch_id: int | None = None) -> BatchRecord:
        """Sends a force batch (n_points x 5 N; point k applies at start_tick + k)."""
        forces = np.asarray(setpoints, dtype=np.float32)
        if batch_id is None:
            batch_id = self._next_batch_id
        self._next_batch_id = max(self._next_batch_id, batch_id + 1)
        msg = ForceBatch(batch_id, int(start_tick), forces)
        sent_tick = self.next_tick()
        with self._tx_lock:               # filed before it is sent: the ack can come back at once
            rec = BatchRecord(batch_id, self._encoder.next_seq, int(start_tick), forces.shape[0],
                              time.monotonic(), sent_tick)
            with self._cv:
                self.batches.append(rec)
                self._batch_by_id[batch_id] = rec
            self._send(msg)
        return rec

    def acks_received(self) -> int:
        with self._cv:
            return len(self._inbox.ack_log)

    def wait_new_ack(self, count_before: int, timeout_s: float = 2.0) -> Ack:
        """The first ack that arrived after acks_received() was count_before (for frames whose
        sequence number the controller cannot trust: it answers those with seq 0)."""
        log = self._inbox.ack_log
        return self._wait(lambda: log[count_before] if len(log) > count_before else None,  # type: ignore[return-value]
                          timeout_s, "an ack")

    def wait_ack(self, seq: int, timeout_s: float = 2.0) -> Ack:
        """The acknowledgement of the frame with this sequence number."""
        return self._wait(lambda: self._inbox.acks.get(seq, (0, None))[1], timeout_s,  # type: ignore[return-value]
                          f"the ack of seq {seq}")

    def submit_batch(self, start_tick: int, setpoints: np.ndarray, batch_id: int | None = None,
                     timeout_s: float = 2.0) -> BatchRecord:
        """send_batch and wait for its acknowledgement (rec.ack.reason says OK or why not)."""
        rec = self.send_batch(start_tick, setpoints, batch_id)
        self.wait_ack(rec.seq, timeout_s)
        return rec

    def safe_hold(self, hold: bool = True, timeout_s: float = 2.0) -> Ack:
        seq = self._send(SafeHold(1 if hold else 0, 2))
        return self.wait_ack(seq, timeout_s)

    def _config(self, msg: ConfigGet | ConfigSet, timeout_s: float) -> float:
        """Sends a config get/set; the controller answers with the value in force, or an ack naming
        the reason it refused."""
        param = int(msg.param_id)
        with self._cv:
            self._inbox.config.pop(param, None)
        seq = self._send(msg)
        got = self._wait(lambda: self._inbox.config.get(param) or self._inbox.acks.get(seq, (0, None))[1],
                         timeout_s, f"the answer to config {Param(param).name}")
        if isinstance(got, Ack):
            raise ConfigRefused(f"config {Param(param).name} refused: {got.reason.name}", got.reason)
        return float(got.value)  # type: ignore[union-attr]

    def config_get(self, param: Param, timeout_s: float = 2.0) -> float:
        """The controller's value of a configuration parameter (its unit, docs/link-protocol.md)."""
        return self._config(ConfigGet(param), timeout_s)

    def config_set(self, param: Param, value: float, timeout_s: float = 2.0) -> float:
        """Sets a parameter (only while not driving); returns the value now in force."""
        return self._config(ConfigSet(param, value), timeout_s)

    def configure(self) -> dict[str, float]:
        """Makes the controller's winch, limit, loop and fault figures those of the rig file (config
        set for each that differs; refused while driving). Returns what was changed."""
        from host_tools.config import load_rig_config
        cfg = load_rig_config(self.rig_config)
        w, c, f = cfg.winch, cfg.control, cfg.faults
        want = {Param.K_TAU_N_PER_A: w.k_tau_n_per_a, Param.STALL_CURRENT_A: w.stall_current_a,
                Param.K_PWM_A_PER_STEP: w.k_pwm_a_per_step, Param.DUTY_MAX: float(w.duty_max),
                Param.TENSION_MAX_N: cfg.tension.max_n,
                Param.TENSION_MIN_N: cfg.tension.min_n, Param.KP: c.kp, Param.KI: c.ki,
                Param.INTEGRAL_CLAMP: c.integral_clamp, Param.FILTER_WINDOW: float(c.filter_window),
                Param.OVERCURRENT_A: f.overcurrent_a, Param.SLACK_CURRENT_A: f.slack_current_a,
                Param.SLACK_FORCE_N: f.slack_force_n, Param.SLACK_TIME_MS: 1000.0 * f.slack_time_s}
        todo = {p: v for p, v in want.items()
                if abs(self.config_get(p) - float(np.float32(v))) > 1e-6 * max(1.0, abs(v))}
        changed: dict[str, float] = {}
        # The controller checks the whole configuration on each SET (e.g. over-current above
        # stall + tension_max / k_tau), so one change may have to wait for another: repeat the
        # refused ones while any SET goes through. The file's set is valid (load_rig_config
        # checks the same rules), so what is left at the end is a real refusal.
        while todo:
            refused: dict[Param, tuple[float, ConfigRefused]] = {}
            for param, value in todo.items():
                try:
                    changed[param.name] = self.config_set(param, value)
                except ConfigRefused as exc:
                    refused[param] = (value, exc)
            if len(refused) == len(todo):
                raise ConfigRefused("; ".join(f"{e} (rig file: {v})" for v, e in refused.values()),
                                    next(iter(refused.values()))[1].reason)
            todo = {p: v for p, (v, _) in refused.items()}
        if changed:
            self.wait_ticks(1)                   # the core takes a new configuration at its next tick
        return changed

    # ---- time -------------------------------------------------------------------------------
    def latest_telemetry(self) -> Telemetry | None:
        with self._cv:
            return self._inbox.telemetry[-1][1] if self._inbox.telemetry else None

    def next_tick(self) -> int:
        """The controller tick that runs next (a batch sent now can start here at the earliest)."""
        if self.virtual is not None:
            return self.virtual.next_tick
        t = self.latest_telemetry()
        return 0 if t is None else t.tick + 1

    def wait_until_tick(self, tick: int, timeout_s: float = 30.0) -> Telemetry:
        """Lets time pass until the controller has run tick - 1; returns the telemetry of that tick
        (or the newest before it, when telemetry is sent less often than every tick)."""
        want = tick - 1 - (tick - 1) % self.telemetry_every   # the last tick that sends telemetry
        if self.virtual is not None:
            self.virtual.run_until(tick, timeout_s, on_ticks=None if self._reader else lambda: self._pump(0.001))

        # Lock-step: also wait for the IMU samples of the last IMU tick (the sim sends them right
        # after that tick's telemetry), so what the host reads does not depend on pty scheduling.
        imu_due = -1
        if self._reader is None and self._imu_every and self._inbox.imu:
            imu_due = (tick - 1 - (tick - 1) % self._imu_every) * TICK_US   # lock-step: one clock

        def got() -> Telemetry | None:
            tl = self._inbox.telemetry
            if imu_due >= 0 and min(s.timestamp_us for _, s in self._inbox.imu.values()) < imu_due:
                return None
            return tl[-1][1] if tl and tl[-1][1].tick >= want else None
        try:
            return self._wait(got, timeout_s, f"telemetry of tick {want}")  # type: ignore[return-value]
        except RigError as exc:
            last = self.latest_telemetry()
            raise RigError(f"{exc} (newest telemetry: tick {last.tick if last else None}; link errors:"
                           f" {self.rx_errors()})") from None

    def wait_ticks(self, n: int) -> Telemetry:
        return self.wait_until_tick(self.next_tick() + n)

    # ---- readings ---------------------------------------------------------------------------
    def telemetry_since(self, tick: int) -> list[Telemetry]:
        with self._cv:
            return [t for _, t in self._inbox.telemetry if t.tick >= tick]

    def imu_latest(self) -> dict[int, ImuSample]:
        with self._cv:
            return {k: v[1] for k, v in self._inbox.imu.items()}

    def sample_tick(self, sample: ImuSample) -> float | None:
        """The controller tick (fractional) at which an IMU sample was taken, None before any
        telemetry arrived. Each IMU node runs its own clock; its offset to the controller's ticks
        is learnt from arrivals: the controller's tick when a sample arrives (the newest
        telemetry's tick plus the time since it came) minus the sample's own time exceeds the
        offset by the transport delay, so the least such figure is the offset plus the least
        delay (as NTP filters its samples). On the lock-step virtual rig a sample arrives right
        after the telemetry of its tick, so the offset comes out exact."""
        with self._cv:
            off = self._inbox.imu_clock_offset.get(sample.node_id)
        return None if off is None else sample.timestamp_us / TICK_US + off

    def imu_since(self, timestamp_us: int) -> list[ImuSample]:
        with self._cv:
            return [s for _, s in self._inbox.imu_log if s.timestamp_us >= timestamp_us]

    def rx_errors(self) -> dict[str, int]:
        with self._cv:
            return dict(self._inbox.rx_errors)

    def timing(self, since_tick: int = 0) -> Timing:
        """Tick period and jitter from the firmware's timestamps, batch period, send-to-apply
        and ack latency (host clock), and the underruns counted since since_tick."""
        with self._cv:
            tel = [(w, t) for w, t in self._inbox.telemetry if t.tick >= since_tick]
            recs = [r for r in self.batches if r.start_tick >= since_tick]
        if len(tel) < 2:
            raise RigError("not enough telemetry to measure timing")
        ticks = np.array([t.tick for _, t in tel], dtype=np.int64)
        stamps = np.array([t.timestamp_us for _, t in tel], dtype=np.float64)
        dt = np.diff(stamps) / np.maximum(np.diff(ticks), 1) / 1e3
        period = float(np.median(dt))
        dev = np.abs(dt - 10.0)
        sent = np.array([r.sent_wall_s for r in recs])
        apply = [(r.applied_wall_s - r.sent_wall_s) * 1e3 for r in recs if r.applied_wall_s is not None]
        acks = [(r.ack_wall_s - r.sent_wall_s) * 1e3 for r in recs if r.ack_wall_s is not None]
        return Timing(
            ticks=int(ticks[-1] - ticks[0] + 1), tick_period_ms=period,
            tick_jitter_p99_ms=float(np.percentile(dev, 99)), tick_jitter_max_ms=float(dev.max()),
            batch_period_ms=float(np.median(np.diff(sent)) * 1e3) if len(sent) > 1 else None,
            batch_period_ticks=float(np.median(np.diff([r.start_tick for r in recs]))) if len(recs) > 1 else None,
            send_to_apply_ms_p50=float(np.median(apply)) if apply else None,
            send_to_apply_ms_max=float(np.max(apply)) if apply else None,
            ack_latency_ms_p50=float(np.median(acks)) if acks else None,
            underruns=int(tel[-1][1].underruns - tel[0][1].underruns),
            missing_telemetry=int(ticks[-1] - ticks[0] + 1 - len(np.unique(ticks))))

    # ---- virtual rig only -------------------------------------------------------------------
    def truth(self) -> PlantState:
        """The plant's true state (virtual rig only: a bench has no ground truth to read)."""
        if self.virtual is None:
            raise RigError("ground truth exists only on the virtual rig; on the bench measure the frame"
                           " position by hand (docs/scenarios.md)")
        return self.virtual.truth()

    def inject(self, fault: str, motor: int, value: float | None = None) -> None:
        """A plant fault (virtual rig only); on the bench a person causes it (docs/scenarios.md)."""
        if self.virtual is None:
            raise RigError(f"fault {fault!r} on the bench needs a person (docs/scenarios.md)")
        self.virtual.inject(fault, motor, value)

    # ---- life cycle -------------------------------------------------------------------------
    def _close_virtual(self) -> None:
        if self.virtual is not None:
            self.virtual.close()

    def close(self) -> None:
        self._stop.set()
        if self._reader is not None:
            self._reader.join(1.0)
        try:
            self.transport.close()
        finally:
            self._close_virtual()

    def __enter__(self) -> "Rig":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["Rig", "RigError", "BatchRecord", "Timing", "Reason", "LinkError"]
