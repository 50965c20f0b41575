"""KML and KMZ zones, parsed with ``fastkml``: Placemark polygons (also inside MultiGeometry).

The XML is parsed strictly with lxml (fastkml's own parse recovers from broken XML silently), then
every Placemark, in document order at any depth, is read by fastkml, so that errors name the
Placemark and its line. A Polygon's outer boundary
is the zone (inner boundaries, holes, are ignored with a note: the zone only gets larger); each
polygon of a MultiGeometry is a zone of its own (``"<name> part <k>"``). KML has no circles, so Points
are skipped with a note, and so are lines. Names come from the Placemark's ``<name>``, else
``"<file name> #<placemark index>"``. A KMZ is a zip file: its first ``.kml`` member is read.
"""

from __future__ import annotations

import io
import logging
import zipfile
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from fastkml import config
from fastkml.exceptions import FastKMLError
from fastkml.features import Placemark
from lxml import etree  # type: ignore[import-untyped]  # a dependency of pymavlink and of fastkml's parser

from gcsplan.errors import MissionFileError
from gcsplan.mission.zone_files._common import Collector
from gcsplan.mission.zone_files.geojson import pending_zones

KMZ_MAGIC = b"PK\x03\x04"


def read_kml(data: bytes, col: Collector) -> None:
    """Read KML (or KMZ) bytes into ``col`` (raises :class:`MissionFileError`)."""
    if data.startswith(KMZ_MAGIC):
        data = _kml_from_kmz(data, col)
    parser = etree.XMLParser(recover=False, resolve_entities=False, no_network=True, huge_tree=True)
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise col.fail(f"line {exc.lineno}:", f"not well-formed XML: {(exc.msg or '').split(chr(10))[0]}") from None
    if not isinstance(root.tag, str) or not root.tag.endswith("kml"):
        raise col.fail("", f"is XML but not KML (its root element is <{etree.QName(root).localname}>, expected <kml>)")
    ns = root.tag[:-3]
    name_spaces = {**config.NAME_SPACES, "kml": ns}
    count = 0
    for index, element in enumerate(root.iter(f"{ns}Placemark")):
        count += 1
        label = element.findtext(f"{ns}name")
        name = label.strip() if label and label.strip() else f"{col.file_name} #{index}"
        where = f"Placemark {index} ({name!r}, line {element.sourceline})"
        try:
            with _quiet_fastkml():
                placemark = Placemark.class_from_element(ns=ns, name_spaces=name_spaces, element=element,
                                                         strict=True)
                geometry = placemark.geometry
                shape: Any = None if geometry is None else geometry.__geo_interface__
        except (FastKMLError, ValueError, TypeError, IndexError, KeyError) as exc:  # fastkml's, on odd elements
            raise col.fail(where, f"cannot be read: {_one_line(exc.__cause__ or exc)}") from None
        if shape is None:
            col.note(f"{where} has no geometry; skipped")
            continue
        col.add_parts(pending_zones(shape, where, name, None, col, points_hint="KML has no circles"), name)
    if count == 0:
        col.note("no Placemark found")


@contextmanager
def _quiet_fastkml() -> Iterator[None]:
    """fastkml logs each error it then raises; the raised error is reported, so silence the log."""
    logger = logging.getLogger("fastkml")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(level)


def _kml_from_kmz(data: bytes, col: Collector) -> bytes:
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            names = [n for n in z.namelist() if n.lower().endswith(".kml")]
            if not names:
                raise col.fail("", "is a zip file (KMZ) without a .kml file inside")
            main = "doc.kml" if "doc.kml" in names else names[0]
            return z.read(main)
    except MissionFileError:
        raise
    # what zipfile raises on a damaged archive: bad headers, offsets, data, or what it cannot unpack
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, ValueError, NotImplementedError,
            RuntimeError, OSError) as exc:
        raise col.fail("", f"is not a valid KMZ (zip) file: {_one_line(exc)}") from None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 300 else text[:297] + "..."
