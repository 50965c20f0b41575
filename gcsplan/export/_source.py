"""Shared by the file readers (:mod:`gcsplan.export.readers`): reading a source file, building its items."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from gcsplan.errors import MissionFileError
from gcsplan.mavlink.frames import item_xy
from gcsplan.mavlink.items import RawItem


def read_source_text(path: str | os.PathLike[str]) -> tuple[Path, str]:
    """The file as a Path and its UTF-8 text.

    Raises
    ------
    MissionFileError
        When the file cannot be read or is not UTF-8.
    """
    file = Path(path)
    try:
        return file, file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{file}: cannot read: {exc}") from exc


def file_item(
    *,
    seq: int,
    frame: int,
    command: int,
    autocontinue: int,
    params: Sequence[float],
    lat: float,
    lon: float,
    alt: float,
) -> RawItem:
    """A mission item from a file's columns: ``params`` p1..p4, then latitude, longitude, altitude.

    x/y follow :func:`gcsplan.mavlink.frames.item_xy`; a non-finite altitude becomes 0; ``current``
    is 0 (the reader makes item 0 current).
    """
    x, y = item_xy(frame, lat, lon)
    p1, p2, p3, p4 = params
    return RawItem(
        seq=seq,
        frame=frame,
        command=command,
        current=0,
        autocontinue=autocontinue,
        param1=p1,
        param2=p2,
        param3=p3,
        param4=p4,
        x=x,
        y=y,
        z=alt if math.isfinite(alt) else 0.0,
    )
