"""The firmware as a library in the harness's process (lock-step's default) against the sim program."""
from __future__ import annotations

import numpy as np
import pytest

from hil.rig import open_rig
from hil.scenarios._goals import surveyed_start
from hil.sim_process import SimLibrary
from hil.virtual_rig import DEFAULT_RIG, VirtualRig, VirtualRigError
from host_tools.loop import ClosedLoop

pytestmark = pytest.mark.sim


def _closed_loop_run(in_process: bool) -> tuple[dict[str, np.ndarray], list[tuple[int, bytes]], list[int]]:
    """A short closed-loop move (planner, estimator, batches, IMUs) on full scale, seed 1: the
    plant's trace, every batch sent (start tick, set-points) and the telemetry ticks received."""
    rig, vrig = open_rig("sim", rig_config=DEFAULT_RIG, seed=1, telemetry_every=10, sim_in_process=in_process)
    assert vrig is not None and isinstance(vrig.sim, SimLibrary) == in_process
    batches: list[tuple[int, bytes]] = []
    submit = rig.submit_batch

    def recorded(start_tick: int, setpoints: np.ndarray, *a: object, **kw: object) -> object:
        batches.append((start_tick, np.asarray(setpoints, np.float32).tobytes()))
        return submit(start_tick, setpoints, *a, **kw)  # type: ignore[arg-type]
    rig.submit_batch = recorded  # type: ignore[method-assign]
    with rig:
        loop = ClosedLoop(rig)
        start = surveyed_start(DEFAULT_RIG)
        loop.start(known_pose=start)
        loop.move_to(float(start[0]) + 0.03, float(start[1]) - 0.02, timeout_s=6.0)
        assert all(r.ack is not None and r.ack.reason == 0 for r in rig.batches)
        tel = [t.tick for t in rig.telemetry_since(0)]
        return vrig.trace.arrays(), batches, tel


def test_library_and_program_give_the_same_run_bit_for_bit() -> None:
    # Invariant: in lock-step the firmware in process (SimLibrary) sees at every tick exactly what
    # the sim program (SimProcess) sees, so a closed-loop run's plant trace (pose, tensions, duty,
    # direction, state, faults), its batches and its telemetry are identical, bit for bit: the
    # speed-up changes no figure.
    lib_trace, lib_batches, lib_tel = _closed_loop_run(True)
    prog_trace, prog_batches, prog_tel = _closed_loop_run(False)
    assert len(lib_trace["tick"]) > 600                      # the move ran (6 s plus calibration)
    assert np.ptp(lib_trace["pose"][:, 0]) > 0.005           # and the frame moved
    for name in lib_trace:
        assert np.array_equal(lib_trace[name], prog_trace[name]), name
    assert len(lib_batches) > 30 and lib_batches == prog_batches
    assert lib_tel == prog_tel


def test_each_library_instance_is_its_own_board() -> None:
    # Invariant: two rigs in one process do not share firmware state (each loads its own copy of
    # the library): stepping one leaves the other's tick where it was.
    with VirtualRig(DEFAULT_RIG, seed=1) as a, VirtualRig(DEFAULT_RIG, seed=2) as b:
        assert isinstance(a.sim, SimLibrary) and isinstance(b.sim, SimLibrary)
        a.run_until(a.next_tick + 50)
        assert a.next_tick == b.next_tick + 50


def test_library_is_lock_step_only() -> None:
    # Invariant: real time needs the program's own clock; asking for the library there is refused.
    with pytest.raises(VirtualRigError, match="lock-step only"):
        VirtualRig(DEFAULT_RIG, mode="realtime", in_process=True)
