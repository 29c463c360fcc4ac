"""tools/gen_crc32_tables.py: lib/crc32's tables come from the polynomial, written once."""
from __future__ import annotations

import subprocess
import sys
import zlib
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(TOP / "tools"))
import gen_crc32_tables as gen  # noqa: E402


def test_header_is_the_generators_output():
    # Invariant: lib/crc32/src/crc32_tables.h is exactly what the generator makes of the polynomial
    # (nobody edited an entry by hand, and a change of the generator was followed by a run of it).
    proc = subprocess.run([sys.executable, str(TOP / "tools" / "gen_crc32_tables.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_tables_are_zlibs_crc32():
    # Invariant: the generated rows are CRC-32 IEEE's: with init and xorout stripped, row k entry i is
    # the CRC register after byte i and k zero bytes, as zlib computes it (a wrong polynomial, a
    # reflection or a row recurrence slip fails here, before any C is built).
    nibble, rows = gen.tables()
    for k, row in enumerate(rows):
        for i in (0, 1, 0x80, 0xA5, 0xFF):
            data = bytes([i]) + bytes(k)
            # zlib.crc32 with init 0xFFFFFFFF and xorout: register = crc ^ 0xFFFFFFFF; starting from a
            # register of 0 is crc32(data, 0xFFFFFFFF) ^ 0xFFFFFFFF.
            assert row[i] == zlib.crc32(data, 0xFFFFFFFF) ^ 0xFFFFFFFF, (k, i)
    assert nibble == [rows[0][i << 4] for i in range(16)]
