"""Command-line plumbing shared by `python -m host_tools` and `python -m hil`.

Bad input is one line on stderr and exit status 2, never a usage block or a traceback.
"""
from __future__ import annotations

import argparse
import math
import os
import socket
from typing import NoReturn

EXIT_BAD_INPUT = 2


class BadInput(ValueError):
    """What the user typed is wrong (exit 2): the message names the option and the value."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are one line, `PROG: error: MESSAGE (see --help)`, exit status 2.
    Sub-command parsers made with add_subparsers() are of this class too."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def finite(name: str, *values: float) -> None:
    """BadInput unless every value is a finite number."""
    if not all(math.isfinite(v) for v in values):
        raise BadInput(f"{name} must be finite numbers, got {' '.join(f'{x:g}' for x in values)}")


def positive(name: str, value: float) -> None:
    """BadInput unless value is a finite number above 0."""
    if not (math.isfinite(value) and value > 0):
        raise BadInput(f"{name} must be > 0, got {value:g}")


def check_reachable(address: str) -> None:
    """BadInput unless a tcp: address accepts a connection (closed again at once) and a serial:
    device path exists (URLs and other schemes are tried when the rig opens): an unreachable
    rig is bad input, not a refused command or a failed scenario."""
    kind, _, rest = address.partition(":")
    if kind == "tcp":
        host, _, port = rest.rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=3.0).close()
        except (OSError, ValueError) as exc:
            raise BadInput(f"--rig {address}: cannot connect: {getattr(exc, 'strerror', None) or exc}") from None
    elif kind == "serial" and "://" not in rest and not os.path.exists(rest):
        raise BadInput(f"--rig {address}: no such device {rest}")
