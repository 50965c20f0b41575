"""The ``--failsafe-at F[,F…]`` argument of ``gcsplan fly`` (light: the command line imports it at start)."""

from __future__ import annotations

import argparse

__all__ = ["failsafe_fractions"]


def failsafe_fractions(text: str) -> tuple[float, ...]:
    """``"0.25,0.5"`` → (0.25, 0.5): fractions of the mission's length, each in (0, 1), at least one.

    >>> failsafe_fractions("0.25,0.5")
    (0.25, 0.5)
    """
    out = []
    for part in text.split(","):
        try:
            f = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{part.strip()!r} is not a number: expected fractions of the mission's length in (0, 1), "
                "e.g. 0.25,0.5,0.75") from None
        if not 0.0 < f < 1.0:
            raise argparse.ArgumentTypeError(f"{f:g} is not in (0, 1): expected fractions of the mission's length, "
                                             "e.g. 0.25,0.5,0.75")
        out.append(f)
    return tuple(out)
