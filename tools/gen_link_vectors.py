"""Generates test/vectors/link_vectors.txt, the link protocol's shared test vectors.

    .venv/bin/python tools/gen_link_vectors.py          # rewrite the file
    .venv/bin/python tools/gen_link_vectors.py --check  # exit 1 if the file is out of date

Both test/test_link (Unity, C) and host_tools/tests/test_link_vectors.py (pytest) read
the file. Format, one record a line, fields separated by single spaces:

    key HEX                       pre-shared key of every vector
    session N                     session id mixed into every MAC
    max_force_n F                 force limit for batch validation
    encode NAME TYPE SEQ TAGGED V1 V2 ...   a valid message: its fields in the
                                  order of the C struct (floats as %.9g)
    bytes HEX                     the exact wire bytes of the encode line above
    stream NAME POLICY R1,R2,... HEX   bytes fed to a fresh decoder (POLICY auth:
                                  MAC required, unauth: allow_unauthenticated);
                                  Rk is the result of the k-th frame: its
                                  decoder reason, or for an accepted frame the
                                  reason its payload parse returns (OK if valid)
    reason CODE NAME              every reason code of the wire and its name (codec.Reason), the
                                  names link_reason_name gives
    config_get ID R               the reason a CONFIG_GET payload naming parameter ID parses
                                  with (OK, or UNKNOWN_PARAM): every id of the table, the
                                  retired ones, 0, one past the last and beyond
    config_value ID V R           the reason a CONFIG_SET (and CONFIG_VALUE) payload (ID, float
                                  V) parses with: each parameter's range ends and the float32
                                  just outside them, NaN and infinities; V as %.9g (exact)

The expectations of every stream record are written below by hand; the
generator asserts that the Python codec agrees before writing anything.

It also writes test/vectors/can_vectors.txt, the CAN mapping's vectors (read
by test/test_link_can), from host_tools/link/can_map.py:

    segment NAME NODE NTH WIRE_HEX ID:DATA_HEX;...   the CAN frames NODE sends for
                                  the wire bytes of one frame, after NTH earlier
                                  frames of that type (transfer number NTH mod 16)
    reassemble NAME NODE ID:DATA_HEX;... EVENT,...   CAN frames received by NODE;
                                  EVENT per completed or refused transfer:
                                  OK:WIRE_HEX or the reason name; frames of NODE
                                  itself and ids not in the DBC are ignored
"""
from __future__ import annotations

import struct
import sys
import zlib
from pathlib import Path

import numpy as np
from cobs import cobs

TOP = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(TOP))

from host_tools.link import can_map, codec  # noqa: E402
from host_tools.link.params import PARAM_RANGES, Param  # noqa: E402
from host_tools.link.codec import (  # noqa: E402
    Ack, Auth, ClearFaults, ConfigGet, ConfigSet, ConfigValue, Decoder, Encoder, ForceBatch, ImuSample, LinkError,
    Message, MsgType, Ping, Pong, Reason, SafeHold, State, Telemetry,
)

OUT = TOP / "test" / "vectors" / "link_vectors.txt"
CAN_OUT = TOP / "test" / "vectors" / "can_vectors.txt"
CORPUS = TOP / "test" / "fuzz" / "corpus" / "link_decode"  # seeds of test/fuzz/fuzz_link_decode.c
MC_CORPUS = TOP / "test" / "fuzz" / "corpus" / "mc_link"  # seeds of test/fuzz/fuzz_mc_link.c: the commands
CAN_CORPUS = TOP / "test" / "fuzz" / "corpus" / "link_can"  # seeds of test/fuzz/fuzz_link_can.c
MC_SEEDS = ("bad_crc", "config_get", "config_set", "force_batch_full", "force_batch_one_point", "mac_required_batch",
            "ping", "replay_same_seq", "resync_after_garbage", "resync_glued_garbage", "safe_hold", "clear_faults",
            "unauth_batch_allowed", "ordered_release_after_hold", "sequence_jump_then_normal",
            "untagged_ping_any_seq")
KEY = bytes(range(0x40, 0x60))  # test key only; real keys are provisioned, never committed
SESSION = 0x5EED0001
MAX_FORCE_N = 3000.0
AUTH = Auth(KEY, SESSION)


def fmt(v: object) -> str:
    if isinstance(v, (float, np.floating)):
        return "%.9g" % float(np.float32(v))
    return str(int(v))  # type: ignore[call-overload]


