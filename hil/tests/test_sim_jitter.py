"""The sim's tick-lateness statistics (src/sim/sim_clock.c), called in the sim library."""
from __future__ import annotations

import ctypes
import os
import shutil
from pathlib import Path

import pytest

from hil.sim_process import build_program

BINS = 20000                     # SIM_JITTER_BINS


class Jitter(ctypes.Structure):  # sim_jitter_t
    _fields_ = [("bins", ctypes.c_uint32 * BINS), ("count", ctypes.c_uint64), ("max_ns", ctypes.c_int64),
                ("overruns", ctypes.c_uint64)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    copy = Path(tmp_path_factory.mktemp("simlib")) / "libsim.so"
    shutil.copyfile(build_program("sim_lib"), copy)
    so = ctypes.CDLL(str(copy), mode=os.RTLD_LOCAL)
    so.sim_jitter_init.argtypes = [ctypes.POINTER(Jitter)]
    so.sim_jitter_add.argtypes = [ctypes.POINTER(Jitter), ctypes.c_int64, ctypes.c_int64]
    so.sim_jitter_quantile_us.argtypes = [ctypes.POINTER(Jitter), ctypes.c_float]
    so.sim_jitter_quantile_us.restype = ctypes.c_uint32
    return so


def _stats(lib: ctypes.CDLL, late_ns: list[int]) -> tuple[Jitter, int, int]:
    j = Jitter()
    lib.sim_jitter_init(ctypes.byref(j))
    for ns in late_ns:
        lib.sim_jitter_add(ctypes.byref(j), ns, 10_000_000)
    return j, lib.sim_jitter_quantile_us(ctypes.byref(j), 0.5), lib.sim_jitter_quantile_us(ctypes.byref(j), 0.99)


def test_quantiles_are_bin_edges_never_above_the_largest_start(lib: ctypes.CDLL) -> None:
    # Invariant: a quantile is the upper edge of its 1 us bin, but never above the largest start
    # seen as the stats print it (whole us): p50 <= p99 <= max always holds (CI once read p99 45
    # us against a max of 44: the latest tick, 44.9 us, sat in the p99 bin).
    j, p50, p99 = _stats(lib, [10_200] * 50 + [44_900] * 50)
    assert (p50, p99, j.max_ns // 1000) == (11, 44, 44)
    j, p50, p99 = _stats(lib, [10_200] * 99 + [44_900])        # the top one above p99: edges as they are
    assert (p50, p99, j.max_ns // 1000) == (11, 11, 44)
    j, p50, p99 = _stats(lib, [500])                           # under 1 us: 0, as the max prints
    assert (p50, p99, j.max_ns // 1000) == (0, 0, 0)
    j, _, p99 = _stats(lib, [50_000_000] * 3)                   # beyond the histogram: its last edge
    assert p99 == BINS and j.overruns == 3 and j.max_ns == 50_000_000
    _, p50, p99 = _stats(lib, [])
    assert (p50, p99) == (0, 0)
