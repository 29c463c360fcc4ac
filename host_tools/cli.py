"""Command-line plumbing shared by `python -m host_tools` and `python -m hil`.

Bad input is one line on stderr and exit status 2, never a usage block or a traceback.
"""
from __future__ import annotations

import argparse
import math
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