def values(msg: Message) -> list[object]:
    """A message's fields in the order of its C struct (what the C test fills)."""
    if isinstance(msg, ForceBatch):
        return [msg.batch_id, msg.start_tick, msg.period_ms, msg.forces_n.shape[0], *msg.forces_n.reshape(-1)]
    if isinstance(msg, Ack):
        return [msg.acked_type, msg.reason, msg.acked_seq, msg.batch_id]
    if isinstance(msg, Telemetry):
        return [msg.tick, msg.timestamp_us, *msg.current_a, *msg.duty, *msg.direction, *msg.target_force_n,
                msg.batch_id, msg.batch_index, msg.underruns, msg.state, msg.fault_flags, msg.link_flags,
                *msg.line_speed_m_s, *msg.paid_out_m]
    if isinstance(msg, ImuSample):
        return [msg.node_id, msg.sample_seq, msg.timestamp_us, msg.kind, *msg.v, msg.magnitude_g, msg.flags]
    if isinstance(msg, Ping):
        return [msg.host_time_us]
    if isinstance(msg, Pong):
        return [msg.host_time_us, msg.device_time_us, msg.device_tick, msg.session, msg.seq_top, msg.batch_top]
    if isinstance(msg, ConfigGet):
        return [msg.param_id]
    if isinstance(msg, ConfigSet):  # and ConfigValue
        return [msg.param_id, msg.value]
    if isinstance(msg, SafeHold):
        return [msg.hold, msg.cause]
    if isinstance(msg, ClearFaults):
        return []
    raise TypeError(msg)


def batch_forces(n: int) -> np.ndarray:
    """Deterministic set-points covering tension, hold (0) and pay-out (< 0)."""
    i = np.arange(n * 5, dtype=np.float64)
    f = 500.0 + 2400.0 * ((i * 37.0) % 101.0) / 100.0 + 0.125 * (i % 8)
    f[::13] = 0.0
    f[5::17] = -1.0
    return f.astype(np.float32).reshape(n, 5)


def dense_forces(n: int) -> np.ndarray:
    """Set-points with no zero byte on the wire, so COBS runs fill whole 254-byte blocks (code 0xFF)."""
    f = (600.0 + 2300.0 * ((np.arange(n * 5) * 0.6180339887) % 1.0)).astype(np.float32)
    for i in range(f.size):
        while b"\x00" in f[i:i + 1].tobytes():
            f[i] = np.nextafter(f[i], np.float32(3000.0))
    return f.reshape(n, 5)


def valid_messages() -> list[tuple[str, Message, bool]]:
    """(name, message, tagged): every message type, a full batch, a short one, both tag states."""
    return [
        ("force_batch_full", ForceBatch(0x01020304, 123456, batch_forces(100)), True),
        ("force_batch_one_point", ForceBatch(7, 0, batch_forces(1)), True),
        ("force_batch_untagged", ForceBatch(8, 100, batch_forces(3)), False),
        ("force_batch_dense", ForceBatch(0x11223344, 0x55667788, dense_forces(100)), True),
        ("ack_ok", Ack(MsgType.FORCE_BATCH, Reason.OK, 41, 0x01020304), False),
        ("ack_reject", Ack(MsgType.FORCE_BATCH, Reason.START_TICK_PAST, 42, 9), True),
        ("ack_fault_latched", Ack(MsgType.FORCE_BATCH, Reason.FAULT_LATCHED, 43, 10), False),
        ("ack_stale_batch_id", Ack(MsgType.FORCE_BATCH, Reason.STALE_BATCH_ID, 44, 11), False),
        ("ack_start_tick_far", Ack(MsgType.FORCE_BATCH, Reason.START_TICK_FAR, 45, 12), False),
        ("telemetry", Telemetry(1000, 10_000_123_456, (10.25, -3.5, 0.0, 38.96875, 7.0), (254, 12, 0, 150, 3),
                                (1, -1, 0, 1, 1), (2000.0, -1.0, 0.0, 2849.5, 512.25), 0x01020304, 37, 5,
                                State.RUNNING, (1 << 3) | (1 << 12), 1, (0.015625, -0.0234375, 0.0, 0.0078125, -0.001),
                                (-0.25, 1.5, 0.0, -3.0e-6, 12.345678)), True),
        ("imu_wire", ImuSample(2, 77, 5_000_000, 0, (0.6, 0.0, -0.8), 1.0, 1), False),
        ("imu_tilt", ImuSample(3, 78, 5_000_100, 1, (0.125, -0.0625, 0.0), 0.98, 0), True),
        ("ping", Ping(1_700_000_000_000_123), False),
        ("pong", Pong(1_700_000_000_000_123, 987_654_321, 98765, SESSION, 0xFEDC_BA98, 0x7654_3210), True),
        ("config_get", ConfigGet(codec.Param.KI), True),
        ("config_set", ConfigSet(codec.Param.KP, 0.0065), True),
        ("config_value", ConfigValue(codec.Param.KI, 1.3072), False),
        ("config_set_slack_force", ConfigSet(codec.Param.SLACK_FORCE_N, 120.0), True),
        ("config_set_slack_time", ConfigSet(codec.Param.SLACK_TIME_MS, 3000.0), True),
        ("safe_hold", SafeHold(1, 2), True),
        ("clear_faults", ClearFaults(), True),
        ("ack_fault_persists", Ack(MsgType.CLEAR_FAULTS, Reason.FAULT_PERSISTS, 46, 0), False),
    ]


