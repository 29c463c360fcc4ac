"""Frames and messages of the Wallbot link protocol: the Python twin of lib/link.

Layout, fields, units and reason codes: docs/link-protocol.md (and lib/link/src/link.h).
Both sides are checked against test/vectors/link_vectors.txt.
"""
from __future__ import annotations

import hmac
import hashlib
import math
import struct
import zlib
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import ClassVar, Iterable

import numpy as np
from cobs import cobs

from host_tools.link.params import PARAM_RANGES, Param

VERSION = 4  # 4: PONG carries batch_top; 3: TELEMETRY carries line speed and paid-out length; 2: PONG carries seq_top, ordered commands, bounded jump
MOTORS = 5
BATCH_MAX_POINTS = 100
BATCH_PERIOD_MS = 10
HEADER_BYTES = 9
TAG_BYTES = 16
CRC_BYTES = 4
KEY_MAX_BYTES = 64
KEY_MIN_BYTES = 16  # 128 bits; a shorter key can be guessed over the link
SEQ_MAX_JUMP = 65536  # largest step above the highest accepted sequence (above 0 while empty)
BATCH_HEADER_BYTES = 12
MAX_PAYLOAD = BATCH_HEADER_BYTES + BATCH_MAX_POINTS * MOTORS * 4
MAX_RAW = HEADER_BYTES + MAX_PAYLOAD + TAG_BYTES + CRC_BYTES
MAX_ENCODED = MAX_RAW + MAX_RAW // 254 + 1 + 2  # COBS overhead, leading and trailing 0x00
FLAG_MAC = 0x01
FLAGS_KNOWN = 0x01
_HEADER = struct.Struct("<BBBIH")


class MsgType(IntEnum):
    FORCE_BATCH = 0x01
    ACK = 0x02
    TELEMETRY = 0x03
    IMU_SAMPLE = 0x04
    PING = 0x05
    PONG = 0x06
    CONFIG_GET = 0x07
    CONFIG_SET = 0x08
    CONFIG_VALUE = 0x09
    SAFE_HOLD = 0x0A
    CLEAR_FAULTS = 0x0B


COMMAND_TYPES = frozenset({MsgType.FORCE_BATCH, MsgType.CONFIG_GET, MsgType.CONFIG_SET, MsgType.SAFE_HOLD,
                           MsgType.CLEAR_FAULTS})


# Commands that change state: accepted only in strictly increasing sequence order (link_type_is_ordered).
ORDERED_TYPES = frozenset({MsgType.FORCE_BATCH, MsgType.CONFIG_SET, MsgType.SAFE_HOLD, MsgType.CLEAR_FAULTS})


def is_command(msg_type: int) -> bool:
    """True for the types that command the controller (they need a MAC)."""
    return msg_type in COMMAND_TYPES


def is_ordered(msg_type: int) -> bool:
    """True for the commands that change state (strictly increasing sequence numbers only)."""
    return msg_type in ORDERED_TYPES


class Reason(IntEnum):
    """Reason codes, identical to link_reason_t in lib/link/src/link.h."""
    OK = 0
    BAD_CRC = 1
    BAD_COBS = 2
    TOO_LONG = 3
    BAD_VERSION = 4
    UNKNOWN_TYPE = 5
    BAD_LENGTH = 6
    STALE_SEQUENCE = 7
    BAD_MAC = 8
    MAC_REQUIRED = 9
    NON_FINITE = 10
    OUT_OF_RANGE = 11
    BAD_PERIOD = 12
    START_TICK_PAST = 13
    BUFFER_BUSY = 14
    UNKNOWN_PARAM = 15
    BAD_FLAGS = 16
    SAFE_HOLD_ACTIVE = 17
    BAD_SEGMENT = 18
    FAULT_LATCHED = 19
    STALE_BATCH_ID = 20
    START_TICK_FAR = 21
    FAULT_PERSISTS = 22
    SEQUENCE_JUMP = 23


