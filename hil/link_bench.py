"""Benchmark producer of the link protocol (listed in tools/bench.py). Prints:

    link.c_batch_roundtrip_us     C encode + decode + parse of a tagged 100 x 5 batch (tools/bench_link, -O2)
    link.py_batch_roundtrip_us    the same with host_tools.link.codec
    link.can_bus_load_pct         one such batch a second on 500 kbit/s classic CAN, from its actual
                                  segments with exact bit stuffing (worst case printed too)
    link.can_telemetry_load_pct   telemetry at 100 Hz on the same bus (its 118-byte payload, untagged)
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from host_tools.link import can_map
from host_tools.link.codec import Auth, Decoder, Encoder, ForceBatch, MsgType, State, Telemetry

TOP = Path(__file__).resolve().parent.parent
CAN_BITRATE = 500_000


def build_link_tool(name: str, exe: Path, cflags: Sequence[str]) -> Path:
    """Compiles tools/bench_link/NAME.c with lib/link and lib/crc32 (gcc, mbedTLS) into exe.
    Also builds the differential test's decode_stdin."""
    dirs = [TOP / "lib" / lib / "src" for lib in ("link", "crc32")]
    srcs = [str(p) for d in dirs for p in sorted(d.glob("*.c"))]
    subprocess.run(["gcc", "-std=c99", *cflags, *(f"-I{d}" for d in dirs),
                    str(TOP / "tools" / "bench_link" / f"{name}.c"), *srcs, "-o", str(exe),
                    "-lmbedcrypto", "-lm"], check=True)
    return exe


def c_roundtrip_lines() -> list[str]:
    with tempfile.TemporaryDirectory() as tmp:
        exe = build_link_tool("bench_link", Path(tmp) / "bench_link", ["-O2"])
        out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    lines = out.splitlines()
    if not lines or not lines[0].startswith("link.c_batch_roundtrip_us "):
        raise RuntimeError(f"bench_link printed {out!r}")
    return lines


def batch() -> ForceBatch:
    k = np.arange(500).reshape(100, 5)
    forces = (500.0 + 2400.0 * (k * 618 % 1000) / 1000.0 + 0.1 * (k % 5)).astype(np.float32)  # as bench_link.c
    return ForceBatch(1, 0, forces)


def py_roundtrip_us(reps: int = 300, runs: int = 15) -> float:
    auth = Auth(b"bench key, not a real secret...\0")
    enc, dec, msg = Encoder(auth, 1), Decoder(auth), batch()
    per = []
    for _ in range(runs):
        t0 = time.perf_counter()
        for _ in range(reps):
            (frame,) = dec.feed(enc.encode(msg))
            frame.message()  # type: ignore[union-attr]
        per.append((time.perf_counter() - t0) / reps * 1e6)
    return statistics.median(per)


def can_bus_load_pct() -> tuple[float, float, int]:
    wire = Encoder(Auth(b"k" * 32), 1).encode(batch())
    segs = can_map.segment("HOST", MsgType.FORCE_BATCH, wire, 0)
    exact = sum(can_map.frame_bits(fid, data) for fid, data in segs)
    worst = sum(can_map.frame_bits_worst(len(data)) for _fid, data in segs)
    return 100.0 * exact / CAN_BITRATE, 100.0 * worst / CAN_BITRATE, len(segs)


def can_telemetry_load_pct(rate_hz: float = 100.0) -> tuple[float, float, int]:
    """A running controller's telemetry frame (non-integer floats everywhere, as on the rig) sent
    rate_hz times a second: bus load exact and worst-case, and its segments."""
    k = np.arange(5, dtype=np.float64)
    tel = Telemetry(123456, 1_234_567_890, tuple(8.49 + 1.37 * k), (33, 40, 47, 54, 61), (1, -1, 1, -1, 1),
                    tuple(500.0 + 123.4 * k), 0x01020304, 37, 5, State.RUNNING, 0, 0,
                    tuple(0.0123 - 0.00571 * k), tuple(-0.2345 + 0.1113 * k))
    wire = Encoder(None, 1).encode(tel)
    segs = can_map.segment("CONTROLLER", MsgType.TELEMETRY, wire, 0)
    exact = sum(can_map.frame_bits(fid, data) for fid, data in segs)
    worst = sum(can_map.frame_bits_worst(len(data)) for _fid, data in segs)
    return 100.0 * exact * rate_hz / CAN_BITRATE, 100.0 * worst * rate_hz / CAN_BITRATE, len(segs)


def main() -> int:
    for line in c_roundtrip_lines():
        print(line)
    print(f"link.py_batch_roundtrip_us {py_roundtrip_us():.1f} us")
    exact, worst, n = can_bus_load_pct()
    print(f"link.can_bus_load_pct {exact:.2f} %")
    print(f"link.can_bus_load_worst_pct {worst:.2f} %")
    print(f"link.can_batch_frames {n} frames")
    exact, worst, n = can_telemetry_load_pct()
    print(f"link.can_telemetry_load_pct {exact:.2f} %")
    print(f"link.can_telemetry_load_worst_pct {worst:.2f} %")
    print(f"link.can_telemetry_frames {n} frames")
    return 0


if __name__ == "__main__":
    sys.exit(main())