def raw_frame(msg_type: int, seq: int, payload: bytes, *, tag: bytes | None = None, version: int = codec.VERSION,
              flags: int | None = None, length: int | None = None, crc_fix: bool = True) -> bytes:
    """Wire bytes of a hand-built (possibly malformed) frame; CRC correct unless crc_fix is False."""
    fl = (codec.FLAG_MAC if tag is not None else 0) if flags is None else flags
    body = struct.pack("<BBBIH", version, msg_type, fl, seq, len(payload) if length is None else length) + payload
    if tag is not None:
        body += tag
    crc = zlib.crc32(body) if crc_fix else zlib.crc32(body) ^ 1
    return wire_of(body + struct.pack("<I", crc))


def wire_of(raw: bytes) -> bytes:
    """Wire bytes of a raw frame, delimited as every encoder writes them: 0x00 + COBS + 0x00."""
    return b"\x00" + cobs.encode(raw) + b"\x00"


def tagged(msg_type: int, seq: int, payload: bytes, auth: Auth = AUTH, **kw: object) -> bytes:
    body = struct.pack("<BBBIH", codec.VERSION, msg_type, codec.FLAG_MAC, seq, len(payload)) + payload
    return raw_frame(msg_type, seq, payload, tag=auth.tag(body), **kw)  # type: ignore[arg-type]


def batch_payload(n: int, period: int = 10, forces: np.ndarray | None = None, n_field: int | None = None) -> bytes:
    f = batch_forces(n) if forces is None else forces
    return struct.pack("<IIHH", 5, 1000, period, n if n_field is None else n_field) + f.astype("<f4").tobytes()


