"""The command line's argparse types: numbers in a range, the wind, enum choices (one-line usage errors).

A rejected value becomes argparse's usage error (exit 2) naming the flag, the value and what is expected.
"""

from __future__ import annotations

import argparse
import enum
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gcsplan.wind import Wind

__all__ = ["COUNT", "HEADING", "LATITUDE", "LONGITUDE", "METRES", "POSITIVE_METRES", "SECONDS", "WIND", "choice_of",
           "number"]


def number(kind: Callable[[str], float], what: str, ok: Callable[[float], bool]) -> Callable[[str], float]:
    """An argparse ``type`` that parses with ``kind`` and accepts only values where ``ok`` holds.

    A rejected value becomes a usage error (exit 2) naming the flag, the value and ``what`` is expected.
    """

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (math.isfinite(value) and ok(value)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in some messages
    return parse


SECONDS = number(float, "a number of seconds > 0", lambda v: v > 0.0)
COUNT = number(int, "a whole number >= 0", lambda v: v >= 0)
LATITUDE = number(float, "a latitude in degrees in [-90, 90]", lambda v: -90.0 <= v <= 90.0)
LONGITUDE = number(float, "a longitude in degrees in [-180, 180]", lambda v: -180.0 <= v <= 180.0)
METRES = number(float, "a finite number of metres", lambda v: True)
POSITIVE_METRES = number(float, "a number of metres > 0", lambda v: v > 0.0)
HEADING = number(float, "a compass heading in degrees in [0, 360)", lambda v: 0.0 <= v < 360.0)


def WIND(text: str) -> Wind:  # noqa: N802 - an argparse type, named like the others
    """``--wind SPEED@FROM`` (:func:`gcsplan.wind.parse_wind`); a bad value is a usage error."""
    from gcsplan.wind import parse_wind

    try:
        return parse_wind(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def choice_of(kind: type[enum.StrEnum]) -> Callable[[str], enum.StrEnum | str]:
    """An argparse ``type`` giving the enum member; unknown text is kept so ``choices`` reports it."""

    def parse(text: str) -> enum.StrEnum | str:
        try:
            return kind(text)
        except ValueError:
            return text

    return parse