class LinkError(Exception):
    """The protocol's one error: carries the reason code and, when the header
    was readable, the type and sequence number of the offending frame."""

    def __init__(self, reason: Reason, detail: str = "", msg_type: int = 0, seq: int = 0) -> None:
        self.reason = Reason(reason)
        self.msg_type = msg_type
        self.seq = seq
        super().__init__(f"{self.reason.name}: {detail}" if detail else self.reason.name)


# Param and PARAM_RANGES come from host_tools/link/params.py, generated from lib/link/params.toml
# (tools/gen_link_params.py).


class State(IntEnum):
    IDLE = 0
    RUNNING = 1
    HOLDING = 2
    SAFE_HOLD = 3
    FAULT = 4


class FaultBit:
    """Bit positions in Telemetry.fault_flags (per motor: base + index 0..4)."""
    OVERCURRENT_BASE = 0
    STUCK_SENSOR_BASE = 5
    SLACK_WIRE_BASE = 10
    LINK_LOSS = 1 << 15
    UNDERRUN = 1 << 16
    COMMANDED_HOLD = 1 << 17


TELEM_UNAUTH_ALLOWED = 0x01
IMU_KIND_WIRE_DIRECTION = 0
IMU_KIND_TILT = 1
IMU_MAGNITUDE_OK = 0x01
_PI_F32 = float(np.float32(3.14159265))


def _f32(v: float) -> float:
    return float(np.float32(v))


def _f32s(values: Iterable[float]) -> tuple[float, ...]:
    """Each value rounded to float32 as _f32 does, in one struct round trip (the decoder's hot path:
    a telemetry frame a tick); a value struct refuses (beyond float32's range, where numpy gives
    inf) takes _f32's way, so the result is _f32's for every input."""
    values = tuple(values)
    st = _F32_STRUCTS.get(len(values))
    if st is None:
        st = _F32_STRUCTS[len(values)] = struct.Struct(f"<{len(values)}f")
    try:
        return st.unpack(st.pack(*values))
    except (OverflowError, struct.error):
        return tuple(_f32(v) for v in values)


_F32_STRUCTS: dict[int, struct.Struct] = {}


def _finite(*values: float) -> None:
    """NON_FINITE unless every value is finite. The values are float32 (the messages round them):
    their sum cannot overflow a double, so it is non-finite exactly when one of them is."""
    if not math.isfinite(sum(values)):
        raise LinkError(Reason.NON_FINITE)


def _check_len(payload: bytes, n: int) -> None:
    if len(payload) != n:
        raise LinkError(Reason.BAD_LENGTH, f"payload {len(payload)} bytes, expected {n}")


# ---- messages --------------------------------------------------------------
class Message:
    """Base of all payloads. pack() validates and serialises; unpack() parses and validates."""
    TYPE: ClassVar[MsgType]

    def pack(self) -> bytes:
        raise NotImplementedError

    @classmethod
    def unpack(cls, payload: bytes) -> "Message":
        raise NotImplementedError


