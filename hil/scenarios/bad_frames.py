"""Corrupted and malicious frames: each is rejected with its reason, counted, and nothing is applied.

While the planner streams hold batches (controller RUNNING), sends one bad frame
of each kind: bit errors (CRC), broken COBS, an over-long frame, a wrong MAC, no
MAC, a replay, NaN and out-of-range forces, a bad period, a start tick in the
past, a wrong version, an unknown type, a length field that lies, and line noise
then the stream going on (resynchronisation). Each must be answered with its
reason code, and no bad batch may ever become active (telemetry batch id) while
the good stream goes on without underruns.
"""
from __future__ import annotations

import math
import struct
from typing import Callable
import zlib

import numpy as np
from cobs import cobs

from host_tools.link import Ack, Auth, Encoder, ForceBatch, MsgType, Reason, State
from host_tools.link.codec import FLAG_MAC, VERSION, _HEADER
from host_tools.session import RigError, Session as Rig
from hil.scenarios import Options, Report
from hil.scenarios._common import start_holding, stream

BAD_ID_OFFSET = 900_000   # bad batches carry ids this far above the good ones, so telemetry would show one applied


def _raw(rig: Rig, payload: bytes, msg_type: int = MsgType.FORCE_BATCH, version: int = VERSION,
         length: int | None = None, auth: Auth | None = None, flip: int | None = None) -> bytes:
    """A frame built by hand (the codec refuses to build bad ones): header, payload, tag, CRC, COBS."""
    seq = rig.take_seq()
    key = auth if auth is not None else rig.auth
    body = _HEADER.pack(version, msg_type, FLAG_MAC, seq, len(payload) if length is None else length) + payload
    raw = bytearray(body + key.tag(body))
    raw += struct.pack("<I", zlib.crc32(raw))
    if flip is not None:
        raw[flip] ^= 0x10                                  # one bit error after the CRC was computed
    return cobs.encode(bytes(raw)) + b"\x00"


def _batch_payload(batch_id: int, start_tick: int, forces: np.ndarray, period: int = 10, n: int | None = None) -> bytes:
    f = np.asarray(forces, dtype="<f4")
    return struct.pack("<IIHH", batch_id, start_tick, period, f.shape[0] if n is None else n) + f.tobytes()


def run(opts: Options) -> Report:
    rep = Report("bad_frames")
    rig, _ = opts.open_rig()
    with rig:
        loop = start_holding(rig, seconds=0.5)
        good = rig.batches[-1]
        bad_id = good.batch_id + BAD_ID_OFFSET
        hold = np.tile(np.asarray(rig.latest_telemetry().target_force_n, dtype=np.float32), (100, 1))  # type: ignore[union-attr]

        def ahead() -> int:
            return rig.next_tick() + 20
        nan = hold.copy()
        nan[3, 2] = math.nan
        over = hold.copy()
        over[7, 0] = 5000.0
        accepted_wire = None
        for r in rig.batches:
            if r.ack is not None and r.ack.reason == Reason.OK:
                accepted_wire = r
        replay_seq = accepted_wire.seq if accepted_wire is not None else 0
        # Each frame is built just before it is sent, so its sequence number is fresh (only the
        # replay reuses an old one) and every rejection is for the reason under test.
        kinds: list[tuple[str, Callable[[], bytes], Reason]] = [
            ("bit error (CRC)", lambda: _raw(rig, _batch_payload(bad_id, ahead(), hold), flip=12), Reason.BAD_CRC),
            # (as long as its answer: a shorter bad frame gets none, so no reply outgrows its input)
            ("broken COBS", lambda: b"\xfe" + b"\x01" * 40 + b"\x00", Reason.BAD_COBS),
            ("over-long frame", lambda: b"\x01" * 3000 + b"\x00", Reason.TOO_LONG),
            ("wrong MAC", lambda: _raw(rig, _batch_payload(bad_id + 1, ahead(), hold),
                                       auth=Auth(b"not the key" * 2, rig.auth.session)), Reason.BAD_MAC),
            ("no MAC", lambda: Encoder(None, first_seq=rig.take_seq()).encode(ForceBatch(bad_id + 2, ahead(), hold)),
             Reason.MAC_REQUIRED),
            ("NaN force", lambda: _raw(rig, _batch_payload(bad_id + 3, ahead(), nan)), Reason.NON_FINITE),
            ("force out of range", lambda: _raw(rig, _batch_payload(bad_id + 4, ahead(), over)), Reason.OUT_OF_RANGE),
            ("bad period", lambda: _raw(rig, _batch_payload(bad_id + 5, ahead(), hold, period=20)), Reason.BAD_PERIOD),
            ("start tick in the past", lambda: _raw(rig, _batch_payload(bad_id + 6, 1, hold)),
             Reason.START_TICK_PAST),
            ("wrong version", lambda: _raw(rig, _batch_payload(bad_id + 7, ahead(), hold), version=VERSION + 1),
             Reason.BAD_VERSION),
            ("unknown type", lambda: _raw(rig, b"\x00" * 4, msg_type=0x7E), Reason.UNKNOWN_TYPE),
            ("length field lies", lambda: _raw(rig, _batch_payload(bad_id + 8, ahead(), hold[:50], n=100)),
             Reason.BAD_LENGTH),
            ("replayed frame", lambda: rig.encode(ForceBatch(bad_id + 9, ahead(), hold), seq=replay_seq),
             Reason.STALE_SEQUENCE),
        ]
        rejected = 0
        opts.say(f"bad_frames: {len(kinds)} bad frames while the hold stream goes on")
        for name, build, want in kinds:
            n_before = rig.acks_received()
            rig.send_raw(build())
            try:
                ack: Ack | None = rig.wait_new_ack(n_before)
            except RigError:
                ack = None
            rejected += ack is not None
            stream(loop, 0.1)
            rep.add(name, ack is not None and ack.reason == want, expected=want.name,
                    got=ack.reason.name if ack is not None else None)
        # Line noise up to a delimiter, then the stream goes on: the decoder drops the noise as one
        # bad frame and takes the next good batch whole.
        n_before = rig.acks_received()
        rig.send_raw(bytes(range(1, 200)) + b"\x00")
        noise_ack = rig.wait_new_ack(n_before)
        stream(loop, 0.3)
        after_garbage = [r for r in rig.batches if r.ack is not None][-1]
        stream(loop, 0.5)
        tel = rig.telemetry_since(good.start_tick)
        applied_bad = sorted({t.batch_id for t in tel if t.batch_id >= bad_id})
        states = {t.state for t in tel}
        rep.add("resynchronises after line noise", noise_ack.reason != Reason.OK and after_garbage.ack is not None
                and after_garbage.ack.reason == Reason.OK, noise=noise_ack.reason.name,
                next_batch=after_garbage.ack.reason.name if after_garbage.ack else None)
        rep.add("nothing bad applied, good stream unbroken",
                not applied_bad and states == {State.RUNNING} and tel[-1].underruns == tel[0].underruns,
                bad_batches_applied=str(applied_bad), states=str(sorted(int(s) for s in states)),
                underruns=tel[-1].underruns - tel[0].underruns, rejections_counted=rejected,
                bad_frames_sent=len(kinds))
    return rep
