"""Every file reader, fed broken files: it loads them, or it raises a GcsplanError whose message is one line
naming the file; never another exception (a traceback for the user).

Inputs: truncations of valid files at many points, each field of a JSON/YAML file replaced by a value of
another type (or removed, or nested very deep), whole files nested very deep, and random bytes (hypothesis,
derandomized, a bounded number of examples), alone or spliced into a valid file. The command line is run
once per reader kind on a corrupt file: exit 1, one line on stderr, no traceback.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import subprocess
import sys
import traceback
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcsplan.errors import GcsplanError
from gcsplan.export.readers import load_package_file
from gcsplan.flight.record import load_record
from gcsplan.mission import load_mission
from gcsplan.mission.qgc_repair import RepairOptions, mission_from_plan
from gcsplan.mission.zone_files import read_zone_file
from gcsplan.sitl.record import merge_feature

REPO = Path(__file__).resolve().parent.parent
FIX = REPO / "tests" / "fixtures"
DEEP = 100_000  # far beyond Python's recursion limit
DEEP_YAML = 800  # beyond it too for PyYAML (which is slow on deeper inputs)
DEEP_FIELD_YAML = 30  # a YAML field nested deep, but not too deep to parse: the validator sees it
#: examples per hypothesis test (FUZZ_EXAMPLES=3000 for a longer hunt by hand)
FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "100")), derandomize=True, deadline=None,
                database=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

_FEATURE = {"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[8.0, 47.0], [8.1, 47.1]]},
            "properties": {"kind": "flown_sitl"}}


@dataclass(frozen=True)
class Reader:
    """A reader, the valid file it is fuzzed from (its text), the suffix its inputs get and how they are parsed."""

    name: str
    load: Callable[[Path], object]
    fixture: Path
    suffix: str
    syntax: str  # "json", "yaml", "text" or "binary"
    companions: tuple[Path, ...] = ()  # files the fixture refers to, copied next to every input
    refers_to_files: bool = False  # the input names other files (a mission's zones_from)

    def data(self) -> bytes:
        if self.name == "flight record":
            return json.dumps(_small_record(), sort_keys=True).encode("utf-8")
        if self.suffix == ".kmz":
            buf = io.BytesIO()
            with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
                z.writestr("doc.kml", self.fixture.read_bytes())
            return buf.getvalue()
        return self.fixture.read_bytes()


def _small_record() -> dict[str, Any]:
    """A recorded SITL flight with the track cut to 40 samples (same fields, a fraction of the size)."""
    doc = json.loads((FIX / "sitl_flights" / "rnd2_runin.json").read_text(encoding="utf-8"))
    doc["track"] = {k: v[:40] for k, v in doc["track"].items()}
    return doc


READERS = [
    Reader("mission yaml", load_mission, REPO / "missions" / "uav-route.yaml", ".yaml", "yaml",
           (REPO / "missions" / "uav-route-zones.geojson", REPO / "missions" / "uav-route-airspace.txt"), True),
    Reader("mission yaml (polygons)", load_mission, REPO / "missions" / "uav-polygons.yaml", ".yaml", "yaml"),
    Reader("zones geojson", read_zone_file, FIX / "zones" / "zones.geojson", ".geojson", "json"),
    Reader("zones kml", read_zone_file, FIX / "zones" / "zones.kml", ".kml", "text"),
    Reader("zones kmz", read_zone_file, FIX / "zones" / "zones.kml", ".kmz", "binary"),
    Reader("zones openair", read_zone_file, FIX / "zones" / "airspace.txt", ".txt", "text"),
    Reader("zones plan geofence", read_zone_file, FIX / "zones" / "fence.plan", ".plan", "json"),
    Reader("plan to repair",
           lambda p: mission_from_plan(p, RepairOptions(min_turn_radius_m=100.0, safety_margin_m=10.0)),
           FIX / "repair" / "inspection.plan", ".plan", "json"),
    Reader("plan to upload", load_package_file, REPO / "tests" / "golden" / "export-small.plan", ".plan", "json"),
    Reader("waypoints to upload", load_package_file, REPO / "tests" / "golden" / "export-small.waypoints",
           ".waypoints", "text"),
    Reader("flight record", load_record, FIX / "sitl_flights" / "rnd2_runin.json", ".json", "json"),
    Reader("trajectory geojson (flown track merged in)", lambda p: merge_feature(p, _FEATURE),
           REPO / "tests" / "golden" / "export-small.geojson", ".geojson", "json"),
]
BY_NAME = {r.name: r for r in READERS}
IDS = [r.name for r in READERS]


class BadAnswerError(Exception):
    """A reader's answer that breaks the contract."""


