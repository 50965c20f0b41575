"""Map tiles from an MBTiles file (``gcsplan serve --tiles FILE.mbtiles``): a SQLite database of tiles.

The MBTiles 1.3 layout (``tiles(zoom_level, tile_column, tile_row, tile_data)``, rows counted from the south,
TMS) is served as the web map's XYZ tiles (rows from the north): ``GET /tiles/{z}/{x}/{y}``.
"""

from __future__ import annotations

import os
import sqlite3
import threading
from dataclasses import dataclass
from pathlib import Path

from gcsplan.errors import GcsplanError

#: the image types an MBTiles ``format`` names
MEDIA_TYPES = {"png": "image/png", "jpg": "image/jpeg", "jpeg": "image/jpeg", "webp": "image/webp"}


@dataclass(frozen=True, slots=True, kw_only=True)
class TileInfo:
    """What the page needs to know of an MBTiles file."""

    media_type: str
    min_zoom: int
    max_zoom: int
    attribution: str


class MBTiles:
    """A read-only MBTiles file; :meth:`tile` is safe to call from several threads."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise GcsplanError(f"--tiles {self.path}: no such file; expected an MBTiles (SQLite) file")
        try:
            self._db = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, check_same_thread=False)
            meta = dict(self._db.execute("SELECT name, value FROM metadata").fetchall())
            zooms = self._db.execute("SELECT MIN(zoom_level), MAX(zoom_level) FROM tiles").fetchone()
        except sqlite3.Error as exc:
            raise GcsplanError(f"--tiles {self.path}: not an MBTiles file ({exc}); expected the tables metadata "
                               f"and tiles") from None
        fmt = str(meta.get("format", "png")).lower()
        if fmt not in MEDIA_TYPES:
            raise GcsplanError(f"--tiles {self.path}: metadata format must be one of {', '.join(MEDIA_TYPES)} "
                               f"(raster tiles), got {fmt!r}")
        self.info = TileInfo(media_type=MEDIA_TYPES[fmt], min_zoom=int(zooms[0] or 0), max_zoom=int(zooms[1] or 0),
                             attribution=str(meta.get("attribution", "")))
        self._lock = threading.Lock()

    def tile(self, z: int, x: int, y: int) -> bytes | None:
        """The tile at XYZ ``z/x/y`` (row from the north), None when the file has none."""
        if z < 0 or z > 30:
            return None
        row = (1 << z) - 1 - y
        with self._lock:
            hit = self._db.execute("SELECT tile_data FROM tiles WHERE zoom_level=? AND tile_column=? AND tile_row=?",
                                   (z, x, row)).fetchone()
        return bytes(hit[0]) if hit is not None else None

    def close(self) -> None:
        """Close the database."""
        self._db.close()


__all__ = ["MEDIA_TYPES", "MBTiles", "TileInfo"]
