"""The harness's way to a rig: a host_tools Session, plus the virtual rig's handle when there is one.

    sim | sim:lockstep | sim:realtime   the virtual rig (hil/virtual_rig.py) on a pty
    serial:PORT_OR_URL, tcp:HOST:PORT, can:INTERFACE:CHANNEL   a bench (host_tools.session)

Importing this module registers the `sim` address with host_tools.session, as
python-can's `virtual` interface is one more bus name: the session opens it like
any other address. In lock-step the virtual rig is the session's Ticker (the
session lets virtual time pass and reads the link in the caller's thread, so runs
are deterministic); in real time it keeps its own clock. Ground truth and fault
injection are not part of the session: `open_rig` hands the scenarios the
VirtualRig separately, None on a bench (there a person measures and causes them).
"""
from __future__ import annotations

from pathlib import Path

from host_tools.config import DEFAULT_RIG
from host_tools.session import Endpoint, RigError, Session, register_scheme
from hil.virtual_rig import VirtualRig

MODES = ("lockstep", "realtime")


def _open_virtual(rest: str, *, rig_config: Path, telemetry_every: int, seed: int = 1,
                  start_pose: tuple[float, float, float] | None = None, mismatch_scale: float = 1.0,
                  imu_hz: float = 10.0, sim_link: str | None = None, sim_in_process: bool | None = None) -> Endpoint:
    mode = rest or "lockstep"
    if mode not in MODES:
        raise RigError(f"bad address 'sim:{rest}': sim, sim:lockstep or sim:realtime")
    vr = VirtualRig(rig_config, seed=seed, mode=mode, start_pose=start_pose, mismatch_scale=mismatch_scale,
                    imu_hz=imu_hz, telemetry_every=telemetry_every, link=sim_link, in_process=sim_in_process)
    return Endpoint(vr.link_address, vr.key, ticker=vr if mode == "lockstep" else None, backend=vr)


register_scheme("sim", _open_virtual)

SIM_OPTIONS = ("seed", "start_pose", "mismatch_scale", "imu_hz", "sim_link", "sim_in_process")


def open_rig(address: str, rig_config: str | Path | None = None, **kw: object) -> tuple[Session, VirtualRig | None]:
    """The session for an address and, on the virtual rig, its handle (truth, faults, trace).
    The virtual rig's options (seed, start_pose, mismatch_scale, imu_hz, sim_link, sim_in_process) are dropped
    for a bench, so one scenario runs on both."""
    if address.partition(":")[0] != "sim":
        kw = {k: v for k, v in kw.items() if k not in SIM_OPTIONS}
    session = Session.open(address, rig_config=rig_config if rig_config is not None else DEFAULT_RIG, **kw)
    backend = session.backend
    return session, backend if isinstance(backend, VirtualRig) else None


def need_virtual(vrig: VirtualRig | None, what: str) -> VirtualRig:
    """The virtual rig, or a RigError saying what a person must do on the bench instead."""
    if vrig is None:
        raise RigError(f"{what} exists only on the virtual rig; on the bench a person does it (docs/scenarios.md)")
    return vrig


__all__ = ["open_rig", "need_virtual", "RigError", "Session", "VirtualRig"]
