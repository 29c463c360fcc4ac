"""The host's session with one controller: the link, the command stream, what comes back.

    serial:PORT_OR_URL      the controller over USB serial (pyserial URLs too)
    tcp:HOST:PORT           the controller through the WiFi bridge
    can:INTERFACE:CHANNEL   the controller over CAN
    NAME[:OPTIONS]          a scheme a plug-in registered (`register_scheme`): the harness
                            registers `sim` for its virtual rig, as python-can's `virtual`
                            interface is one more bus name

Everything after opening is the same for all of them: the real link protocol
(host_tools.link) with an authenticated command stream, a reader thread collecting
telemetry, IMU samples, acknowledgements and pongs, and timing measured from the
firmware's own timestamps. Time is controller ticks: `wait_until_tick` is the one
way a caller lets time pass, so the same code runs in real time on a controller
and faster than real time on a simulator whose clock the host drives (a `Ticker`).

The link key comes from WALLBOT_LINK_KEY or a key file (hex text, docs/bench.md).
"""
from __future__ import annotations

import collections
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Protocol

import numpy as np

from host_tools.config import DEFAULT_RIG
from host_tools.link import (BATCH_PERIOD_MS, KEY_MAX_BYTES, KEY_MIN_BYTES, Ack, Auth, ClearFaults, ConfigGet,
                             ConfigSet, ConfigValue, Decoder, Encoder, ForceBatch, ImuSample, LinkError, MsgType,
                             Param, Ping, Pong, Reason, SafeHold, Telemetry, open_transport)

KEY_ENV = "WALLBOT_LINK_KEY"          # hex link key (never committed; docs/bench.md)
TELEMETRY_KEEP = 200_000              # ticks of telemetry kept (~33 min at 100 Hz)
TICK_US = BATCH_PERIOD_MS * 1000      # the controller's tick, us: one set-point per tick
EXTRAPOLATE_MAX_TICKS = 100           # next_tick counts on from the newest telemetry at most this far
BUILT_IN = ("serial", "tcp", "can")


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
    telemetry_steps_seen: int = 0                            # built-in link: tick steps seen between frames
    # Every telemetry tick so far at or above the one before it (a controller's ticks only count
    # up): telemetry_since then reads back from the newest instead of the whole deque.
    telemetry_in_order: bool = True


def load_key(key_file: str | Path | None = None) -> bytes:
    """The link key: the key file's hex text when one is given, else WALLBOT_LINK_KEY."""
    if key_file is not None:
        try:
            text, where = Path(key_file).read_text(), f"key file {key_file}"
        except OSError as exc:
            raise RigError(f"cannot read the key file {key_file}: {exc.strerror or exc}") from None
    else:
        text, where = os.environ.get(KEY_ENV, ""), KEY_ENV
        if not text:
            raise RigError(f"a controller link needs its key: set {KEY_ENV} to the provisioned hex key"
                           " or pass --key-file (docs/bench.md)")
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise RigError(f"{where} is not hex") from None
    if not KEY_MIN_BYTES <= len(key) <= KEY_MAX_BYTES:
        raise RigError(f"{where} holds a {len(key)}-byte key: a link key must be {KEY_MIN_BYTES}..{KEY_MAX_BYTES}"
                       " bytes (a shorter one can be guessed over the link)")
    return key


class Ticker(Protocol):
    """A controller clock the host drives (a lock-step simulator): the session calls it to let
    time pass and reads frames in its own thread meanwhile, so a run is deterministic. A rig
    with its own clock (a board, a real-time simulator) has no ticker."""

    @property
    def next_tick(self) -> int:
        """The controller tick that runs next."""
        ...

    @property
    def imu_period_ticks(self) -> int:
        """Ticks between IMU rounds (0: none); the session waits for a tick's round too."""
        ...

    def run_until(self, tick: int, timeout_s: float, on_ticks: Callable[[], None] | None = None) -> None:
        """Runs every tick before `tick`, calling on_ticks now and then (the session reads its link there)."""
        ...

    def service_link(self) -> None:
        """Lets the controller read and answer what the host sent without a tick (a simulator in
        the host's own process reads its link only when let; others do nothing)."""
        ...


class Backend(Protocol):
    """Whatever stands behind an address besides its link (a simulator): closed with the session."""

    def close(self) -> None: ...


@dataclass
class Endpoint:
    """What a registered scheme opens: the link address of a built-in transport, its key, and
    optionally the ticker that drives its clock and the backend to close with the session."""

    link_address: str
    key: bytes
    ticker: Ticker | None = None
    backend: Backend | None = None


