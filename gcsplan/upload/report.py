"""What an upload did (:class:`UploadReport`) and what the vehicle holds after a failure.

The ``STATE_*`` texts are the ``vehicle_state`` of an :class:`~gcsplan.errors.UploadError`:
one line a user reads to know whether the vehicle's mission can still be flown.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gcsplan.upload.identity import MissionIdentity
from gcsplan.upload.readback import ReadbackComparison

__all__ = [
    "STATE_MISMATCH",
    "STATE_REJECTED",
    "STATE_UNCHANGED",
    "STATE_UNDEFINED",
    "STATE_UPLOADED_UNVERIFIED",
    "UploadReport",
    "mismatch_state",
]

STATE_UNCHANGED = "unchanged: no mission was sent; the vehicle's mission is unchanged"
STATE_REJECTED = (
    "rejected: the vehicle rejected the upload; per the protocol its mission should be "
    "unchanged, but ArduPilot may hold a mix of the old and the new mission — upload again"
)
STATE_UNDEFINED = "undefined: the vehicle's mission is now undefined and must be uploaded again"
STATE_MISMATCH = "differs: the vehicle holds a mission that differs from the plan — do not fly it; upload again"
STATE_UPLOADED_UNVERIFIED = (
    "unverified: the upload was accepted but could not be read back — "
    "treat the vehicle's mission as unknown and upload again"
)


_PLAN_NAMES = {"mission": "mission", "fence": "fence", "rally": "rally points"}


def mismatch_state(mission: ReadbackComparison, fence: ReadbackComparison | None,
                   rally: ReadbackComparison | None) -> str:
    """The ``vehicle_state`` after a read-back that differs: :data:`STATE_MISMATCH` when the mission differs,
    else which of fence and rally points differ and that the rest matches.

    >>> from gcsplan.upload.readback import compare_readback
    >>> mission, fence = compare_readback([], [], "generic"), compare_readback([], [], "generic", kind="fence")
    >>> short = ReadbackComparison(kind="rally", storage="generic", n_sent=2, n_received=0, n_exact=0,
    ...                            n_within_tolerance=0, n_skipped=0)
    >>> mismatch_state(mission, fence, short).split(" — ")[0]
    'differs: the vehicle holds the planned mission and fence but its rally points differ from the plan'
    """
    if not mission.ok:
        return STATE_MISMATCH
    compared = [c for c in (fence, rally) if c is not None]
    good = ["mission"] + [_PLAN_NAMES[c.kind] for c in compared if c.ok]
    bad = [_PLAN_NAMES[c.kind] for c in compared if not c.ok]
    if not bad:
        return STATE_MISMATCH
    return (f"differs: the vehicle holds the planned {' and '.join(good)} but its {' and '.join(bad)} "
            f"differ{'s' if bad == ['fence'] else ''} from the plan — do not fly it; upload again")


@dataclass(frozen=True, slots=True, kw_only=True)
class UploadReport:
    """What :func:`~gcsplan.upload.session.upload_package` did; only ever returned when the read-back matched."""

    url: str
    vehicle_autopilot: str  # "ardupilot", "px4", "generic" or "unknown" (from the heartbeat)
    vehicle_type: str  # e.g. "FIXED_WING"
    system_id: int
    profile: str  # the profile the mission was encoded for and checked against
    note: str  # e.g. why a generic vehicle got the package's profile
    n_mission_items: int
    n_fence_items: int  # fence items uploaded (0 when skipped or none)
    fence_note: str
    mission_attempts: int
    message_timeout_s: float
    upload_time_s: float
    readback_time_s: float
    mission_readback: ReadbackComparison
    fence_readback: ReadbackComparison | None = None
    warnings: tuple[str, ...] = field(default=())
    #: what identifies the uploaded mission and fence on the vehicle (``gcsplan check`` shows it again)
    identity: MissionIdentity | None = None
    #: how the adaptive transfer went (round trip, retransmissions); "" for mavsdk's transfer
    link_note: str = ""
    #: the rally points read back (issue 19); None when the package had none
    rally_readback: ReadbackComparison | None = None

    @property
    def readback_ok(self) -> bool:
        """True: the vehicle holds what was planned (always True in a returned report)."""
        return (self.mission_readback.ok and (self.fence_readback is None or self.fence_readback.ok)
                and (self.rally_readback is None or self.rally_readback.ok))

    def summary_lines(self) -> tuple[str, ...]:
        """Lines for the command line summary."""
        lines = [
            f"vehicle: {self.vehicle_autopilot} {self.vehicle_type.lower()} (system {self.system_id}) on {self.url}",
            f"profile: {self.profile}" + (f" — {self.note}" if self.note else ""),
            f"mission: {self.n_mission_items} items uploaded in {self.mission_attempts} attempt(s)",
            f"fence: {self.n_fence_items} items" + (f" — {self.fence_note}" if self.fence_note else ""),
            f"time: upload {self.upload_time_s:.2f} s, read-back {self.readback_time_s:.2f} s "
            f"(per-message timeout {self.message_timeout_s:g} s)",
            "read-back " + self.mission_readback.summary(),
        ]
        if self.fence_readback is not None:
            lines.append("read-back " + self.fence_readback.summary())
        if self.rally_readback is not None:
            lines.append("read-back " + self.rally_readback.summary())
        if self.identity is not None:
            lines.append("vehicle ids: " + self.identity.describe())
        if self.link_note:
            lines.append("link: " + self.link_note)
        for comparison in (self.mission_readback, self.fence_readback, self.rally_readback):
            if comparison is not None:
                lines.extend(f"  note: {note}" for note in comparison.notes)
        lines.extend(f"  warning: {w}" for w in self.warnings)
        return tuple(lines)
