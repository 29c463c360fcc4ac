"""Differential test: lib/link (C, built here with gcc) and host_tools.link.codec decode
the same hypothesis-generated streams (valid frames, damaged frames, garbage,
replays) and must give the same result for every frame."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from host_tools.link.codec import BATCH_MAX_POINTS, MAX_ENCODED, MOTORS, Auth, Decoder, Encoder, ForceBatch
from hil.link_bench import build_link_tool
from host_tools.tests.test_link_codec import messages

TOP = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(TOP / "tools"))
import gen_link_vectors as gen  # noqa: E402

AUTH = Auth(b"differential key", 77)
MAX_FORCE_N = 2500.0  # below some generated forces, so OUT_OF_RANGE occurs too


@pytest.fixture(scope="module")
def c_decoder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    return build_link_tool("decode_stdin", tmp_path_factory.mktemp("link") / "decode_stdin",
                           ["-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"])


@st.composite
def streams(draw: st.DrawFn) -> bytes:
    """A few frames (tagged or not, random sequence numbers), then damage of one kind."""
    out = bytearray()
    for _ in range(draw(st.integers(1, 3))):
        auth = draw(st.sampled_from([AUTH, None, Auth(b"wrong key, sixteen+", 77), Auth(b"differential key", 78)]))
        out += Encoder(auth, draw(st.sampled_from([0, 1, 5, 40, 41, 1000]))).encode(draw(messages))
    kind = draw(st.sampled_from(["none", "flip", "drop", "insert", "truncate", "garbage", "duplicate"]))
    if kind == "flip":
        i = draw(st.integers(0, len(out) - 1))
        out[i] ^= draw(st.integers(1, 255))
    elif kind == "drop":
        del out[draw(st.integers(0, len(out) - 1))]
    elif kind == "insert":
        out.insert(draw(st.integers(0, len(out))), draw(st.integers(0, 255)))
    elif kind == "truncate":
        out = out[:draw(st.integers(1, len(out)))]
    elif kind == "garbage":
        out[draw(st.integers(0, len(out))):0] = draw(st.binary(min_size=1, max_size=300))
    elif kind == "duplicate":
        out = out + bytes(out)
    return bytes(out)


def _python(data: bytes, unauth: bool) -> str:
    results = [gen.result_of(x, MAX_FORCE_N).name for x in Decoder(AUTH, unauth).feed(data)]
    return ",".join(results) or "-"


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(streams(), min_size=20, max_size=20), st.booleans())
def test_c_and_python_agree_on_every_frame(c_decoder: Path, cases: list[bytes], unauth: bool):
    # Invariant: for any stream, the C decoder and the Python decoder report the same
    # sequence of results (accepted + valid, or the same rejection reason) frame by frame.
    proc = subprocess.run([str(c_decoder), AUTH.key.hex(), str(AUTH.session), repr(MAX_FORCE_N), str(int(unauth))],
                          input="".join(c.hex() + "\n" for c in cases), capture_output=True, text=True, check=True)
    c_lines = proc.stdout.splitlines()
    assert len(c_lines) == len(cases)
    for data, c_line in zip(cases, c_lines):
        assert c_line == _python(data, unauth), data.hex()


def test_c_decoder_reads_a_stream_of_any_length_as_one_case(c_decoder: Path):
    # Invariant: one input line is one case however long it is. The C side once read lines
    # into a 4-frame buffer and split a duplicated 3-frame stream into two outputs.
    full = ForceBatch(1, 0, np.full((BATCH_MAX_POINTS, MOTORS), 100.0, dtype=np.float32))
    stream = b"".join(Encoder(AUTH, seq).encode(full) for seq in range(8)) + bytes(300)
    assert len(stream) > 4 * MAX_ENCODED
    proc = subprocess.run([str(c_decoder), AUTH.key.hex(), str(AUTH.session), repr(MAX_FORCE_N), "0"],
                          input=stream.hex() + "\n" + "\n", capture_output=True, text=True, check=True)
    assert proc.stdout.splitlines() == [_python(stream, False), "-"]
    assert _python(stream, False) == ",".join(["OK"] * 8)
