"""host_tools.session without a controller: the key, the address forms, the plug-in schemes."""
from __future__ import annotations

from pathlib import Path

import pytest

from host_tools.session import KEY_ENV, RigError, Session, check_address, load_key, register_scheme


def test_key_from_file_or_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Invariant: the key file wins over the environment, both are hex text (whitespace around it
    # is fine), and a missing, unreadable, empty or non-hex key is refused naming its source.
    monkeypatch.setenv(KEY_ENV, "aabb")
    f = tmp_path / "link.key"
    f.write_text("  00ff10\n")
    assert load_key(f) == b"\x00\xff\x10"
    assert load_key() == b"\xaa\xbb"
    monkeypatch.delenv(KEY_ENV)
    with pytest.raises(RigError, match=f"{KEY_ENV}.*--key-file"):
        load_key()
    with pytest.raises(RigError, match="cannot read the key file"):
        load_key(tmp_path / "missing.key")
    f.write_text("xyz\n")
    with pytest.raises(RigError, match=f"key file {f} is not hex"):
        load_key(f)
    f.write_text("\n")
    with pytest.raises(RigError, match="is empty"):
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