@dataclass
class ForceBatch(Message):
    """batch_id, start_tick (10 ms ticks), period_ms (10) and forces (n_points x 5, N; < 0 pays out)."""
    TYPE: ClassVar[MsgType] = MsgType.FORCE_BATCH
    batch_id: int
    start_tick: int
    forces_n: np.ndarray
    period_ms: int = BATCH_PERIOD_MS
    max_force_n: float = 3000.0  # validation limit (firmware: TENSION_MAX_N), not on the wire

    def __post_init__(self) -> None:
        self.forces_n = np.asarray(self.forces_n, dtype="<f4")

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, ForceBatch) and (self.batch_id, self.start_tick, self.period_ms)
                == (other.batch_id, other.start_tick, other.period_ms)
                and self.forces_n.shape == other.forces_n.shape
                and self.forces_n.tobytes() == other.forces_n.tobytes())

    @staticmethod
    def _check(period_ms: int, forces: np.ndarray, max_force_n: float) -> None:
        n = forces.shape[0]
        if not 1 <= n <= BATCH_MAX_POINTS or forces.shape[1:] != (MOTORS,):
            raise LinkError(Reason.OUT_OF_RANGE, f"{forces.shape} points, need 1..100 x 5")
        if period_ms != BATCH_PERIOD_MS:
            raise LinkError(Reason.BAD_PERIOD, f"period {period_ms} ms")
        flat = forces.reshape(-1)
        bad_nonfinite = ~np.isfinite(flat)
        with np.errstate(invalid="ignore"):
            bad = bad_nonfinite | (np.abs(flat) > np.float32(max_force_n))
        if bad.any():
            i = int(np.argmax(bad))
            if bad_nonfinite[i]:
                raise LinkError(Reason.NON_FINITE, f"value {i}")
            raise LinkError(Reason.OUT_OF_RANGE, f"value {i} = {flat[i]} N beyond +-{max_force_n} N")

    def pack(self) -> bytes:
        if self.forces_n.ndim != 2:
            raise LinkError(Reason.OUT_OF_RANGE, "forces must be n_points x 5")
        self._check(self.period_ms, self.forces_n, self.max_force_n)
        return (struct.pack("<IIHH", self.batch_id, self.start_tick, self.period_ms, self.forces_n.shape[0])
                + self.forces_n.tobytes())

    @classmethod
    def unpack(cls, payload: bytes, max_force_n: float = 3000.0) -> "ForceBatch":
        if len(payload) < BATCH_HEADER_BYTES:
            raise LinkError(Reason.BAD_LENGTH, "shorter than a batch header")
        batch_id, start_tick, period, n = struct.unpack_from("<IIHH", payload)
        if not 1 <= n <= BATCH_MAX_POINTS:
            raise LinkError(Reason.OUT_OF_RANGE, f"n_points {n}")
        _check_len(payload, BATCH_HEADER_BYTES + n * MOTORS * 4)
        forces = np.frombuffer(payload, dtype="<f4", offset=BATCH_HEADER_BYTES).reshape(n, MOTORS).copy()
        cls._check(period, forces, max_force_n)
        return cls(batch_id, start_tick, forces, period, max_force_n)


@dataclass
class Ack(Message):
    TYPE: ClassVar[MsgType] = MsgType.ACK
    acked_type: int
    reason: Reason
    acked_seq: int
    batch_id: int = 0
    _S: ClassVar[struct.Struct] = struct.Struct("<BBII")

    def pack(self) -> bytes:
        if self.reason not in Reason._value2member_map_:
            raise LinkError(Reason.OUT_OF_RANGE, f"reason {self.reason}")
        return self._S.pack(self.acked_type, self.reason, self.acked_seq, self.batch_id)

    @classmethod
    def unpack(cls, payload: bytes) -> "Ack":
        _check_len(payload, cls._S.size)
        t, r, seq, bid = cls._S.unpack(payload)
        if r not in Reason._value2member_map_:
            raise LinkError(Reason.OUT_OF_RANGE, f"reason {r}")
        return cls(t, Reason(r), seq, bid)


_DIRECTIONS = frozenset((-1, 0, 1))


