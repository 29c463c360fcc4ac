"""host_tools.link.codec: every refusal of the decoder and the encoder names its reason and the
offending value in one line, the fields that only the newer telemetry carries, the parameter
ranges' lower edge, and which frames move the replay window."""
from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from cobs import cobs

from host_tools.link.codec import (
    FLAG_MAC, HEADER_BYTES, MAX_PAYLOAD, MAX_RAW, SEQ_MAX_JUMP, VERSION, Auth, ConfigSet, Decoder, Encoder, LinkError,
    MsgType, Param, PARAM_RANGES, Ping, Reason, ReplayWindow, SafeHold, State, Telemetry,
)

AUTH = Auth(b"edge-test key, 16 bytes or more", 0x1234)


def _wire(msg_type: int, seq: int, payload: bytes, *, version: int = VERSION, flags: int = 0,
          length: int | None = None, auth: Auth | None = None) -> bytes:
    """A frame as a sender could write it, header fields as given (the encoder refuses to)."""
    body = struct.pack("<BBBIH", version, msg_type, flags, seq, len(payload) if length is None else length) + payload
    if auth is not None:
        body += auth.tag(body)
    raw = body + struct.pack("<I", zlib.crc32(body))
    return b"\x00" + cobs.encode(raw) + b"\x00"


def _one(dec: Decoder, wire: bytes) -> LinkError:
    (e,) = dec.feed(wire)
    assert isinstance(e, LinkError), e
    return e


def test_header_refusals_name_the_value_type_and_sequence() -> None:
    # Invariant: a frame refused after its header was read names the value that was wrong, in one
    # line, and carries the frame's type and sequence number.
    ping = Ping(1).pack()
    cases = [
        (_wire(MsgType.PING, 11, ping, version=VERSION - 1), MsgType.PING, 11, f"BAD_VERSION: version {VERSION - 1}"),
        (_wire(MsgType.PING, 12, ping, flags=0x02), MsgType.PING, 12, "BAD_FLAGS: flags 0x02"),
        (_wire(MsgType.PING, 13, ping, length=7), MsgType.PING, 13,
         f"BAD_LENGTH: length field 7, frame {HEADER_BYTES + 8 + 4} bytes"),
        (_wire(0x63, 14, ping), 0x63, 14, "UNKNOWN_TYPE: type 99"),
        (_wire(MsgType.SAFE_HOLD, 15, SafeHold(1).pack()), MsgType.SAFE_HOLD, 15, "MAC_REQUIRED: SAFE_HOLD"),
        (_wire(MsgType.PING, 16, ping, flags=FLAG_MAC, auth=Auth(b"not the key, but 16 bytes long", 0x1234)),
         MsgType.PING, 16, "BAD_MAC"),
    ]
    for wire, msg_type, seq, text in cases:
        e = _one(Decoder(AUTH), wire)
        assert (e.msg_type, e.seq, str(e)) == (msg_type, seq, text), text


def test_a_length_field_beyond_the_largest_payload_is_refused() -> None:
    # Invariant: a length field above MAX_PAYLOAD is BAD_LENGTH even where the frame's size would
    # agree with it; MAX_PAYLOAD itself is a valid length (the largest batch).
    big = bytes(MAX_PAYLOAD + 1)                      # untagged: the frame is still below MAX_RAW
    assert HEADER_BYTES + len(big) + 4 <= MAX_RAW
    e = _one(Decoder(AUTH, allow_unauthenticated=True), _wire(MsgType.PING, 1, big))
    assert str(e) == f"BAD_LENGTH: length field {MAX_PAYLOAD + 1}, frame {HEADER_BYTES + MAX_PAYLOAD + 1 + 4} bytes"
    (frame,) = Decoder(AUTH, allow_unauthenticated=True).feed(_wire(MsgType.PING, 1, bytes(MAX_PAYLOAD)))
    assert not isinstance(frame, LinkError) and len(frame.payload) == MAX_PAYLOAD


def test_frame_level_refusals_carry_no_header() -> None:
    # Invariant: a frame refused before its header could be trusted (too long, too short, broken COBS)
    # carries type 0 and sequence 0, and says what was wrong.
    short = b"\x00" + cobs.encode(bytes(HEADER_BYTES + 3)) + b"\x00"
    e = _one(Decoder(AUTH), short)
    assert (e.msg_type, e.seq, str(e)) == (0, 0, "BAD_LENGTH: shorter than header + CRC")
    long = b"\x00" + cobs.encode(bytes(MAX_RAW + 1)) + b"\x00"
    e = _one(Decoder(AUTH), long)
    assert (e.msg_type, e.seq, str(e)) == (0, 0, f"TOO_LONG: {MAX_RAW + 1} bytes")
    e = _one(Decoder(AUTH), b"\x00\x05\x01\x02\x00")       # a block of 4 bytes with 2 left
    assert (e.msg_type, e.seq, str(e)) == (0, 0, "BAD_COBS")