def outcome(reader: Reader, path: Path) -> str:
    """"ok", or "error" for a GcsplanError of one line naming the file; :class:`BadAnswerError` for anything else."""
    try:
        reader.load(path)
    except GcsplanError as exc:
        msg = str(exc)
        # a mission's error may name a zone file it lists (zones_from) instead: a file in the same folder
        named = path.name in msg or (reader.refers_to_files and msg.startswith(str(path.parent)))
        if "\n" in msg or not named:
            raise BadAnswerError(f"{type(exc).__name__} message is not one line naming {path.name}: {msg!r}") from exc
        return "error"
    except Exception as exc:  # any other exception is what this test is for
        where = [f"{Path(f.filename).name}:{f.lineno}" for f in traceback.extract_tb(exc.__traceback__)
                 if "/gcsplan/" in f.filename]
        text = " ".join(str(exc).split())[:200]
        raise BadAnswerError(f"{type(exc).__name__}: {text} (raised in {' < '.join(where[::-1][:3])})") from exc
    return "ok"


class Workspace:
    """A folder where inputs are written, with the reader's companion files beside them."""

    def __init__(self, root: Path, reader: Reader) -> None:
        self.dir = root / reader.name.replace(" ", "_").replace("(", "").replace(")", "")
        self.dir.mkdir(parents=True, exist_ok=True)
        for c in reader.companions:
            shutil.copy(c, self.dir / c.name)
        self.reader = reader
        self.count = 0

    def run(self, data: bytes | str, label: str) -> str:
        self.count += 1
        path = self.dir / f"case-{self.count % 50}{self.reader.suffix}"
        path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
        try:
            return outcome(self.reader, path)
        except BadAnswerError as exc:
            raise BadAnswerError(f"{self.reader.name}, {label}: {exc}") from None


def _check_all(ws: Workspace, cases: Iterator[tuple[str, bytes | str]]) -> dict[str, int]:
    """Run every case, collect the contract breaks; fail with the first few."""
    bad: list[str] = []
    counts = {"ok": 0, "error": 0}
    for label, data in cases:
        try:
            counts[ws.run(data, label)] += 1
        except BadAnswerError as exc:
            bad.append(str(exc))
    assert not bad, f"{len(bad)} inputs broke the contract; first ones:\n\n" + "\n\n".join(bad[:5])
    return counts


# --------------------------------------------------------------------------------------
# the fixtures are valid (so that the broken variants test something)
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", IDS)
def test_the_fixture_itself_loads(name: str, tmp_path: Path) -> None:
    reader = BY_NAME[name]
    assert Workspace(tmp_path, reader).run(reader.data(), "fixture") == "ok"


# --------------------------------------------------------------------------------------
# truncations
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", IDS)
def test_truncations_at_many_points(name: str, tmp_path: Path) -> None:
    reader = BY_NAME[name]
    data = reader.data()
    n = len(data)
    cuts = sorted({*range(0, min(n, 64)), *(round(i * n / 120) for i in range(120))} - {n})
    counts = _check_all(Workspace(tmp_path, reader), ((f"cut at byte {k}", data[:k]) for k in cuts))
    assert counts["error"] > 0  # most truncations are errors


# --------------------------------------------------------------------------------------
# wrong types at every field (JSON and YAML)
# --------------------------------------------------------------------------------------

_SENTINEL = "__gcsplan_fuzz_deep__"
REPLACEMENTS: tuple[object, ...] = (None, "x", "", "1.5", [], [1, 2], {}, {"a": 1}, 0, -1, 1.5, 1e308, -1e308, 2**70,
                                   math.nan, math.inf, True, _SENTINEL)


def _paths(node: object, prefix: tuple[object, ...] = ()) -> Iterator[tuple[object, ...]]:
    """Every field path of a parsed document (long lists and big mappings: the first two entries and the last)."""
    if isinstance(node, dict):
        keys = list(node)
        for k in keys if len(keys) <= 12 else [*keys[:2], keys[-1]]:
            v = node[k]
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        idx = list(range(len(node))) if len(node) <= 3 else [0, 1, len(node) - 1]
        for i in idx:
            yield (*prefix, i)
            yield from _paths(node[i], (*prefix, i))


def _replaced(doc: object, path: tuple[object, ...], value: object) -> object:
    """A copy of ``doc`` with the field at ``path`` set to ``value`` (or removed when ``value`` is ``_REMOVE``)."""
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(doc, dict):
        out = dict(doc)
        if not rest and value is _REMOVE:
            del out[head]
        else:
            out[head] = _replaced(doc[head], rest, value)  # type: ignore[index]
        return out
    assert isinstance(doc, list) and isinstance(head, int)
    out_l = list(doc)
    if not rest and value is _REMOVE:
        del out_l[head]
    else:
        out_l[head] = _replaced(doc[head], rest, value)
    return out_l


