"""host_tools.session without a controller: the key, the address forms, the plug-in schemes."""
from __future__ import annotations

from pathlib import Path

import pytest

from host_tools.session import KEY_ENV, RigError, Session, check_address, load_key, register_scheme


def test_key_from_file_or_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Invariant: the key file wins over the environment, both are hex text (whitespace around it
    # is fine), and a missing, unreadable, empty, non-hex or too short (< 16 bytes) key is refused
    # naming its source and, for a short one, its length.
    monkeypatch.setenv(KEY_ENV, "aabb" * 8)
    f = tmp_path / "link.key"
    f.write_text("  00ff10" + "11" * 13 + "\n")
    assert load_key(f) == b"\x00\xff\x10" + b"\x11" * 13
    assert load_key() == b"\xaa\xbb" * 8
    monkeypatch.setenv(KEY_ENV, "aabb")
    with pytest.raises(RigError, match=f"{KEY_ENV} holds a 2-byte key: a link key must be 16..64 bytes"):
        load_key()
    f.write_text("11" * 15)
    with pytest.raises(RigError, match=f"key file {f} holds a 15-byte key"):
        load_key(f)
    f.write_text("11" * 65)
    with pytest.raises(RigError, match="holds a 65-byte key"):
        load_key(f)
    monkeypatch.delenv(KEY_ENV)
    with pytest.raises(RigError, match=f"{KEY_ENV}.*--key-file"):
        load_key()
    with pytest.raises(RigError, match="cannot read the key file"):
        load_key(tmp_path / "missing.key")
    f.write_text("xyz\n")
    with pytest.raises(RigError, match=f"key file {f} is not hex"):
        load_key(f)
    f.write_text("\n")
    with pytest.raises(RigError, match="holds a 0-byte key"):
        load_key(f)


@pytest.mark.parametrize("address", ["serial:/dev/ttyUSB0", "serial:socket://127.0.0.1:9", "tcp:10.0.0.2:5000",
                                     "can:socketcan:can0"])
def test_built_in_address_forms_pass(address: str) -> None:
    # Invariant: the three link forms the operator types are accepted as they are.
    check_address(address)


@pytest.mark.parametrize("address", ["", "serial:", "tcp", "usb:0", "sim2"])
def test_unknown_address_forms_are_refused(address: str) -> None:
    # Invariant: anything else is refused before a key is read or a port opened, listing the forms.
    with pytest.raises(RigError, match="serial:PORT_OR_URL, tcp:HOST:PORT, can:INTERFACE:CHANNEL"):
        check_address(address)
    with pytest.raises(RigError, match="bad rig address"):
        Session.open(address, key=b"k")


def test_a_plug_in_scheme_cannot_shadow_a_built_in_link() -> None:
    # Invariant: a plug-in adds an address form; it cannot take over serial/tcp/can.
    with pytest.raises(ValueError, match="built-in"):
        register_scheme("tcp", lambda rest, **kw: None)  # type: ignore[arg-type,return-value]


def test_telemetry_since_is_every_kept_frame_from_a_tick_in_or_out_of_order() -> None:
    # Invariant: telemetry_since(tick) is exactly the kept frames with tick >= tick, in arrival
    # order, whether it reads back from the newest (ticks in order) or scans them all (a tick
    # went backwards, e.g. a controller that restarted): the fast read changes no answer.
    import threading

    from host_tools.link.codec import State, Telemetry
    from host_tools.session import _Inbox

    def frame(tick: int) -> Telemetry:
        return Telemetry(tick, 10_000 * tick, (0.0,) * 5, (0,) * 5, (0,) * 5, (0.0,) * 5, 0, 0xFFFF, 0, State.IDLE,
                         0, 0)

    rig = object.__new__(Session)         # the receive side only: no link, no controller
    rig._cv, rig._inbox, rig._learn_period, rig._batch_by_id = threading.Condition(), _Inbox(), False, {}

    def since(tick: int) -> list[int]:
        return [t.tick for t in rig.telemetry_since(tick)]

    for k in (1, 2, 3, 5, 5, 7):
        rig._dispatch(0.0, frame(k))
    assert rig._inbox.telemetry_in_order
    assert (since(5), since(4), since(8), since(0)) == ([5, 5, 7], [5, 5, 7], [], [1, 2, 3, 5, 5, 7])
    for k in (2, 6):                      # the ticks start again lower: every frame is looked at
        rig._dispatch(0.0, frame(k))
    assert not rig._inbox.telemetry_in_order
    assert (since(5), since(3)) == ([5, 5, 7, 6], [3, 5, 5, 7, 6])


def test_a_frame_the_transport_refuses_is_counted_and_the_link_goes_on() -> None:
    # Invariant: a LinkError from the transport itself (a CAN segment out of order, a CAN frame
    # that is not 8 bytes) is counted by its reason, wherever in a read it comes (first or after
    # a frame), and never escapes the reader; the frames after it are still read. Guards: the
    # reader thread dying on one bad CAN frame (it was caught only on the first read, and as a
    # broken transport).
    import threading

    from host_tools.link import Decoder, LinkError, Reason
    from host_tools.session import _Inbox

    class Scripted:
        def __init__(self, script: list[object]) -> None:
            self.script = script

        def recv_frame(self, timeout: float | None = None) -> bytes | None:
            item = self.script.pop(0) if self.script else None
            if isinstance(item, Exception):
                raise item
            return item                   # type: ignore[return-value]

    rig = object.__new__(Session)         # the receive side only: no link, no controller
    rig._cv, rig._inbox, rig._stop, rig._decoder = threading.Condition(), _Inbox(), threading.Event(), Decoder(None)
    rig._reader = None                    # read in the caller's thread, as a ticker's session
    bad = LinkError(Reason.BAD_SEGMENT, "segment 3 unexpected")
    rig.transport = Scripted([bad, b"\x01\x00", LinkError(Reason.BAD_LENGTH, "5 data bytes"), b"\x01\x00"])
    rig._pump(0.0)                        # the first read refused: nothing more this round
    assert dict(rig._inbox.rx_errors) == {"BAD_SEGMENT": 1}
    rig._pump(0.0)                        # a frame (too short: counted), then a refusal mid-read
    rig._pump(0.0)                        # the link goes on: the next frame is read
    errors = dict(rig._inbox.rx_errors)
    assert errors.pop("BAD_SEGMENT") == 1 and errors.pop("BAD_LENGTH") == 3, rig._inbox.rx_errors
    assert not errors and not rig.transport.script