def test_an_unfinished_last_block_counts_its_bytes_towards_too_long() -> None:
    # Invariant: a frame whose last COBS block is cut short counts the bytes it has (as
    # link_decoder_feed, which has decoded them when the delimiter comes): beyond MAX_RAW it is
    # TOO_LONG with that count, at MAX_RAW exactly it is only BAD_COBS.
    full = (b"\xff" + b"\x01" * 254) * 8            # eight complete blocks: 2032 bytes, no zeros between
    assert MAX_RAW - 8 * 254 == 9
    for have, text in ((9, "BAD_COBS"), (10, f"TOO_LONG: {MAX_RAW + 1} bytes")):
        cut = full + b"\xff" + b"\x01" * have       # a 254-byte block with only `have` bytes
        e = _one(Decoder(AUTH), b"\x00" + cut + b"\x00")
        assert (e.msg_type, e.seq, str(e)) == (0, 0, text), have


def test_sequence_refusals_name_the_number() -> None:
    # Invariant: a replayed or too far jumping sequence number is refused naming it, with the frame's type.
    dec = Decoder(AUTH)
    enc = Encoder(AUTH, 5)
    first = enc.encode(Ping(1))
    assert not isinstance(dec.feed(first)[0], LinkError)
    e = _one(dec, first)
    assert (e.msg_type, e.seq, str(e)) == (MsgType.PING, 5, "STALE_SEQUENCE: seq 5")
    far = Encoder(AUTH, 5 + SEQ_MAX_JUMP + 1).encode(Ping(1))
    e = _one(dec, far)
    assert (e.seq, str(e)) == (5 + SEQ_MAX_JUMP + 1, f"SEQUENCE_JUMP: seq {5 + SEQ_MAX_JUMP + 1}")


def test_only_authenticated_frames_move_the_replay_window() -> None:
    # Invariant: an untagged report (not a command) is delivered, marked unauthenticated, and leaves the
    # replay window as it was (it can change nothing, so its number is not checked: the same number twice
    # passes); a tagged frame is authenticated and moves the window (PONG's seq_top follows it).
    dec = Decoder(AUTH)
    assert dec.replay.reported_top == 0
    for _ in range(2):
        (f,) = dec.feed(_wire(MsgType.PING, 40, Ping(1).pack()))
        assert not isinstance(f, LinkError) and not f.authenticated and f.seq == 40
    assert not dec.replay.started and dec.replay.reported_top == 0
    (f,) = dec.feed(Encoder(AUTH, 41).encode(Ping(1)))
    assert not isinstance(f, LinkError) and f.authenticated and dec.replay.reported_top == 41
    bench = Decoder(None, allow_unauthenticated=True)      # bench mode: untagged frames count as authenticated
    (f,) = bench.feed(_wire(MsgType.SAFE_HOLD, 3, SafeHold(1).pack()))
    assert not isinstance(f, LinkError) and f.authenticated and bench.replay.reported_top == 3


def test_encoder_refuses_unknown_types_and_oversized_payloads() -> None:
    # Invariant: the encoder writes only known types and payloads up to MAX_PAYLOAD (inclusive); an
    # oversized payload is TOO_LONG whatever its type, an unknown type UNKNOWN_TYPE; nothing is numbered.
    enc = Encoder(AUTH, 9)
    for msg_type, payload, reason in ((0x63, b"", "UNKNOWN_TYPE"), (MsgType.PING, bytes(MAX_PAYLOAD + 1), "TOO_LONG"),
                                      (0x63, bytes(MAX_PAYLOAD + 1), "TOO_LONG")):
        with pytest.raises(LinkError) as e:
            enc.frame(msg_type, payload)
        assert str(e.value) == reason
    assert enc.next_seq == 9
    wire = enc.frame(MsgType.PING, bytes(MAX_PAYLOAD))
    assert enc.next_seq == 10 and Decoder(AUTH).decode(wire).payload == bytes(MAX_PAYLOAD)


def _telemetry(**kw: object) -> Telemetry:
    base: dict[str, object] = dict(tick=1, timestamp_us=2, current_a=(1.0,) * 5, duty=(0,) * 5, direction=(0,) * 5,
                                   target_force_n=(500.0,) * 5, batch_id=3, batch_index=0, underruns=0,
                                   state=State.RUNNING, fault_flags=0, link_flags=0,
                                   line_speed_m_s=(0.01, -0.02, 0.0, 0.0, 0.03), paid_out_m=(0.1, -0.2, 0.0, 0.0, 1.5))
    base.update(kw)
    return Telemetry(**base)  # type: ignore[arg-type]