@dataclass
class Telemetry(Message):
    TYPE: ClassVar[MsgType] = MsgType.TELEMETRY
    tick: int
    timestamp_us: int
    current_a: tuple[float, ...]
    duty: tuple[int, ...]
    direction: tuple[int, ...]
    target_force_n: tuple[float, ...]
    batch_id: int
    batch_index: int  # 0..99, 0xFFFF none
    underruns: int
    state: State
    fault_flags: int
    link_flags: int
    # Sensorless, per winch (lib/motor_model): wire speed at the drum, m/s (+ reel in, - pay out),
    # and wire paid out since the controller's start, m (+ the wire got longer).
    line_speed_m_s: tuple[float, ...] = (0.0,) * MOTORS
    paid_out_m: tuple[float, ...] = (0.0,) * MOTORS
    _S: ClassVar[struct.Struct] = struct.Struct("<IQ5f5B5b5fIHIBIB5f5f")

    def __post_init__(self) -> None:  # floats as the wire holds them, so equality is exact
        self.current_a = _f32s(self.current_a)
        self.target_force_n = _f32s(self.target_force_n)
        self.line_speed_m_s = _f32s(self.line_speed_m_s)
        self.paid_out_m = _f32s(self.paid_out_m)
        self.duty, self.direction = tuple(self.duty), tuple(self.direction)

    def _check(self) -> None:
        _finite(*self.current_a, *self.target_force_n, *self.line_speed_m_s, *self.paid_out_m)
        if ((self.duty and not (min(self.duty) >= 0 and max(self.duty) <= 254))
                or not _DIRECTIONS.issuperset(self.direction)
                or not (self.batch_index < BATCH_MAX_POINTS or self.batch_index == 0xFFFF)
                or self.state not in State._value2member_map_):
            raise LinkError(Reason.OUT_OF_RANGE, "telemetry field out of range")

    def pack(self) -> bytes:
        if not all(len(v) == MOTORS for v in (self.current_a, self.duty, self.direction, self.target_force_n,
                                              self.line_speed_m_s, self.paid_out_m)):
            raise LinkError(Reason.BAD_LENGTH, "per-motor fields need 5 values")
        self._check()
        return self._S.pack(self.tick, self.timestamp_us, *self.current_a, *self.duty, *self.direction,
                            *self.target_force_n, self.batch_id, self.batch_index, self.underruns,
                            self.state, self.fault_flags, self.link_flags, *self.line_speed_m_s, *self.paid_out_m)

    @classmethod
    def unpack(cls, payload: bytes) -> "Telemetry":
        _check_len(payload, cls._S.size)
        v = cls._S.unpack(payload)
        # The wire's floats are float32 already, so __init__'s rounding (__post_init__) would give
        # them back unchanged: the fields are set as they come (a telemetry frame a tick is decoded).
        t = cls.__new__(cls)
        t.__dict__.update(zip(_TELEMETRY_FIELDS, (v[0], v[1], v[2:7], v[7:12], v[12:17], v[17:22], v[22], v[23],
                                                  v[24], v[25], v[26], v[27], v[28:33], v[33:38])))
        t._check()
        t.state = State._value2member_map_[t.state]   # State(t.state), checked just above
        return t


_TELEMETRY_FIELDS = tuple(f.name for f in fields(Telemetry))


@dataclass
class ImuSample(Message):
    TYPE: ClassVar[MsgType] = MsgType.IMU_SAMPLE
    node_id: int
    sample_seq: int
    timestamp_us: int
    kind: int                    # IMU_KIND_WIRE_DIRECTION (v unit vector) or IMU_KIND_TILT (tilt, rotation rad)
    v: tuple[float, float, float]
    magnitude_g: float
    flags: int                   # IMU_MAGNITUDE_OK
    _S: ClassVar[struct.Struct] = struct.Struct("<BIQB3ffB")

    def __post_init__(self) -> None:
        self.v = (_f32(self.v[0]), _f32(self.v[1]), _f32(self.v[2]))
        self.magnitude_g = _f32(self.magnitude_g)

    def _check(self) -> None:
        v = np.asarray(self.v, dtype=np.float32)
        _finite(*self.v, self.magnitude_g)
        if self.node_id == 0xFF or self.kind not in (IMU_KIND_WIRE_DIRECTION, IMU_KIND_TILT):
            raise LinkError(Reason.OUT_OF_RANGE, "node id or kind")
        if not 0.0 <= self.magnitude_g <= 16.0:
            raise LinkError(Reason.OUT_OF_RANGE, "magnitude")
        if self.kind == IMU_KIND_WIRE_DIRECTION:
            norm = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])  # float32, as the C side
            if abs(norm - np.float32(1.0)) > np.float32(0.01):
                raise LinkError(Reason.OUT_OF_RANGE, f"|v| = {norm}, not a unit vector")
        elif np.any(np.abs(v) > np.float32(_PI_F32)):
            raise LinkError(Reason.OUT_OF_RANGE, "angle beyond pi")

    def pack(self) -> bytes:
        self._check()
        return self._S.pack(self.node_id, self.sample_seq, self.timestamp_us, self.kind, *self.v,
                            self.magnitude_g, self.flags)

    @classmethod
    def unpack(cls, payload: bytes) -> "ImuSample":
        _check_len(payload, cls._S.size)
        v = cls._S.unpack(payload)
        s = cls.__new__(cls)          # float32 from the wire: set as they come, as Telemetry.unpack
        s.__dict__.update(node_id=v[0], sample_seq=v[1], timestamp_us=v[2], kind=v[3], v=v[4:7], magnitude_g=v[7],
                          flags=v[8])
        s._check()
        return s