def streams() -> list[tuple[str, str, list[Reason], bytes]]:
    """(name, policy, expected results, bytes): every malformed case and the resync ones."""
    enc = lambda seq, msg, auth=AUTH: Encoder(auth, seq).encode(msg)  # noqa: E731
    ping = Ping(42)
    good = enc(10, ping)
    flipped = bytearray(cobs.decode(good[1:-1]))
    flipped[10] ^= 0x01
    bad_crc = wire_of(bytes(flipped))
    nan = batch_forces(2)
    nan[1, 3] = np.nan
    inf = batch_forces(2)
    inf[0, 0] = -np.inf
    over = batch_forces(2)
    over[1, 4] = 3000.5
    under = batch_forces(2)
    under[0, 2] = -3001.0
    bad_tag_body = bytearray(cobs.decode(enc(3, SafeHold(1, 0))[1:-1]))
    bad_tag_body[-5] ^= 0x80  # last tag byte
    bad_tag_body[-4:] = struct.pack("<I", zlib.crc32(bytes(bad_tag_body[:-4])))
    ok = [Reason.OK]
    R = Reason
    return [
        ("good_ping", "auth", ok, good),
        ("bad_crc", "auth", [R.BAD_CRC], bad_crc),
        ("bad_crc_flag", "auth", [R.BAD_CRC], raw_frame(MsgType.PING, 1, b"\0" * 8, crc_fix=False)),
        ("bad_cobs_truncated_block", "auth", [R.BAD_COBS], b"\x09\x01\x05\x00"),
        ("too_long", "auth", [R.TOO_LONG], wire_of(b"\x01" * (codec.MAX_RAW + 1))),
        ("too_long_garbage", "auth", [R.TOO_LONG], b"\x01" * 3000 + b"\x00"),
        ("too_short", "auth", [R.BAD_LENGTH], wire_of(b"\x01\x05\x00\x01")),
        ("bad_version", "auth", [R.BAD_VERSION], raw_frame(MsgType.PING, 1, b"\0" * 8, version=codec.VERSION + 1)),
        ("old_version", "auth", [R.BAD_VERSION], raw_frame(MsgType.PING, 1, b"\0" * 8, version=codec.VERSION - 1)),
        ("bad_flags", "auth", [R.BAD_FLAGS], raw_frame(MsgType.PING, 1, b"\0" * 8, flags=0x02)),
        ("unknown_type", "auth", [R.UNKNOWN_TYPE], raw_frame(0x42, 1, b"\0" * 8)),
        ("length_field_short", "auth", [R.BAD_LENGTH], raw_frame(MsgType.PING, 1, b"\0" * 8, length=7)),
        ("length_field_long", "auth", [R.BAD_LENGTH], raw_frame(MsgType.PING, 1, b"\0" * 8, length=9)),
        ("payload_length_ping", "auth", [R.BAD_LENGTH], raw_frame(MsgType.PING, 1, b"\0" * 7)),
        ("payload_length_batch", "auth", [R.BAD_LENGTH], tagged(MsgType.FORCE_BATCH, 1, batch_payload(3)[:-4])),
        ("batch_header_short", "auth", [R.BAD_LENGTH], tagged(MsgType.FORCE_BATCH, 1, b"\0" * 11)),
        ("mac_required_batch", "auth", [R.MAC_REQUIRED], raw_frame(MsgType.FORCE_BATCH, 1, batch_payload(2))),
        ("mac_required_safe_hold", "auth", [R.MAC_REQUIRED], enc(1, SafeHold(1, 0), None)),
        ("mac_required_config_set", "auth", [R.MAC_REQUIRED], enc(1, ConfigSet(codec.Param.KP, 0.01), None)),
        ("unauth_batch_allowed", "unauth", ok, raw_frame(MsgType.FORCE_BATCH, 1, batch_payload(2))),
        ("bad_mac_wrong_key", "auth", [R.BAD_MAC], enc(1, SafeHold(1, 0), Auth(b"not the key, another one", SESSION))),
        ("bad_mac_wrong_session", "auth", [R.BAD_MAC], enc(1, SafeHold(1, 0), Auth(KEY, SESSION + 1))),
        ("bad_mac_flipped_tag", "auth", [R.BAD_MAC], wire_of(bytes(bad_tag_body))),
        ("bad_mac_on_unauth_link", "unauth", [R.BAD_MAC], enc(1, Ping(1), Auth(b"some other key, 16+ bytes", 0))),
        ("replay_same_seq", "auth", [R.OK, R.STALE_SEQUENCE], enc(20, SafeHold(1, 0)) * 2),
        ("replay_older_in_window", "auth", [R.OK, R.OK, R.OK, R.STALE_SEQUENCE],
         enc(20, ping) + enc(25, ping) + enc(22, ping) + enc(22, ping)),
        ("stale_beyond_window", "auth", [R.OK, R.STALE_SEQUENCE], enc(100, ping) + enc(67, ping)),
        ("edge_of_window", "auth", [R.OK, R.OK], enc(100, ping) + enc(68, ping)),
        ("untagged_does_not_advance", "auth", [R.OK, R.OK], enc(900, ping, None) + enc(5, ping)),
        # untagged frames change nothing, so their numbers are not checked (a discovery PING works
        # whatever the window holds)
        ("untagged_ping_any_seq", "auth", [R.OK, R.OK, R.OK, R.OK],
         enc(100, ping) + enc(3, ping, None) + enc(100, ping, None) + enc(0xFFFFFFFF, ping, None)),
        # state-changing commands only in strictly increasing order: a release n held back and
        # delivered after the hold n+1 is refused; an order-insensitive PING fills the gap
        ("ordered_release_after_hold", "auth", [R.OK, R.STALE_SEQUENCE],
         enc(11, SafeHold(1, 0)) + enc(10, SafeHold(0, 0))),
        ("ordered_batch_after_config_set", "auth", [R.OK, R.STALE_SEQUENCE],
         enc(11, ConfigSet(codec.Param.KP, 0.01)) + tagged(MsgType.FORCE_BATCH, 10, batch_payload(2))),
        ("ordered_config_set_after_batch", "auth", [R.OK, R.STALE_SEQUENCE],
         tagged(MsgType.FORCE_BATCH, 11, batch_payload(2)) + enc(10, ConfigSet(codec.Param.KP, 0.01))),
        ("unordered_fill_gap", "auth", [R.OK, R.OK, R.OK, R.OK],
         enc(11, SafeHold(1, 0)) + enc(10, ping) + enc(9, ConfigGet(codec.Param.KI)) + enc(12, SafeHold(0, 0))),
        ("ordered_after_later_ping", "auth", [R.OK, R.OK, R.OK],
         enc(10, SafeHold(1, 0)) + enc(14, ping) + enc(12, SafeHold(0, 0))),
        # one frame cannot use up the sequence space: at most SEQ_MAX_JUMP above the highest accepted
        ("sequence_jump_first_frame", "auth", [R.SEQUENCE_JUMP], enc(codec.SEQ_MAX_JUMP + 1, ping)),
        ("sequence_max_jump_edge", "auth", [R.OK, R.OK],
         enc(codec.SEQ_MAX_JUMP, ping) + enc(2 * codec.SEQ_MAX_JUMP, ping)),
        ("sequence_jump_then_normal", "auth", [R.OK, R.SEQUENCE_JUMP, R.OK],
         enc(100, SafeHold(1, 0)) + enc(0xFFFFFFFF, SafeHold(0, 0)) + enc(101, SafeHold(0, 0))),
        ("unauth_link_sequence_rules", "unauth", [R.OK, R.STALE_SEQUENCE, R.SEQUENCE_JUMP],
         enc(11, SafeHold(1, 0), None) + enc(10, SafeHold(0, 0), None) + enc(0xFFFFFFFF, ping, None)),
        ("batch_nan", "auth", [R.NON_FINITE], tagged(MsgType.FORCE_BATCH, 1, batch_payload(2, forces=nan))),
        ("batch_inf", "auth", [R.NON_FINITE], tagged(MsgType.FORCE_BATCH, 1, batch_payload(2, forces=inf))),
        ("batch_over_max", "auth", [R.OUT_OF_RANGE], tagged(MsgType.FORCE_BATCH, 1, batch_payload(2, forces=over))),
        ("batch_payout_beyond_max", "auth", [R.OUT_OF_RANGE],
         tagged(MsgType.FORCE_BATCH, 1, batch_payload(2, forces=under))),
        ("batch_zero_points", "auth", [R.OUT_OF_RANGE], tagged(MsgType.FORCE_BATCH, 1, batch_payload(0))),
        # the point count is checked before the length: 0 points with two points' forces is OUT_OF_RANGE
        ("batch_zero_points_with_forces", "auth", [R.OUT_OF_RANGE],
         tagged(MsgType.FORCE_BATCH, 1, batch_payload(2, n_field=0))),
        ("batch_101_points", "auth", [R.OUT_OF_RANGE],
         tagged(MsgType.FORCE_BATCH, 1, batch_payload(100, n_field=101))),
        ("batch_bad_period", "auth", [R.BAD_PERIOD], tagged(MsgType.FORCE_BATCH, 1, batch_payload(2, period=20))),
        ("config_unknown_param", "auth", [R.UNKNOWN_PARAM], tagged(MsgType.CONFIG_GET, 1, struct.pack("<H", 99))),
        # 8 (the retired UNREEL_CURRENT_A) stays reserved: refused like an unknown id, both ways.
        ("config_get_reserved_8", "auth", [R.UNKNOWN_PARAM], tagged(MsgType.CONFIG_GET, 1, struct.pack("<H", 8))),
        ("config_set_reserved_8", "auth", [R.UNKNOWN_PARAM],
         tagged(MsgType.CONFIG_SET, 1, struct.pack("<Hf", 8, 8.0))),
        ("config_get_first_unused", "auth", [R.UNKNOWN_PARAM],
         tagged(MsgType.CONFIG_GET, 1, struct.pack("<H", max(codec.Param) + 1))),
        ("config_set_slack_time_short", "auth", [R.OUT_OF_RANGE],
         tagged(MsgType.CONFIG_SET, 1, struct.pack("<Hf", codec.Param.SLACK_TIME_MS, 5.0))),
        ("config_set_out_of_range", "auth", [R.OUT_OF_RANGE],
         tagged(MsgType.CONFIG_SET, 1, struct.pack("<Hf", codec.Param.KP, 20.0))),
        ("config_set_nan", "auth", [R.NON_FINITE],
         tagged(MsgType.CONFIG_SET, 1, struct.pack("<Hf", codec.Param.KI, float("nan")))),
        ("safe_hold_bad_value", "auth", [R.OUT_OF_RANGE], tagged(MsgType.SAFE_HOLD, 1, b"\x02\x00")),
        ("clear_faults_with_payload", "auth", [R.BAD_LENGTH], tagged(MsgType.CLEAR_FAULTS, 1, b"\x00")),
        ("mac_required_clear_faults", "auth", [R.MAC_REQUIRED], enc(1, ClearFaults(), None)),
        ("ack_unknown_reason", "auth", [R.OUT_OF_RANGE], raw_frame(MsgType.ACK, 1, struct.pack("<BBII", 1, 200, 1, 0))),
        ("ack_first_unused_reason", "auth", [R.OUT_OF_RANGE],
         raw_frame(MsgType.ACK, 1, struct.pack("<BBII", 1, max(Reason) + 1, 1, 0))),
        ("imu_not_unit", "auth", [R.OUT_OF_RANGE],
         raw_frame(MsgType.IMU_SAMPLE, 1, struct.pack("<BIQB3ffB", 1, 1, 1, 0, 0.5, 0.5, 0.0, 1.0, 1))),
        ("telemetry_bad_duty", "auth", [R.OUT_OF_RANGE],
         raw_frame(MsgType.TELEMETRY, 1, Telemetry._S.pack(1, 1, *[0.0] * 5, 255, 0, 0, 0, 0, *[0] * 5,
                                                           *[0.0] * 5, 0, 0xFFFF, 0, 0, 0, 0, *[0.0] * 10))),
        ("telemetry_nan_paid_out", "auth", [R.NON_FINITE],
         raw_frame(MsgType.TELEMETRY, 1, Telemetry._S.pack(1, 1, *[0.0] * 5, *[0] * 5, *[0] * 5, *[0.0] * 5,
                                                           0, 0xFFFF, 0, 0, 0, 0, *[0.0] * 9, float("nan")))),
        ("resync_after_garbage", "auth", [R.BAD_COBS, R.OK], b"\x13\x37\xfe\x55\x02\xaa\x00" + good),
        ("resync_after_noise", "auth", [R.BAD_CRC, R.OK], b"\x0e" + bytes(range(0xa0, 0xad)) + b"\x00" + good),
        ("resync_after_lost_byte", "auth", [R.BAD_CRC, R.OK], good[:5] + good[6:] + enc(11, ping)),
        ("resync_midframe_start", "auth", [R.BAD_COBS, R.OK], good[len(good) // 2:] + enc(11, ping)),
        ("resync_after_too_long", "auth", [R.TOO_LONG, R.OK], b"\x01" * 3000 + b"\x00" + good),
        # garbage with no delimiter of its own: the frame's leading 0x00 ends it
        ("resync_glued_garbage", "auth", [R.BAD_COBS, R.OK], b"\x13\x37\xfe\x55" + good),
        ("resync_glued_cobs_like", "auth", [R.BAD_LENGTH, R.OK], b"\x02\x11\x02\x22" + good),
        ("resync_glued_long_garbage", "auth", [R.TOO_LONG, R.OK], b"\x01" * 3000 + good),
        ("idle_delimiters", "auth", [R.OK, R.OK], b"\x00\x00" + good + b"\x00\x00\x00" + enc(11, ping)),
    ]


def result_of(item: codec.Frame | LinkError, max_force_n: float = MAX_FORCE_N) -> Reason:
    """A frame's result as the vectors list it: its rejection, or its payload parse result."""
    if isinstance(item, LinkError):
        return item.reason
    try:
        item.message(max_force_n)
    except LinkError as e:
        return e.reason
    return Reason.OK


def render() -> str:
    lines = ["# Wallbot link protocol shared test vectors. GENERATED by tools/gen_link_vectors.py: do not edit.",
             f"key {KEY.hex()}", f"session {SESSION}", f"max_force_n {fmt(MAX_FORCE_N)}"]
    seq = 1000
    for name, msg, is_tagged in valid_messages():
        wire = Encoder(AUTH if is_tagged else None, seq).encode(msg)
        lines.append(" ".join(["encode", name, msg.TYPE.name, str(seq), str(int(is_tagged))]
                              + [fmt(v) for v in values(msg)]))
        lines.append(f"bytes {wire.hex()}")
        seq += 1
    for name, policy, expected, data in streams():
        got = [result_of(x) for x in Decoder(AUTH, allow_unauthenticated=policy == "unauth").feed(data)]
        if got != expected:
            raise SystemExit(f"gen_link_vectors: {name}: python codec gives {[r.name for r in got]},"
                             f" expected {[r.name for r in expected]}")
        lines.append(f"stream {name} {policy} {','.join(r.name for r in expected)} {data.hex()}")
    lines += [f"reason {int(r)} {r.name}" for r in Reason]
    for pid, value in config_cases():
        if value is None:
            lines.append(f"config_get {pid} {parse_reason(ConfigGet, struct.pack('<H', pid)).name}")
        else:
            lines.append(f"config_value {pid} {fmt(value)} "
                         f"{parse_reason(ConfigSet, struct.pack('<Hf', pid, value)).name}")
    return "\n".join(lines) + "\n"


def config_cases() -> list[tuple[int, float | None]]:
    """(id, None): a CONFIG_GET of id; (id, value): a CONFIG_SET. Every id from 0 to one past the
    last parameter, and ids past the reserved mask's 64 bits and the largest; for a parameter its
    range ends and the float32 next to each outside the range."""
    last = max(Param)
    cases: list[tuple[int, float | None]] = []
    for pid in [*range(0, last + 2), 63, 64, 0xFFFF]:
        cases.append((pid, None))
        if pid in PARAM_RANGES:
            lo, hi = (np.float32(v) for v in PARAM_RANGES[Param(pid)])
            edges = [lo, np.nextafter(lo, np.float32(-np.inf)), hi, np.nextafter(hi, np.float32(np.inf))]
            cases += [(pid, float(v)) for v in edges]
            cases += [(pid, v) for v in (float("nan"), float("inf"), float("-inf"))]
        else:
            cases += [(pid, 0.0), (pid, float("nan"))]
    return cases


def parse_reason(cls: type[Message], payload: bytes) -> Reason:
    """The Python codec's verdict on a payload of message class cls."""
    try:
        cls.unpack(payload)
    except LinkError as e:
        return e.reason
    return Reason.OK


def can_segment_cases() -> list[tuple[str, str, int, bytes]]:
    """(name, sending node, earlier frames of the type, wire bytes as the encoder writes them)."""
    batch = Encoder(AUTH, 77).encode(ForceBatch(0x0B0B, 4242, dense_forces(100)))
    return [
        ("batch_full", "HOST", 0, batch),
        ("ping_untagged", "HOST", 1, Encoder(None, 5).encode(Ping(123))),
        ("safe_hold", "HOST", 15, Encoder(AUTH, 6).encode(SafeHold(1, 0))),
        ("telemetry_transfer_wraps", "CONTROLLER", 17, Encoder(None, 9).encode(valid_messages()[7][1])),
        ("ack", "CONTROLLER", 3, Encoder(None, 10).encode(Ack(MsgType.FORCE_BATCH, Reason.FAULT_LATCHED, 77, 0x0B0B))),
        ("pong", "CONTROLLER", 0, Encoder(None, 11).encode(Pong(1, 2, 3, SESSION))),
    ]


def can_frames(node: str, wire: bytes, nth: int) -> list[tuple[int, bytes]]:
    msg_type = MsgType(cobs.decode(wire.strip(b"\x00"))[1])
    return can_map.segment(node, msg_type, wire, nth & 0xF)


def can_reassemble_cases() -> list[tuple[str, str, list[tuple[int, bytes]]]]:
    """(name, receiving node, CAN frames in arrival order)."""
    batch = can_segment_cases()[0][3]
    ping = Encoder(None, 5).encode(Ping(123))
    segs = can_frames("HOST", batch, 0)
    fresh = can_frames("HOST", batch, 5)
    pings = can_frames("HOST", ping, 1)
    interleaved = [f for pair in zip(segs, pings + [None] * len(segs)) for f in pair if f is not None]
    tiny = can_map.segment("HOST", MsgType.SAFE_HOLD, b"\x02\x05\x00", 3)  # one segment, Last set
    tiny_batch = can_map.segment("HOST", MsgType.FORCE_BATCH, b"\x02\x05\x00", 3)
    no_delim = can_map.segment("HOST", MsgType.PING, bytes(range(1, 13)), 0)  # two full segments, no 0x00
    endless = can_map.segment("HOST", MsgType.FORCE_BATCH, b"\x07" * (6 * 345), 2)
    own = can_frames("CONTROLLER", Encoder(None, 1).encode(Ping(9)), 0)
    foreign = [(0x7FF, bytes(8)), (0x0FF, bytes(8))]
    swapped = list(segs)
    swapped[10], swapped[11] = swapped[11], swapped[10]
    return [
        ("batch_full", "CONTROLLER", segs),
        ("interleaved_ids", "CONTROLLER", interleaved),
        ("lost_segment", "CONTROLLER", segs[:10] + segs[11:] + fresh),
        ("repeated_segment", "CONTROLLER", segs[:11] + segs[10:] + fresh),
        ("swapped_segments", "CONTROLLER", swapped + fresh),
        ("other_transfer", "CONTROLLER", segs[:10] + [can_frames("HOST", batch, 4)[10]] + segs[11:] + fresh),
        ("new_transfer_cuts_open_one", "CONTROLLER", segs[:5] + fresh),
        ("single_segment_cuts_open_one", "CONTROLLER", segs[:5] + tiny_batch + fresh),
        ("single_segment", "CONTROLLER", tiny),
        ("last_without_delimiter", "CONTROLLER", no_delim + pings),
        ("too_long", "CONTROLLER", endless + fresh),
        ("own_and_foreign_ids_ignored", "CONTROLLER", own + foreign + pings),
        ("host_receives_controller", "HOST", own + pings),
    ]


def render_can() -> str:
    lines = ["# Wallbot link over CAN: shared test vectors. GENERATED by tools/gen_link_vectors.py from "
             "host_tools/link/can_map.py: do not edit."]
    hexf = lambda frames: ";".join(f"{fid:03x}:{data.hex()}" for fid, data in frames)  # noqa: E731
    for name, node, nth, wire in can_segment_cases():
        lines.append(f"segment {name} {node} {nth} {wire.hex()} {hexf(can_frames(node, wire, nth))}")
    for name, node, frames in can_reassemble_cases():
        r, events = can_map.Reassembler(), []
        for fid, data in frames:
            who = can_map.decode_type(fid)
            if who is None or who[0] == node:
                continue  # as CanTransport: a bus hears its own sends and foreign traffic
            try:
                out = r.push(fid, data)
            except LinkError as e:
                events.append(e.reason.name)
                continue
            if out is not None:
                events.append(f"OK:{out.hex()}")
        lines.append(f"reassemble {name} {node} {hexf(frames)} {','.join(events) or '-'}")
    return "\n".join(lines) + "\n"


def write_corpus(text: str) -> None:
    """One fuzz seed per vector: byte 0 is the policy (bit 0 key, bit 1 allow unauthenticated)."""
    CORPUS.mkdir(parents=True, exist_ok=True)
    for old in CORPUS.glob("v_*"):
        old.unlink()
    name = ""
    for line in text.splitlines():
        kw, _, rest = line.partition(" ")
        if kw == "encode":
            name = rest.split(" ")[0]
        elif kw == "bytes":
            (CORPUS / f"v_{name}").write_bytes(b"\x03" + bytes.fromhex(rest))
        elif kw == "stream":
            sname, policy, _, hexdata = rest.split(" ")
            (CORPUS / f"v_{sname}").write_bytes((b"\x03" if policy == "unauth" else b"\x01") + bytes.fromhex(hexdata))
    MC_CORPUS.mkdir(parents=True, exist_ok=True)
    for old in MC_CORPUS.glob("v_*"):
        old.unlink()
    for seed in MC_SEEDS:
        (MC_CORPUS / f"v_{seed}").write_bytes((CORPUS / f"v_{seed}").read_bytes())
    CAN_CORPUS.mkdir(parents=True, exist_ok=True)
    for old in CAN_CORPUS.glob("v_*"):
        old.unlink()
    for name, node, frames in can_reassemble_cases():  # byte 0: receiving node; frames: id, DLC 8, data
        body = b"".join(struct.pack("<HB", fid, 8) + data for fid, data in frames)
        (CAN_CORPUS / f"v_{name}").write_bytes(bytes([node == "CONTROLLER"]) + body[:2047])


def main() -> int:
    text, can_text = render(), render_can()
    if "--check" in sys.argv[1:]:
        for path, want in ((OUT, text), (CAN_OUT, can_text)):
            if not path.exists() or path.read_text() != want:
                print(f"{path.relative_to(TOP)} is out of date: run tools/gen_link_vectors.py", file=sys.stderr)
                return 1
        return 0
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    CAN_OUT.write_text(can_text)
    write_corpus(text)
    print(f"wrote {OUT.relative_to(TOP)}, {CAN_OUT.relative_to(TOP)} and the fuzz seeds in "
          f"{CORPUS.parent.relative_to(TOP)}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
