"""The Python codec against the shared vector file (the Unity suite test/test_link
reads the same file), so both languages write the same bytes and give the same reasons."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from host_tools.link.codec import Auth, Decoder, Encoder, MsgType, Reason

TOP = Path(__file__).resolve().parents[2]
VECTORS = TOP / "test" / "vectors" / "link_vectors.txt"
sys.path.insert(0, str(TOP / "tools"))
import gen_link_vectors as gen  # noqa: E402


def _records() -> tuple[dict[str, str], list[tuple[list[str], bytes]], list[list[str]]]:
    head: dict[str, str] = {}
    encodes: list[tuple[list[str], bytes]] = []
    streams: list[list[str]] = []
    lines = [ln for ln in VECTORS.read_text().splitlines() if ln and not ln.startswith("#")]
    for i, line in enumerate(lines):
        kw, *rest = line.split(" ")
        if kw in ("key", "session", "max_force_n"):
            head[kw] = rest[0]
        elif kw == "encode":
            assert lines[i + 1].startswith("bytes ")
            encodes.append((rest, bytes.fromhex(lines[i + 1][6:])))
        elif kw == "stream":
            streams.append(rest)
    return head, encodes, streams


HEAD, ENCODES, STREAMS = _records()
AUTH = Auth(bytes.fromhex(HEAD["key"]), int(HEAD["session"]))
BY_NAME = {name: (msg, tagged) for name, msg, tagged in gen.valid_messages()}


def test_vector_file_is_generated_from_the_current_generator():
    # Invariant: the committed file is exactly what tools/gen_link_vectors.py writes
    # (nobody hand-edited it, and a codec change that alters bytes shows up here).
    proc = subprocess.run([sys.executable, str(TOP / "tools" / "gen_link_vectors.py"), "--check"])
    assert proc.returncode == 0


def test_every_message_type_has_a_vector():
    # Invariant: the shared vectors cover every message type of the protocol.
    assert {MsgType[r[1]] for r, _ in ENCODES} == set(MsgType)


@pytest.mark.parametrize("rec,wire", ENCODES, ids=[r[0] for r, _ in ENCODES])
def test_encode_gives_the_vector_bytes(rec: list[str], wire: bytes):
    # Invariant: the Python encoder writes exactly the vector bytes, and those bytes
    # decode back to the same message (its values, as listed, match the message).
    name, type_name, seq, tagged, *values = rec
    msg, is_tagged = BY_NAME[name]
    assert int(tagged) == is_tagged and msg.TYPE.name == type_name
    assert [gen.fmt(v) for v in gen.values(msg)] == values
    assert Encoder(AUTH if is_tagged else None, int(seq)).encode(msg) == wire
    frame = Decoder(AUTH, allow_unauthenticated=not is_tagged).decode(wire)
    assert frame.seq == int(seq) and frame.authenticated == is_tagged
    assert frame.message(float(HEAD["max_force_n"])) == msg


@pytest.mark.parametrize("rec", STREAMS, ids=[r[0] for r in STREAMS])
def test_stream_gives_the_listed_reasons(rec: list[str]):
    # Invariant: every malformed / replayed stream yields exactly the listed reasons, frame by frame.
    name, policy, reasons, hexdata = rec
    dec = Decoder(AUTH, allow_unauthenticated=policy == "unauth")
    got = [gen.result_of(x).name for x in dec.feed(bytes.fromhex(hexdata))]
    assert got == reasons.split(","), name


def test_streams_cover_every_frame_level_reason():
    # Invariant: each reason the decoder or a parser can produce has at least one vector.
    seen = {r for rec in STREAMS for r in rec[2].split(",")}
    producible = set(Reason.__members__) - {"START_TICK_PAST", "BUFFER_BUSY", "SAFE_HOLD_ACTIVE", "BAD_SEGMENT",
                                            "FAULT_LATCHED", "STALE_BATCH_ID", "START_TICK_FAR",
                                            "FAULT_PERSISTS"}
    assert producible <= seen