_REMOVE = object()


def _dump(doc: object, syntax: str) -> str:
    if syntax == "json":
        return json.dumps(doc).replace(json.dumps(_SENTINEL), "[" * DEEP + "]" * DEEP)
    return yaml.safe_dump(doc, sort_keys=False).replace(_SENTINEL, "[" * DEEP_FIELD_YAML + "]" * DEEP_FIELD_YAML)


def _field_cases(reader: Reader) -> Iterator[tuple[str, str]]:
    text = reader.data().decode("utf-8")
    doc = json.loads(text) if reader.syntax == "json" else yaml.safe_load(text)
    for path in _paths(doc):
        where = ".".join(str(p) for p in path)
        for value in (*REPLACEMENTS, _REMOVE):
            shown = "removed" if value is _REMOVE else ("deeply nested" if value == _SENTINEL else repr(value))
            yield f"{where} = {shown}", _dump(_replaced(doc, path, value), reader.syntax)


@pytest.mark.parametrize("name", [r.name for r in READERS if r.syntax in ("json", "yaml")])
def test_every_field_replaced_by_a_wrong_type(name: str, tmp_path: Path) -> None:
    reader = BY_NAME[name]
    counts = _check_all(Workspace(tmp_path, reader), _field_cases(reader))
    assert counts["error"] > 0


@pytest.mark.parametrize("name", IDS)
def test_a_whole_file_nested_very_deep(name: str, tmp_path: Path) -> None:
    ws = Workspace(tmp_path, BY_NAME[name])
    n = DEEP_YAML if BY_NAME[name].syntax == "yaml" else DEEP
    cases = [("deep list", "[" * n + "]" * n), ("deep mapping", '{"a": ' * n + "1" + "}" * n),
             ("deep unclosed", "[" * n), ("deep yaml block", "".join(" " * i + "-\n" for i in range(DEEP_YAML))),
             ("deep xml", "<kml>" + "<a>" * DEEP + "</a>" * DEEP + "</kml>"),
             ("huge integer", '{"type": "FeatureCollection", "fileType": "Plan", "version": ' + "9" * 5000 + "}"),
             ("NaN and Infinity", '{"type": "FeatureCollection", "fileType": "Plan", "version": NaN, "x": Infinity}')]
    _check_all(ws, iter(cases))


# --------------------------------------------------------------------------------------
# random bytes (hypothesis)
# --------------------------------------------------------------------------------------

_PREFIXES = (b"", b"{", b'{"type": "FeatureCollection", "features": [', b'{"fileType": "Plan", ', b"<kml>",
             b"<?xml version='1.0'?><kml xmlns='http://www.opengis.net/kml/2.2'>", b"PK\x03\x04", b"AC R\nAN x\n",
             b"QGC WPL 110\n", b"\xef\xbb\xbf", b"start:\n  ")


@pytest.fixture(scope="module")
def fuzz_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("name", IDS)
@FUZZ
@given(prefix=st.sampled_from(_PREFIXES), body=st.binary(max_size=600))
def test_random_bytes(name: str, fuzz_root: Path, prefix: bytes, body: bytes) -> None:
    Workspace(fuzz_root, BY_NAME[name]).run(prefix + body, f"bytes {prefix + body!r:.200}")


_TOKENS = ("[", "]", "{", "}", ",", ":", '"', "null", "true", "1e999", "-1", "0", "NaN", "\n", "\t", " ", "- ", "#",
           "<", ">", "</", "*", "DP ", "DC ", "V X=", "47:00:00 N", "\x00", "\u00e9", "9" * 30)
_JUNK = st.one_of(st.binary(max_size=40), st.text(max_size=40).map(lambda s: s.encode("utf-8")),
                  st.lists(st.sampled_from(_TOKENS), max_size=8).map(lambda t: "".join(t).encode("utf-8")))


@pytest.mark.parametrize("name", IDS)
@FUZZ
@given(data=st.data(), junk=_JUNK)
def test_random_bytes_spliced_into_a_valid_file(name: str, fuzz_root: Path, data: st.DataObject, junk: bytes) -> None:
    reader = BY_NAME[name]
    text = reader.data()
    i = data.draw(st.integers(0, len(text)), label="from")
    j = data.draw(st.integers(i, min(len(text), i + 60)), label="to")
    Workspace(fuzz_root, reader).run(text[:i] + junk + text[j:], f"bytes {i}:{j} replaced by {junk!r}")