@dataclass
class Ping(Message):
    TYPE: ClassVar[MsgType] = MsgType.PING
    host_time_us: int

    def pack(self) -> bytes:
        return struct.pack("<Q", self.host_time_us)

    @classmethod
    def unpack(cls, payload: bytes) -> "Ping":
        _check_len(payload, 8)
        return cls(*struct.unpack("<Q", payload))


@dataclass
class Pong(Message):
    """seq_top: the highest sequence number the device accepted from its host this session
    (0 if none); a new host numbers its frames from seq_top + 1. batch_top: the last batch id
    the controller accepted since boot (0 if none); a new host numbers its batches from it + 1."""
    TYPE: ClassVar[MsgType] = MsgType.PONG
    host_time_us: int
    device_time_us: int
    device_tick: int
    session: int
    seq_top: int = 0
    batch_top: int = 0
    _S: ClassVar[struct.Struct] = struct.Struct("<QQIIII")

    def pack(self) -> bytes:
        return self._S.pack(self.host_time_us, self.device_time_us, self.device_tick, self.session, self.seq_top,
                            self.batch_top)

    @classmethod
    def unpack(cls, payload: bytes) -> "Pong":
        _check_len(payload, cls._S.size)
        return cls(*cls._S.unpack(payload))


def _param(param_id: int) -> Param:
    if param_id not in Param._value2member_map_:
        raise LinkError(Reason.UNKNOWN_PARAM, f"parameter {param_id}")
    return Param(param_id)


@dataclass
class ConfigGet(Message):
    TYPE: ClassVar[MsgType] = MsgType.CONFIG_GET
    param_id: int

    def pack(self) -> bytes:
        return struct.pack("<H", _param(self.param_id))

    @classmethod
    def unpack(cls, payload: bytes) -> "ConfigGet":
        _check_len(payload, 2)
        return cls(_param(struct.unpack("<H", payload)[0]))


@dataclass
class ConfigSet(Message):
    """Parameter id and value in its unit, inside PARAM_RANGES."""
    TYPE: ClassVar[MsgType] = MsgType.CONFIG_SET
    param_id: int
    value: float

    def __post_init__(self) -> None:
        self.value = _f32(self.value)

    def _check(self) -> None:
        lo, hi = PARAM_RANGES[_param(self.param_id)]
        _finite(self.value)
        if not lo <= self.value <= hi:
            raise LinkError(Reason.OUT_OF_RANGE, f"{Param(self.param_id).name} = {self.value} not in [{lo}, {hi}]")

    def pack(self) -> bytes:
        self._check()
        return struct.pack("<Hf", self.param_id, self.value)

    @classmethod
    def unpack(cls, payload: bytes) -> "ConfigSet":
        _check_len(payload, 6)
        m = cls(*struct.unpack("<Hf", payload))
        m._check()
        m.param_id = Param(m.param_id)
        return m


@dataclass
class ConfigValue(ConfigSet):
    """The controller's answer to CONFIG_GET and CONFIG_SET: the value now in force."""
    TYPE: ClassVar[MsgType] = MsgType.CONFIG_VALUE