Opener = Callable[..., Endpoint]
_SCHEMES: dict[str, Opener] = {}


def register_scheme(name: str, opener: Opener) -> None:
    """Makes `name[:REST]` an address: opener(REST, rig_config=Path, telemetry_every=int, **options)
    returns its Endpoint (the harness registers `sim`)."""
    if name in BUILT_IN:
        raise ValueError(f"{name} is a built-in link")
    _SCHEMES[name] = opener


def address_forms() -> str:
    return ", ".join(["serial:PORT_OR_URL", "tcp:HOST:PORT", "can:INTERFACE:CHANNEL", *sorted(_SCHEMES)])


def check_address(address: str) -> None:
    """RigError unless the address has a known form (nothing is opened)."""
    kind, _, rest = address.partition(":")
    if kind not in _SCHEMES and not (kind in BUILT_IN and rest):
        raise RigError(f"bad rig address {address!r}: use {address_forms()}")


class Session:
    """A connected controller. Use `Session.open(address)`; close it (or use `with`)."""

    def __init__(self, link_address: str, key: bytes, rig_config: str | Path | None = None,
                 telemetry_every: int = 1, ticker: Ticker | None = None, backend: Backend | None = None,
                 configure: bool = True, address: str | None = None) -> None:
        self.address = address or link_address
        self.link_address = link_address      # the transport's own address (for `sim`, the simulator's port)
        # The controller's telemetry period, ticks: a registered scheme's rig is told it; a built-in
        # link's period is read from the telemetry itself (the least tick step seen), never assumed.
        self._learn_period = backend is None and ticker is None
        self.telemetry_every = 1 if self._learn_period else max(1, int(telemetry_every))
        self.rig_config = Path(rig_config) if rig_config is not None else DEFAULT_RIG
        self.backend = backend
        self._ticker = ticker
        self._imu_every = ticker.imu_period_ticks if ticker is not None else 0
        try:
            self._auth = Auth(key)                # checked before anything is opened with it
        except LinkError as exc:
            self._close_backend()
            raise RigError(f"bad link key: {exc}") from None
        try:
            self.transport = open_transport(link_address)
        except Exception as exc:
            self._close_backend()
            raise RigError(f"cannot open the link {link_address}: {exc}") from exc
        # Numbered from what the controller reports (the discovery PONG's seq_top), never the clock.
        self._encoder = Encoder(self._auth)
        self._discovered = False              # until then frames go out untagged (only the discovery PING)
        self._decoder = Decoder(None)
        self._inbox = _Inbox()
        self._cv = threading.Condition()
        self._tx_lock = threading.RLock()
        self._stop = threading.Event()
        # Batch ids must rise across sessions too (the controller refuses one not above the last
        # it took): numbered from the discovery PONG's batch_top, never a clock that may be behind.
        self._next_batch_id = 1
        self.batches: list[BatchRecord] = []
        self._batch_by_id: dict[int, BatchRecord] = {}
        # A ticker's frames are read in the caller's own thread while it lets ticks pass (a
        # reader thread would fight the stepping loop for the GIL); otherwise a reader thread.
        self._reader: threading.Thread | None = None
        if ticker is None:
            self._reader = threading.Thread(target=self._read_loop, name="session-reader", daemon=True)
            self._reader.start()
        try:
            self._discover()
            # The controller ran ticks before this link was open: learn its clock.
            self.wait_until_tick(self.next_tick() + self.telemetry_every)
            if configure:
                self.configure()
        except Exception:
            self.close()
            raise

    @classmethod
    def open(cls, address: str, key: bytes | None = None, key_file: str | Path | None = None,
             rig_config: str | Path | None = None, telemetry_every: int = 1, configure: bool = True,
             **options: object) -> "Session":
        """Opens an address; `options` go to a registered scheme's opener (built-in links take none)."""
        kind, _, rest = address.partition(":")
        cfg_path = Path(rig_config) if rig_config is not None else DEFAULT_RIG
        if kind in _SCHEMES:
            ep = _SCHEMES[kind](rest, rig_config=cfg_path, telemetry_every=telemetry_every, **options)
        else:
            check_address(address)
            if options:
                raise TypeError(f"{kind}: links take no options ({', '.join(options)})")
            ep = Endpoint(address, key if key is not None else load_key(key_file))
        return cls(ep.link_address, ep.key, rig_config=cfg_path, telemetry_every=telemetry_every,
                   ticker=ep.ticker, backend=ep.backend, configure=configure, address=address)

    # ---- receiving --------------------------------------------------------------------------
    def _recv(self, timeout_s: float) -> bytes | None:
        """The transport's next frame, or None. What the transport itself refuses (a CAN segment
        lost or out of order, a CAN frame that is not 8 bytes) is counted by its reason and the
        link goes on; a closed or broken transport is counted as such."""
        try:
            return self.transport.recv_frame(timeout=timeout_s)
        except LinkError as exc:
            self._inbox.rx_errors[exc.reason.name] += 1
        except Exception as exc:
            if not self._stop.is_set():
                self._inbox.rx_errors[f"transport: {exc}"] += 1
                time.sleep(0.05)
        return None

    def _pump(self, first_timeout_s: float) -> None:
        """Reads and files every frame that has arrived (waiting up to first_timeout_s for one)."""
        # Only a reader thread's waiters sleep on the condition; a ticker's caller reads in its own
        # thread and never waits on it, so there is nobody to wake (notify_all is several Python calls).
        notify = self._reader is not None
        wire = self._recv(first_timeout_s)
        while wire is not None:
            now = time.monotonic()
            try:
                msg = self._decoder.decode(wire).message()
            except LinkError as exc:
                self._inbox.rx_errors[exc.reason.name] += 1
            else:
                with self._cv:
                    self._dispatch(now, msg)
                    if notify:
                        self._cv.notify_all()
            wire = self._recv(0.0)

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            self._pump(0.2)

    def _dispatch(self, now: float, msg: object) -> None:
        box = self._inbox
        if isinstance(msg, Telemetry):
            if self._learn_period and box.telemetry:
                step = msg.tick - box.telemetry[-1][1].tick
                if step > 0 and (box.telemetry_steps_seen == 0 or step < self.telemetry_every):
                    self.telemetry_every = step
                box.telemetry_steps_seen += 1
            if box.telemetry and msg.tick < box.telemetry[-1][1].tick:
                box.telemetry_in_order = False
            box.telemetry.append((now, msg))
            rec = self._batch_by_id.get(msg.batch_id)
            if rec is not None and rec.applied_tick is None:
                rec.applied_tick, rec.applied_index, rec.applied_wall_s = msg.tick, msg.batch_index, now
        elif isinstance(msg, ImuSample):
            box.imu[msg.node_id] = (now, msg)
            box.imu_log.append((now, msg))
            if box.telemetry:           # the controller's tick at arrival, for sample_tick
                t_now, t = box.telemetry[-1]
                # A ticker's time passes only when the host lets it: the wall time since that
                # telemetry is how busy this machine was, not controller ticks (it made lock-step
                # estimates depend on the machine's load).
                since = 0.0 if self._ticker is not None else (now - t_now) * 1e6 / TICK_US
                seen = t.tick + since - msg.timestamp_us / TICK_US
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
                self._ticker.service_link()  # type: ignore[union-attr]
                self._pump(min(left, 0.005))

    # ---- sending ----------------------------------------------------------------------------
    def send_raw(self, wire: bytes) -> None:
        """Sends bytes as they are (corrupt or malicious frames for the bad_frames scenario)."""
        with self._tx_lock:
            self.transport.send_frame(wire)

    def _discover(self, timeout_s: float = 2.0) -> Pong:
        """The untagged discovery PING: its PONG names the controller's session (the MAC covers
        it), the highest sequence number and the last batch id it accepted, so this session
        numbers its frames and batches from the ones after and a new session opens and drives
        at once after any earlier one or a reboot. Then a signed PING; returns its PONG."""
        pong = self.ping(timeout_s)
        with self._tx_lock:
            self._auth.session = pong.session
            self._encoder.next_seq = pong.seq_top + 1
            self._next_batch_id = (pong.batch_top + 1) & 0xFFFFFFFF
            self._discovered = True
        # The first signed frame: it proves the key, which on TCP makes this connection the
        # controller's host (a connection that has sent none gets no telemetry and is closed).
        return self.ping(timeout_s)

    def _send(self, msg: object) -> int:
        """Sends msg with the next sequence number, signed (the heartbeat PING too: only
        authenticated frames keep the controller's link watchdog fed); before discovery
        (session unknown) only the untagged discovery PING goes out."""
        with self._tx_lock:
            seq = self._encoder.next_seq
            if self._discovered:
                wire = self._encoder.encode(msg)  # type: ignore[arg-type]
            elif isinstance(msg, Ping):
                wire = Encoder(None, first_seq=seq).encode(msg)
            else:
                raise RigError("the controller's session is not known yet: nothing can be signed")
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
        after = (batch_id + 1) & 0xFFFFFFFF
        if (after - self._next_batch_id) & 0xFFFFFFFF < 0x80000000:  # not behind, as the controller compares
            self._next_batch_id = after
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

    def safe_hold(self, hold: bool = True, timeout_s: float = 2.0, cause: int = 2) -> Ack:
        """Enters (or leaves) safe-hold: no drive, the brakes hold the wires. cause: 0 operator,
        1 planner, 2 harness (docs/link-protocol.md)."""
        seq = self._send(SafeHold(1 if hold else 0, cause))
        return self.wait_ack(seq, timeout_s)

    def clear_faults(self, timeout_s: float = 2.0) -> Ack:
        """Asks the controller to clear its latched faults; the ack is OK, or names why not
        (FAULT_PERSISTS while a cause is still present)."""
        seq = self._send(ClearFaults())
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
        set for each that differs; refused while driving; the keys: docs/rig-config.md "What the
        controller gets"). Returns what was changed."""
        from host_tools.config import load_rig_config, rig_param_values
        want = rig_param_values(load_rig_config(self.rig_config))  # the map: lib/link/params.toml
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
        if self._ticker is not None:
            return self._ticker.next_tick
        with self._cv:
            if not self._inbox.telemetry:
                return 0
            arrived, t = self._inbox.telemetry[-1]
        # The controller kept ticking since that telemetry came (a slow caller, telemetry less
        # often than every tick): count the ticks since, up to a second's worth.
        since = int((time.monotonic() - arrived) * 1e6 // TICK_US)
        return t.tick + 1 + min(max(since, 0), EXTRAPOLATE_MAX_TICKS)

    def wait_until_tick(self, tick: int, timeout_s: float = 30.0) -> Telemetry:
        """Lets time pass until the controller has run tick - 1; returns the telemetry of that tick
        (or the newest before it, when telemetry is sent less often than every tick)."""
        want = tick - 1 - (tick - 1) % self.telemetry_every   # the last tick that sends telemetry
        if self._ticker is not None:
            # Lock-step: drain what has arrived without waiting (the wait below waits for what is due).
            self._ticker.run_until(tick, timeout_s, on_ticks=lambda: self._pump(0.0))

        # A ticker: also wait for the IMU samples of the last IMU tick (they come right after that
        # tick's telemetry), so what the host reads does not depend on the link's scheduling.
        imu_due = -1
        if self._ticker is not None and self._imu_every and self._inbox.imu:
            imu_due = (tick - 1 - (tick - 1) % self._imu_every) * TICK_US   # one clock for all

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
        """Every telemetry frame kept whose tick is >= tick, in arrival order."""
        with self._cv:
            box = self._inbox
            if not box.telemetry_in_order:
                return [t for _, t in box.telemetry if t.tick >= tick]
            # In tick order: the frames asked for are the newest ones. The loop asks ten times a
            # second for a few recent ticks; scanning the whole deque (up to TELEMETRY_KEEP frames)
            # made a full run's cost grow with the square of its length.
            out = []
            for _, t in reversed(box.telemetry):
                if t.tick < tick:
                    break
                out.append(t)
            out.reverse()
            return out

    def imu_latest(self) -> dict[int, ImuSample]:
        with self._cv:
            return {k: v[1] for k, v in self._inbox.imu.items()}

    def sample_tick(self, sample: ImuSample) -> float | None:
        """The controller tick (fractional) at which an IMU sample was taken, None before any
        telemetry arrived. Each IMU node runs its own clock; its offset to the controller's ticks
        is learnt from arrivals: the controller's tick when a sample arrives (the newest
        telemetry's tick plus the time since it came) minus the sample's own time exceeds the
        offset by the transport delay, so the least such figure is the offset plus the least
        delay (as NTP filters its samples). With a ticker a sample arrives right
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

    # ---- life cycle -------------------------------------------------------------------------
    def _close_backend(self) -> None:
        if self.backend is not None:
            self.backend.close()

    def close(self) -> None:
        self._stop.set()
        if self._reader is not None:
            self._reader.join(1.0)
        try:
            self.transport.close()
        finally:
            self._close_backend()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["Session", "RigError", "ConfigRefused", "BatchRecord", "Timing", "Endpoint", "Ticker", "KEY_ENV",
           "TICK_US", "load_key", "register_scheme"]
