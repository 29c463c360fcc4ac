"""Reconnects (issue 12 item 3): a new host session opens at once after any earlier one and after a
controller reboot, because it numbers its frames from the controller's discovery PONG (seq_top),
and its batches from the PONG's batch_top, never from the wall clock."""
from __future__ import annotations

import time

import numpy as np
import pytest

from host_tools.link import Param, Reason
from host_tools.session import RigError, Session
from hil.virtual_rig import VirtualRig

pytestmark = pytest.mark.sim

OPENS = 20
FRAMES_PER_OPEN = 40


def _session_traffic(rig: Session) -> None:
    """40 signed frames, each answered: heartbeats, reads and an ordered command pair."""
    for k in range(FRAMES_PER_OPEN // 2 - 1):
        rig.ping()
        rig.config_get(Param.LINK_TIMEOUT_MS if k % 2 else Param.KP)
    assert rig.safe_hold(True).reason == Reason.OK
    assert rig.safe_hold(False).reason == Reason.OK


def test_twenty_back_to_back_sessions_all_open():
    # Invariant: 20 sessions opened one right after the other over TCP (each sending 40 signed
    # frames) are all accepted: none is refused as STALE_SEQUENCE or SEQUENCE_JUMP and none times
    # out, although each new one starts while the controller's window holds the previous one's
    # numbers. Guards: sequence numbers taken from the clock (refused for seconds after a session).
    with VirtualRig(mode="realtime", link="tcp:0") as vr:
        tops = []
        for _ in range(OPENS):
            with Session(vr.link_address, vr.key, configure=False) as rig:
                first = rig.take_seq()
                tops.append(first)
                _session_traffic(rig)
                refused = [a for a in rig._inbox.ack_log if a.reason != Reason.OK]
                assert not refused, refused
                assert rig.rx_errors() == {}
        # each session began right above the previous one's last frame
        assert all(b > a for a, b in zip(tops, tops[1:])), tops


def test_session_after_controller_reboot_starts_from_its_new_window():
    # Invariant: after a reboot (a new sim process: new session, empty window) a host opens at once
    # and numbers from 1, though its previous session on the old controller had reached far higher.
    with VirtualRig(mode="realtime", link="tcp:0") as vr:
        with Session(vr.link_address, vr.key, configure=False) as rig:
            _session_traffic(rig)
            old_session, old_next = rig.auth.session, rig.take_seq()
    with VirtualRig(mode="realtime", link="tcp:0") as vr:
        with Session(vr.link_address, vr.key, configure=False) as rig:
            assert rig.auth.session != old_session
            assert rig.take_seq() == 2 < old_next   # 1 was the discovery's signed PING
            _session_traffic(rig)


def test_batches_after_a_host_whose_clock_was_ahead(monkeypatch):
    # Invariant: a host numbers its batches from the last id the controller accepted (the PONG's
    # batch_top), so it drives at once after a host that used far higher ids, even with its own
    # clock set back to 1970. Guards: batch ids taken from the clock (every batch refused as
    # STALE_BATCH_ID until the clock caught up).
    with VirtualRig(mode="realtime", link="tcp:0") as vr:
        with Session(vr.link_address, vr.key, configure=False) as rig:
            hold = np.tile(vr.truth().tension_n.astype(np.float32), (100, 1))
            first = rig.submit_batch(rig.next_tick() + 20, hold, batch_id=0x7000_0000)
            assert first.ack is not None and first.ack.reason == Reason.OK, first.ack
            rig.wait_until_tick(first.start_tick + 1)          # active: the buffer has room for the next
        monkeypatch.setattr(time, "time", lambda: 1.0)
        with Session(vr.link_address, vr.key, configure=False) as rig:
            rec = rig.submit_batch(rig.next_tick() + 30, hold)
            assert rec.ack is not None and rec.ack.reason == Reason.OK, rec.ack
            assert rec.batch_id == 0x7000_0001


def test_short_key_refused_before_any_frame(monkeypatch):
    # Invariant: a host key shorter than 16 bytes is refused with one line naming the variable and
    # the length, and no connection is made with it (WALLBOT_LINK_KEY and an explicit key alike).
    monkeypatch.setenv("WALLBOT_LINK_KEY", "ab")
    with pytest.raises(RigError, match=r"WALLBOT_LINK_KEY holds a 1-byte key: a link key must be 16\.\.64"):
        Session.open("tcp:127.0.0.1:9")
    with pytest.raises(RigError, match="link key is 15 bytes; it must be 16..64"):
        Session.open("tcp:127.0.0.1:9", key=b"k" * 15)