@dataclass
class SafeHold(Message):
    TYPE: ClassVar[MsgType] = MsgType.SAFE_HOLD
    hold: int = 1    # 1 enter safe-hold, 0 leave it
    cause: int = 0   # 0 operator, 1 planner, 2 harness

    def pack(self) -> bytes:
        if self.hold not in (0, 1):
            raise LinkError(Reason.OUT_OF_RANGE, f"hold {self.hold}")
        return struct.pack("<BB", self.hold, self.cause)

    @classmethod
    def unpack(cls, payload: bytes) -> "SafeHold":
        _check_len(payload, 2)
        m = cls(*struct.unpack("<BB", payload))
        m.pack()  # same checks
        return m


@dataclass
class ClearFaults(Message):
    """Clears the controller's latched faults (no payload); refused while a fault's cause persists."""
    TYPE: ClassVar[MsgType] = MsgType.CLEAR_FAULTS

    def pack(self) -> bytes:
        return b""

    @classmethod
    def unpack(cls, payload: bytes) -> "ClearFaults":
        _check_len(payload, 0)
        return cls()


MESSAGE_CLASSES: dict[MsgType, type[Message]] = {
    cls.TYPE: cls for cls in (ForceBatch, Ack, Telemetry, ImuSample, Ping, Pong, ConfigGet, ConfigSet,
                              ConfigValue, SafeHold, ClearFaults)
}


# ---- authentication and replay ---------------------------------------------
@dataclass
class Auth:
    """Pre-shared key (16..64 bytes) and the controller's session id (announced in PONG).
    tag = HMAC-SHA-256(key, session u32 LE || raw frame before the tag)[:16]."""
    key: bytes
    session: int = 0

    def __post_init__(self) -> None:
        if not KEY_MIN_BYTES <= len(self.key) <= KEY_MAX_BYTES:
            raise LinkError(Reason.OUT_OF_RANGE,
                            f"link key is {len(self.key)} bytes; it must be {KEY_MIN_BYTES}..{KEY_MAX_BYTES}")

    def tag(self, body: bytes) -> bytes:
        return hmac.digest(self.key, struct.pack("<I", self.session) + body, hashlib.sha256)[:TAG_BYTES]


@dataclass
class ReplayWindow:
    """The sequence rules for authenticated frames, as link_replay_t: each number accepted once,
    at most 32 behind the highest (a bitmap) and at most SEQ_MAX_JUMP above it (above 0 while
    empty); ordered types also strictly above the last ordered one accepted."""
    top: int = 0
    seen: int = 0
    started: bool = False
    cmd_top: int = 0
    cmd_started: bool = False

    def check(self, msg_type: int, seq: int) -> Reason:
        top = self.top if self.started else 0
        if seq - top > SEQ_MAX_JUMP:
            return Reason.SEQUENCE_JUMP
        if is_ordered(msg_type) and self.cmd_started and seq <= self.cmd_top:
            return Reason.STALE_SEQUENCE
        if not self.started or seq > self.top:
            return Reason.OK
        back = self.top - seq - 1
        return Reason.OK if 0 <= back < 32 and not (self.seen >> back) & 1 else Reason.STALE_SEQUENCE

    def accept(self, msg_type: int, seq: int) -> None:
        if is_ordered(msg_type):
            self.cmd_started, self.cmd_top = True, seq
        if not self.started:
            self.started, self.top, self.seen = True, seq, 0
        elif seq > self.top:
            shift = seq - self.top
            self.seen = ((self.seen << shift) | (1 << (shift - 1))) & 0xFFFFFFFF if shift <= 32 else 0
            self.top = seq
        else:
            self.seen |= 1 << (self.top - seq - 1)

    @property
    def reported_top(self) -> int:
        """What a PONG reports as seq_top: the highest accepted, 0 while empty."""
        return self.top if self.started else 0