def test_telemetry_speeds_and_lengths_travel_and_must_be_finite() -> None:
    # Invariant: line speed and paid-out length come back per motor as sent (float32), and a NaN or
    # infinity in either, at any motor, is NON_FINITE on packing and on parsing; the state comes back as a State.
    t = _telemetry()
    back = Telemetry.unpack(t.pack())
    assert back == t and back.line_speed_m_s == t.line_speed_m_s and back.paid_out_m == t.paid_out_m
    assert isinstance(back.state, State) and back.state is State.RUNNING
    good = t.pack()
    for field, k in (("line_speed_m_s", 0), ("line_speed_m_s", 4), ("paid_out_m", 0), ("paid_out_m", 4)):
        for bad in (float("nan"), float("inf")):
            values = list(getattr(t, field))
            values[k] = bad
            with pytest.raises(LinkError) as e:
                _telemetry(**{field: tuple(values)}).pack()
            assert str(e.value) == "NON_FINITE", (field, k)
            offset = Telemetry._S.size - (10 - k if field == "line_speed_m_s" else 5 - k) * 4
            raw = good[:offset] + struct.pack("<f", bad) + good[offset + 4:]
            with pytest.raises(LinkError) as e:
                Telemetry.unpack(raw)
            assert str(e.value) == "NON_FINITE", (field, k)


@pytest.mark.parametrize("param", list(Param))
def test_parameter_range_is_inclusive_at_both_ends(param: Param) -> None:
    # Invariant: each parameter takes both ends of its range (as float32) and refuses the float32 just
    # outside either, naming parameter, value and range, when packing and when parsing.
    lo, hi = PARAM_RANGES[param]
    for v in (lo, hi):
        assert ConfigSet.unpack(ConfigSet(param, v).pack()) == ConfigSet(param, v)
    for v, toward in ((lo, -np.inf), (hi, np.inf)):
        out = float(np.nextafter(np.float32(v), np.float32(toward)))
        if not np.isfinite(out):
            continue
        with pytest.raises(LinkError) as e:
            ConfigSet(param, out).pack()
        assert str(e.value) == f"OUT_OF_RANGE: {param.name} = {out} not in [{lo}, {hi}]"
        with pytest.raises(LinkError) as e:
            ConfigSet.unpack(struct.pack("<Hf", param, out))
        assert str(e.value) == f"OUT_OF_RANGE: {param.name} = {out} not in [{lo}, {hi}]"


def test_replay_window_reports_its_top() -> None:
    # Invariant: PONG's seq_top is 0 while nothing was accepted, then the highest accepted number (an
    # older one accepted later does not lower it).
    w = ReplayWindow()
    assert w.reported_top == 0
    w.accept(MsgType.PING, 7)
    w.accept(MsgType.PING, 3)
    assert w.reported_top == 7


def test_batch_refusals_name_the_period_and_the_value() -> None:
    # Invariant: a batch with the wrong period says which period, one with a non-finite force says
    # which value (row-major index), in one line.
    from host_tools.link.codec import ForceBatch
    forces = np.ones((2, 5), np.float32)
    with pytest.raises(LinkError) as e:
        ForceBatch(1, 2, forces, period_ms=20).pack()
    assert str(e.value) == "BAD_PERIOD: period 20 ms"
    forces[1, 2] = np.nan
    with pytest.raises(LinkError) as e:
        ForceBatch(1, 2, forces).pack()
    assert str(e.value) == "NON_FINITE: value 7"


def test_the_tag_covers_a_session_id_above_2_31() -> None:
    # Invariant: the session id enters the tag as an unsigned 32-bit little-endian number, over its
    # whole range (a device's session may have the top bit set).
    import hashlib
    import hmac
    key = b"edge-test key, 16 bytes or more"
    for session in (0x80000000, 0xFFFFFFFF):
        want = hmac.digest(key, session.to_bytes(4, "little") + b"body", hashlib.sha256)[:16]
        assert Auth(key, session).tag(b"body") == want


def test_replay_window_remembers_every_late_arrival() -> None:
    # Invariant: each number behind the top that was accepted stays refused while it is in the window,
    # whatever arrived after it (a later late arrival does not forget an earlier one), and a jump ahead
    # keeps the numbers it shifted along: one ahead by 1 still refuses the old top and what was seen.
    w = ReplayWindow()
    for seq in (40, 35, 30):
        assert w.check(MsgType.PING, seq) == Reason.OK
        w.accept(MsgType.PING, seq)
    assert w.check(MsgType.PING, 35) == Reason.STALE_SEQUENCE and w.check(MsgType.PING, 30) == Reason.STALE_SEQUENCE
    assert w.check(MsgType.PING, 36) == Reason.OK
    w.accept(MsgType.PING, 41)
    for seq in (40, 35, 30):
        assert w.check(MsgType.PING, seq) == Reason.STALE_SEQUENCE, seq
    assert w.check(MsgType.PING, 39) == Reason.OK and w.check(MsgType.PING, 36) == Reason.OK


