"""Compare what was sent to a vehicle with what it reports back, item by item.

Differences the vehicle's storage explains (:mod:`gcsplan.upload.storage`) are tolerated and
counted in the notes; anything else is an :class:`ItemDifference`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from gcsplan.mavlink.definitions import MAV_FRAME_GLOBAL
from gcsplan.mavlink.frames import GLOBAL_FRAMES, frame_without_int
from gcsplan.mavlink.items import PROFILES, RawItem
from gcsplan.settings import Autopilot
from gcsplan.units import deg_e7_to_deg
from gcsplan.upload.storage import (
    altitude_cm_tolerates,
    field_rule,
    home_in_item0,
    latlon_tolerance_deg_e7,
    position_tolerates,
    same_f32,
    stores_altitude_cm,
)

__all__ = ["ItemDifference", "ReadbackComparison", "compare_readback"]

_FRAME_NOTE = "frames come back without the _INT suffix"
_FRAME_INT_NOTE = "frames come back as their _INT synonym"
_LATLON_NOTE = "PX4 latitude/longitude ±1e-7°"
_PARAM_XY_NOTE = "PX4 keeps x/y of an item without position (MAV_FRAME_MISSION) as float32"
_ALTITUDE_NOTE = "ArduPilot stores altitudes in centimetres"
#: MAV_FRAME_MISSION (a command without a position)
MAV_FRAME_MISSION = 2
_AP_MISSION_FRAME_NOTE = "ArduPilot reads a command without a position (MAV_FRAME_MISSION) back in MAV_FRAME_GLOBAL"


@dataclass(frozen=True, slots=True, kw_only=True)
class ItemDifference:
    """One field of one item that the vehicle holds differently from what was sent."""

    kind: str  # "mission" or "fence"
    seq: int
    field: str
    sent: float
    received: float
    allowed: str

    def describe(self) -> str:
        """Human-readable one-liner, e.g. ``mission item 7 z: sent 120.0, vehicle has 121.0``."""
        return (
            f"{self.kind} item {self.seq} {self.field}: sent {_fmt(self.sent)}, vehicle has "
            f"{_fmt(self.received)} (allowed: {self.allowed})"
        )


def _fmt(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:.7g}"


@dataclass(frozen=True, slots=True, kw_only=True)
class ReadbackComparison:
    """Result of comparing what was sent with what the vehicle reports back.

    ``n_exact`` items came back bit-identical (after the float32 of the wire),
    ``n_within_tolerance`` differ only as the vehicle's storage implies (``notes`` says how),
    ``n_skipped`` were not compared (ArduPilot's item 0, which the vehicle replaces by home).
    """

    kind: str
    storage: str
    n_sent: int
    n_received: int
    n_exact: int
    n_within_tolerance: int
    n_skipped: int
    differences: tuple[ItemDifference, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """True when the counts agree and no field differs beyond its tolerance."""
        return self.n_sent == self.n_received and not self.differences

    def summary(self) -> str:
        """One line: counts and verdict."""
        if self.n_sent != self.n_received:
            return f"{self.kind}: MISMATCH — sent {self.n_sent} items, vehicle holds {self.n_received}"
        n_bad = len({d.seq for d in self.differences})
        verdict = "match" if self.ok else f"MISMATCH in {n_bad} item{'s' if n_bad != 1 else ''}"
        parts = [f"{self.n_exact} exact"]
        if self.n_within_tolerance:
            parts.append(f"{self.n_within_tolerance} within storage tolerance")
        if self.n_skipped:
            parts.append(f"{self.n_skipped} skipped (home)")
        return f"{self.kind}: {verdict} — {self.n_sent} items ({', '.join(parts)})"


class _ItemComparer:
    """Compares one sent item with its read-back; collects differences and tolerated notes."""

    def __init__(self, kind: str, storage: str, sent: RawItem, tolerated: dict[str, int]) -> None:
        self.kind = kind
        self.storage = storage
        self.sent = sent
        self.tolerated = tolerated
        self.diffs: list[ItemDifference] = []
        self.exact = True

    def diff(self, name: str, s: float, r: float, allowed: str) -> None:
        self.diffs.append(
            ItemDifference(kind=self.kind, seq=self.sent.seq, field=name, sent=s, received=r, allowed=allowed)
        )

    def tolerate(self, note: str) -> None:
        self.exact = False
        self.tolerated[note] = self.tolerated.get(note, 0) + 1

    def compare(self, received: RawItem) -> None:
        sent = self.sent
        # autocontinue means nothing for fence items, and ArduPilot's fence storage does not keep it.
        names = (("command", "mission_type") if self.kind in ("fence", "rally")
                 else ("command", "autocontinue", "mission_type"))
        for name in names:
            s_val, r_val = getattr(sent, name), getattr(received, name)
            if s_val != r_val:
                self.diff(name, s_val, r_val, "exact")
        if (self.storage == Autopilot.ARDUPILOT and sent.frame == MAV_FRAME_MISSION
                and received.frame == MAV_FRAME_GLOBAL):
            self.tolerate(_AP_MISSION_FRAME_NOTE)
        elif frame_without_int(sent.frame) != frame_without_int(received.frame):
            self.diff("frame", sent.frame, received.frame, "exact (a *_INT frame may come back without _INT)")
        elif sent.frame != received.frame:
            self.tolerate(_FRAME_NOTE if received.frame == frame_without_int(received.frame) else _FRAME_INT_NOTE)
        self._compare_position(received)
        for name in ("param1", "param2", "param3", "param4"):
            self._compare_param(name, getattr(sent, name), getattr(received, name))

    def _compare_position(self, received: RawItem) -> None:
        sent = self.sent
        allowed_int = latlon_tolerance_deg_e7(self.storage)
        for name in ("x", "y"):
            s_int, r_int = getattr(sent, name), getattr(received, name)
            if s_int != r_int and sent.frame not in GLOBAL_FRAMES and position_tolerates(
                self.storage, sent.frame, s_int, r_int
            ):
                self.tolerate(_PARAM_XY_NOTE)
            elif abs(s_int - r_int) > allowed_int:
                allowed = "exact degE7" if not allowed_int else "±1 degE7 (PX4 stores double degrees)"
                self.diff(name, s_int, r_int, allowed)
            elif s_int != r_int:
                self.tolerate(_LATLON_NOTE)
        positional = sent.frame in GLOBAL_FRAMES
        if stores_altitude_cm(self.storage) and positional and self.kind == "mission":
            if not altitude_cm_tolerates(sent.z, received.z):
                self.diff("z", sent.z, received.z, "±0.01 m (ArduPilot stores altitude in centimetres)")
            elif not same_f32(sent.z, received.z):
                self.tolerate(_ALTITUDE_NOTE)
        elif not same_f32(sent.z, received.z):
            self.diff("z", sent.z, received.z, "exact float32")

    def _compare_param(self, name: str, s_f: float, r_f: float) -> None:
        if same_f32(s_f, r_f):
            return
        rule = field_rule(self.storage, self.sent.command, name) if self.kind == "mission" else None
        check = rule.tolerates if rule is not None else None
        if rule is not None and check is not None and check(s_f, r_f):
            self.tolerate(rule.description)
            return
        self.diff(name, s_f, r_f, rule.description if rule is not None and check is not None else "exact float32")


def _home_note(item: RawItem) -> str:
    return (
        f"item 0 is the vehicle's home: {deg_e7_to_deg(item.x):.7f}, {deg_e7_to_deg(item.y):.7f}, "
        f"{item.z:.2f} m (ArduPilot replaces whatever is sent at seq 0)"
    )


def compare_readback(
    sent: Sequence[RawItem],
    received: Sequence[RawItem],
    storage: str,
    *,
    kind: str = "mission",
) -> ReadbackComparison:
    """Compare items sent to a vehicle with the items it reports back.

    Parameters
    ----------
    sent, received : sequence of RawItem
        What was uploaded and what was downloaded, in sequence order.
    storage : str
        How the vehicle stores items (:class:`gcsplan.settings.Autopilot`): ``"ardupilot"``
        (item 0 replaced by home, NAV_WAYPOINT param2/param3 in whole metres 0–255, loiter radii
        rounded, altitude in centimetres), ``"px4"`` (NAV_WAYPOINT param3 not stored, yaw wrapped
        to [0, 360°) via float32 radians, unused parameters 0, lat/lon ±1e-7°, x/y of MAV_FRAME_MISSION
        items as float32) or ``"generic"`` (bit-exact after the wire's float32). For every
        storage: ``current`` is vehicle state and is not compared, and a ``*_INT`` frame may come
        back as its non-INT synonym (common.xml). The rules are :mod:`gcsplan.upload.storage`.
    kind : str
        ``"mission"`` or ``"fence"`` (fence items are compared exactly, except ``autocontinue``,
        which means nothing for a fence).

    Returns
    -------
    ReadbackComparison
        ``.ok`` is True only if the counts agree and every field is within tolerance.

    Examples
    --------
    >>> wp = RawItem(seq=1, frame=6, command=16, param3=12.7, x=473977000, y=85456000, z=50.0)
    >>> home = RawItem(seq=0, frame=0, command=16, current=1)
    >>> back = [RawItem(seq=0, frame=0, command=16, x=1, y=2, z=400.0),
    ...         RawItem(seq=1, frame=3, command=16, param3=12.0, x=473977000, y=85456000, z=50.0)]
    >>> compare_readback([home, wp], back, "ardupilot").ok
    True
    >>> compare_readback([home, wp], back, "generic").ok
    False
    """
    if storage not in PROFILES:
        raise ValueError(f"storage must be one of {PROFILES}, got {storage!r}")
    tolerated: dict[str, int] = {}
    differences: list[ItemDifference] = []
    n_exact = n_tol = n_skipped = 0
    notes: list[str] = []
    for index, (s_item, r_item) in enumerate(zip(sent, received, strict=False)):
        if kind == "mission" and home_in_item0(storage) and index == 0:
            n_skipped += 1
            notes.append(_home_note(r_item))
            continue
        if r_item.seq != s_item.seq:
            differences.append(
                ItemDifference(
                    kind=kind, seq=s_item.seq, field="seq", sent=s_item.seq, received=r_item.seq, allowed="exact"
                )
            )
            continue
        comparer = _ItemComparer(kind, storage, s_item, tolerated)
        comparer.compare(r_item)
        differences.extend(comparer.diffs)
        if comparer.diffs:
            continue
        if comparer.exact:
            n_exact += 1
        else:
            n_tol += 1
    for text, count in sorted(tolerated.items()):
        notes.append(f"{text} ({count}×)")
    return ReadbackComparison(
        kind=kind,
        storage=storage,
        n_sent=len(sent),
        n_received=len(received),
        n_exact=n_exact,
        n_within_tolerance=n_tol,
        n_skipped=n_skipped,
        differences=tuple(differences),
        notes=tuple(notes),
    )