# ---- frames ----------------------------------------------------------------
@dataclass
class Frame:
    """A validated frame: header fields and the raw payload (parse it with message())."""
    msg_type: MsgType
    seq: int
    payload: bytes
    flags: int = 0
    authenticated: bool = False  # tag verified (or bench mode): only such frames may change anything

    def message(self, max_force_n: float = 3000.0) -> Message:
        """Parses and validates the payload; raises LinkError with the frame's type and seq."""
        try:
            if self.msg_type == MsgType.FORCE_BATCH:
                return ForceBatch.unpack(self.payload, max_force_n)
            return MESSAGE_CLASSES[self.msg_type].unpack(self.payload)
        except LinkError as e:
            raise LinkError(e.reason, str(e), self.msg_type, self.seq) from None


class Encoder:
    """Sender side: numbers frames from first_seq and tags them when auth is given."""

    def __init__(self, auth: Auth | None = None, first_seq: int = 0) -> None:
        self.auth = auth
        self.next_seq = first_seq

    def frame(self, msg_type: int, payload: bytes) -> bytes:
        """Wire bytes (0x00 + COBS + 0x00) of one frame around an already packed payload. The
        leading delimiter ends any garbage before it, so the frame is never glued to it."""
        if msg_type not in MsgType._value2member_map_ or len(payload) > MAX_PAYLOAD:
            raise LinkError(Reason.UNKNOWN_TYPE if len(payload) <= MAX_PAYLOAD else Reason.TOO_LONG)
        flags = FLAG_MAC if self.auth else 0
        body = _HEADER.pack(VERSION, msg_type, flags, self.next_seq, len(payload)) + payload
        if self.auth:
            body += self.auth.tag(body)
        raw = body + struct.pack("<I", zlib.crc32(body))
        self.next_seq += 1
        return b"\x00" + cobs.encode(raw) + b"\x00"

    def encode(self, msg: Message) -> bytes:
        return self.frame(msg.TYPE, msg.pack())