def test_an_encoder_numbers_from_zero_by_default() -> None:
    # Invariant: a new Encoder's first frame carries sequence number 0 (the C side's first), then 1.
    enc = Encoder()
    dec = Decoder(allow_unauthenticated=True)
    assert [dec.decode(enc.encode(Ping(5))).seq for _ in range(2)] == [0, 1]


def test_an_unknown_type_is_named_up_to_the_largest_payload() -> None:
    # Invariant: the encoder refuses an unknown type as UNKNOWN_TYPE with any payload up to MAX_PAYLOAD
    # bytes (that size included); only a payload beyond it is TOO_LONG.
    for size, reason in ((MAX_PAYLOAD, "UNKNOWN_TYPE"), (MAX_PAYLOAD + 1, "TOO_LONG")):
        with pytest.raises(LinkError) as e:
            Encoder().frame(0x63, bytes(size))
        assert str(e.value) == reason, size


def test_a_frame_fed_in_pieces_decodes_once_at_its_delimiter() -> None:
    # Invariant: the decoder keeps an unfinished frame across feeds: a frame fed a byte at a time gives
    # nothing until its closing delimiter, then exactly that frame.
    wire = Encoder(AUTH, 3).encode(Ping(77))
    dec = Decoder(AUTH)
    got = [dec.feed(wire[i:i + 1]) for i in range(len(wire))]
    assert all(g == [] for g in got[:-1])
    (frame,) = got[-1]
    assert not isinstance(frame, LinkError) and frame.seq == 3 and frame.message() == Ping(77)


def test_garbage_beyond_the_cap_is_dropped_and_ends_the_frame_it_follows() -> None:
    # Invariant: the decoder holds at most _BUF_CAP bytes of an unfinished frame whatever is fed (bounded
    # memory); a valid frame's bytes followed by more than that before the delimiter are TOO_LONG, never
    # that frame; the next frame decodes.
    from host_tools.link.codec import _BUF_CAP
    wire = Encoder(AUTH, 3).encode(Ping(77))
    dec = Decoder(AUTH)
    assert dec.feed(wire[:-1]) == []                      # the frame without its closing delimiter
    for _ in range(3):
        assert dec.feed(b"\x01" * _BUF_CAP) == []
        assert len(dec._buf) <= _BUF_CAP
    (e,) = dec.feed(b"\x00")
    assert isinstance(e, LinkError) and e.reason == Reason.TOO_LONG
    (frame,) = dec.feed(Encoder(AUTH, 4).encode(Ping(78)))
    assert not isinstance(frame, LinkError) and frame.seq == 4


def test_f32_rounding_is_the_same_on_a_first_call_and_beyond_float32s_range() -> None:
    # Invariant: the per-count packers are made on a count's first use (an empty cache gives the same
    # values), and a value beyond float32's range rounds to +-inf as numpy's float32 does (telemetry then
    # refuses it as NON_FINITE).
    from host_tools.link import codec
    saved = dict(codec._F32_STRUCTS)
    try:
        codec._F32_STRUCTS.clear()
        assert codec._f32s((0.1, 2.5, -1e-3)) == tuple(float(np.float32(v)) for v in (0.1, 2.5, -1e-3))
        assert codec._f32s((0.1, 2.5, -1e-3)) == tuple(float(np.float32(v)) for v in (0.1, 2.5, -1e-3))
    finally:
        codec._F32_STRUCTS.clear()
        codec._F32_STRUCTS.update(saved)
    with np.errstate(over="ignore"):
        assert codec._f32s((1e39, -1e39, 0.5)) == (float(np.float32(1e39)), float(np.float32(-1e39)), 0.5)
        assert codec._f32s((1e39,)) == (float("inf"),)


def test_the_decoder_reads_up_to_the_cap_and_drops_what_goes_beyond() -> None:
    # Invariant: a frame of exactly _BUF_CAP encoded bytes is read whole (TOO_LONG counts all it
    # decodes to: n bytes of 0x01 are n - 1 zeros); a piece that would take the buffer past the cap is
    # dropped unread (the count stops at what came before it).
    from host_tools.link.codec import _BUF_CAP
    for last, counted in ((1, _BUF_CAP - 1), (2, _BUF_CAP - 2)):
        dec = Decoder(AUTH)
        assert dec.feed(b"\x01" * (_BUF_CAP - 1)) == [] and dec.feed(b"\x01" * last) == []
        (e,) = dec.feed(b"\x00")
        assert str(e) == f"TOO_LONG: {counted} bytes", last