# --------------------------------------------------------------------------------------
# trajectory.json beside a .plan flown in SITL: read for the margin and R_min, else a note and the defaults
# --------------------------------------------------------------------------------------

_SIDECAR = json.dumps({"mission": {"safety_margin_m": 30.0, "min_turn_radius_m": 150.0, "name": "m"}}).encode()


def _sidecar_cases() -> Iterator[bytes]:
    yield from (_SIDECAR[:k] for k in range(len(_SIDECAR)))
    doc = json.loads(_SIDECAR)
    for path in _paths(doc):
        for value in REPLACEMENTS:
            yield _dump(_replaced(doc, path, value), "json").encode()
    yield from (b"[" * DEEP, b'{"mission": ' * DEEP, b'{"mission": {"safety_margin_m": 1' + b"0" * 400 + b"}}")


def _check_sidecar(folder: Path, data: bytes) -> None:
    """A corrupt ``trajectory.json`` beside a flown file is read (margin and R_min valid) or a one-line
    GcsplanError naming it, never another exception and never a silent margin of 0 (issue 17, item 8)."""
    from gcsplan.app.fly_inputs import sidecar_margin as _sidecar

    side = folder / "trajectory.json"
    side.write_bytes(data)
    notes: list[str] = []
    try:
        margin, radius = _sidecar(folder / "mission.plan", notes)
    except GcsplanError as exc:
        text = str(exc)
        assert "\n" not in text and str(side) in text, text
        return
    except Exception as exc:  # any other exception is what this test is for
        raise AssertionError(f"trajectory.json {data[:120]!r}...: {type(exc).__name__}: {exc}") from exc
    assert isinstance(margin, float) and margin >= 0 and isinstance(radius, float) and radius > 0
    assert len(notes) == 1 and "\n" not in notes[0]


def test_the_trajectory_json_beside_a_flown_plan_is_read_or_refused_naming_it(tmp_path: Path) -> None:
    notes: list[str] = []
    (tmp_path / "trajectory.json").write_bytes(_SIDECAR)
    from gcsplan.app.fly_inputs import sidecar_margin as _sidecar

    assert _sidecar(tmp_path / "mission.plan", notes) == (30.0, 150.0)
    for data in _sidecar_cases():
        _check_sidecar(tmp_path, data)


@FUZZ
@given(body=st.binary(max_size=300))
def test_the_trajectory_json_beside_a_flown_plan_survives_random_bytes(fuzz_root: Path, body: bytes) -> None:
    folder = fuzz_root / "sidecar"
    folder.mkdir(exist_ok=True)
    _check_sidecar(folder, b'{"mission": ' + body)


# --------------------------------------------------------------------------------------
# the command line: one line on stderr, exit 1, no traceback
# --------------------------------------------------------------------------------------


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "gcsplan", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120, check=False)


def _assert_one_line_error(proc: subprocess.CompletedProcess[str], file: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "unexpected" not in proc.stderr, proc.stderr
    assert file in lines[0], lines[0]


def _corrupt(name: str) -> str:
    """A corrupt variant of a reader's fixture: cut in the middle and a wrong type spliced in."""
    text = BY_NAME[name].data().decode("utf-8")
    return text[: len(text) // 2] + "[[[ \x00 }"


@pytest.mark.parametrize(("name", "args"), [
    ("mission yaml", ("validate", "BAD.yaml")),
    ("plan to repair", ("plan", "BAD.plan", "--min-turn-radius-m", "100", "--safety-margin-m", "10")),
    ("zones geojson", ("plan", "GOOD.yaml", "--zones", "BAD.geojson")),
    ("zones kml", ("plan", "GOOD.yaml", "--zones", "BAD.kml")),
    ("zones openair", ("plan", "GOOD.yaml", "--zones", "BAD.txt")),
    ("zones plan geofence", ("plan", "GOOD.yaml", "--zones", "BAD.plan")),
    # the file is read before any link is opened (nothing listens on that loopback port anyway)
    ("waypoints to upload", ("upload", "BAD.waypoints", "--connect", "udpout://127.0.0.1:9")),
    ("plan to upload", ("upload", "BAD.plan", "--connect", "udpout://127.0.0.1:9")),
])
def test_the_cli_reports_a_corrupt_file_in_one_line(name: str, args: tuple[str, ...], tmp_path: Path) -> None:
    bad = next(a for a in args if a.startswith("BAD."))
    (tmp_path / bad).write_text(_corrupt(name), encoding="utf-8")
    shutil.copy(REPO / "tests" / "golden" / "export-small.yaml", tmp_path / "GOOD.yaml")
    _assert_one_line_error(_cli(*args, cwd=tmp_path), bad)