class Decoder:
    """Receiver side: splits a byte stream at 0x00, validates each frame as
    link_decoder_feed does (COBS, size, CRC, version, flags, length, type, MAC,
    sequence) and keeps the replay window."""

    def __init__(self, auth: Auth | None = None, allow_unauthenticated: bool = False) -> None:
        self.auth = auth
        self.allow_unauthenticated = allow_unauthenticated  # BENCH ONLY; see docs/link-protocol.md
        self.replay = ReplayWindow()
        self._buf = bytearray()
        self._overflow = False

    def feed(self, data: bytes) -> list[Frame | LinkError]:
        """Every frame completed by data, in order: a Frame or the LinkError it was rejected with."""
        out: list[Frame | LinkError] = []
        for chunk_end in _split_keep(data):
            piece, ended = chunk_end
            if len(self._buf) + len(piece) > _BUF_CAP:
                self._overflow = True
            if not self._overflow:
                self._buf += piece
            if ended:
                if self._buf or self._overflow:
                    try:
                        out.append(self._frame(bytes(self._buf), self._overflow))
                    except LinkError as e:
                        out.append(e)
                self._buf.clear()
                self._overflow = False
        return out

    def decode(self, encoded: bytes) -> Frame:
        """One frame (COBS bytes, with or without its leading and trailing 0x00); raises LinkError."""
        if encoded.startswith(b"\x00"):
            encoded = encoded[1:]
        if encoded.endswith(b"\x00"):
            encoded = encoded[:-1]
        if b"\x00" in encoded or not encoded:
            raise LinkError(Reason.BAD_COBS, "not exactly one frame")
        return self._frame(encoded, len(encoded) > _BUF_CAP)

    def _frame(self, encoded: bytes, overflow: bool) -> Frame:
        raw = None
        if not overflow and len(encoded) <= MAX_RAW:
            # COBS never decodes to more bytes than it has, so this frame cannot be TOO_LONG and
            # only its completeness is in question: cobs.decode (C) answers that at once, where
            # counting the blocks in Python cost more than the rest of the decode.
            try:
                raw = cobs.decode(encoded)
            except cobs.DecodeError:
                raw = None
        if raw is None:
            decoded_len, complete = _cobs_extent(encoded)
            if overflow or decoded_len > MAX_RAW:
                raise LinkError(Reason.TOO_LONG, f"{decoded_len} bytes")
            if not complete:
                raise LinkError(Reason.BAD_COBS)
            raw = cobs.decode(encoded)
        if len(raw) < HEADER_BYTES + CRC_BYTES:
            raise LinkError(Reason.BAD_LENGTH, "shorter than header + CRC")
        if zlib.crc32(memoryview(raw)[:-CRC_BYTES]) != _CRC.unpack_from(raw, len(raw) - CRC_BYTES)[0]:
            raise LinkError(Reason.BAD_CRC)
        version, msg_type, flags, seq, length = _HEADER.unpack_from(raw)
        # The checks in link_decoder_feed's order; a refusal carries the frame's type and seq.
        if version != VERSION:
            raise LinkError(Reason.BAD_VERSION, f"version {version}", msg_type, seq)
        if flags & ~FLAGS_KNOWN:
            raise LinkError(Reason.BAD_FLAGS, f"flags 0x{flags:02x}", msg_type, seq)
        tagged = flags & FLAG_MAC
        body = HEADER_BYTES + length
        if length > MAX_PAYLOAD or len(raw) != body + (TAG_BYTES if tagged else 0) + CRC_BYTES:
            raise LinkError(Reason.BAD_LENGTH, f"length field {length}, frame {len(raw)} bytes", msg_type, seq)
        kind = _MSG_TYPE_OF.get(msg_type)      # the member itself (MsgType(msg_type) runs Python code)
        if kind is None:
            raise LinkError(Reason.UNKNOWN_TYPE, f"type {msg_type}", msg_type, seq)
        if tagged:
            if self.auth is None or not hmac.compare_digest(self.auth.tag(raw[:body]), raw[body:body + TAG_BYTES]):
                raise LinkError(Reason.BAD_MAC, "", msg_type, seq)
        elif kind in COMMAND_TYPES and not self.allow_unauthenticated:
            raise LinkError(Reason.MAC_REQUIRED, kind.name, msg_type, seq)
        # Only authenticated frames are held to the sequence rules and move the window: an
        # untagged frame can change nothing, so its number is not checked.
        authenticated = bool(tagged) or self.allow_unauthenticated
        if authenticated:
            seq_ok = self.replay.check(msg_type, seq)
            if seq_ok != Reason.OK:
                raise LinkError(seq_ok, f"seq {seq}", msg_type, seq)
            self.replay.accept(msg_type, seq)
        return Frame(kind, seq, raw[HEADER_BYTES:body], flags, authenticated)


_CRC = struct.Struct("<I")
_MSG_TYPE_OF: dict[int, MsgType] = dict(MsgType._value2member_map_)  # type: ignore[arg-type]


# Garbage longer than this before a delimiter is dropped unread (any frame this
# long decodes to more than MAX_RAW bytes, so it is TOO_LONG either way).
_BUF_CAP = 4 * MAX_ENCODED


def _cobs_extent(encoded: bytes) -> tuple[int, bool]:
    """Decoded length of a COBS frame and whether its last block is complete,
    counted as link_decoder_feed does (so TOO_LONG and BAD_COBS agree with C)."""
    length, pos, prev, n = 0, 0, 0, len(encoded)
    while pos < n:
        code = encoded[pos]
        if prev and prev != 0xFF:
            length += 1
        avail = n - pos - 1
        if avail < code - 1:
            return length + avail, False
        length += code - 1
        pos += code
        prev = code
    return length, True


def _split_keep(data: bytes) -> Iterable[tuple[bytes, bool]]:
    """Pieces of data between delimiters: (piece, True) for each 0x00, then the tail (tail, False)."""
    parts = data.split(b"\x00")
    for p in parts[:-1]:
        yield p, True
    yield parts[-1], False
