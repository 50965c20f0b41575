"""Uploads that survive real links: slow radios, long round trips, loss (issue 20, part 2).

:func:`upload_package_adaptive` does what :func:`~gcsplan.upload.session.upload_package` does (find the
autopilot, check the profile and the vehicle's parameters, upload mission, fence and rally points, read them
back and compare them) with gcsplan's own mission protocol client
(:class:`~gcsplan.upload.mission_protocol.MissionClient`:
retransmission timer from the measured round trip, duplicate and out-of-order requests handled) on a
pymavlink connection, instead of mavsdk's transfer, which gives up on links with round trips above
about one second. Signing is pymavlink's own (every message sent is signed; messages from the vehicle
must be signed with the key too).

Nothing is lost: the vehicle's mission, fence and (for a package with rally points) rally points are read
first. If the new ones cannot be sent to the end, gcsplan reads what the vehicle holds and, where a plan is no
longer the previous one (ArduPilot truncates its mission to the new count as soon as a transfer starts and
replaces items as they arrive; rally points too), uploads the previous plan again and reads it back. The error
then says, plan by plan, which of these is true.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from gcsplan.errors import LinkLostError, UploadError, VehicleNotFoundError, VehicleRejectedError
from gcsplan.mavlink.items import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionPackage,
    RawItem,
)
from gcsplan.settings import Autopilot
from gcsplan.upload.identity import MissionIdentity, readback_hash
from gcsplan.upload.mission_protocol import MissionClient, RoundTrip, TransferFailedError, TransferRejectedError
from gcsplan.upload.readback import ReadbackComparison, compare_readback
from gcsplan.upload.report import STATE_UNCHANGED, STATE_UPLOADED_UNVERIFIED, UploadReport, mismatch_state
from gcsplan.upload.session import (
    DEFAULT_MESSAGE_TIMEOUT_S,
    DEFAULT_RETRIES,
    DEFAULT_TIMEOUT_S,
    _check_package,
    _choose_profile,
    _fence_note,
    _verify,
)
from gcsplan.upload.signing_relay import pymavlink_device
from gcsplan.upload.vehicle_params import decode_param_value, parameter_names

if TYPE_CHECKING:
    from gcsplan.asflown.vehicle_record import VehicleRecord
    from gcsplan.upload.check import CheckReport
    from gcsplan.upload.signing import SigningKey

__all__ = ["LINK_LOST_AFTER_S", "check_package_adaptive", "upload_package_adaptive", "uses_adaptive_transfer"]

#: Without a heartbeat for this long the link counts as lost (MAVLink: a system is gone after 5 missed beats)
LINK_LOST_AFTER_S = 5.0
_GCS_SYSTEM, _GCS_COMPONENT = 255, 190
_MAV_TYPE_GCS, _MAV_AUTOPILOT_INVALID = 6, 8
_AUTOPILOTS = {3: Autopilot.ARDUPILOT, 12: Autopilot.PX4}
_VEHICLE_TYPES = {1: "FIXED_WING", 2: "QUADROTOR", 10: "GROUND_ROVER", 13: "HEXAROTOR", 19: "VTOL_TAILSITTER_DUOROTOR"}
#: the ``kind`` of :func:`~gcsplan.upload.readback.compare_readback` and the name in messages, by mission_type
_KINDS = {MISSION_TYPE_MISSION: "mission", MISSION_TYPE_FENCE: "fence", MISSION_TYPE_RALLY: "rally"}
_NAMES = {MISSION_TYPE_MISSION: "mission", MISSION_TYPE_FENCE: "fence", MISSION_TYPE_RALLY: "rally points"}


def _plan_text(mission_type: int, n_items: int) -> str:
    """``mission (12 items)``, ``fence (2 items)``, ``rally points (3 items)``."""
    return f"{_NAMES[mission_type]} ({n_items} item{'s' if n_items != 1 else ''})"


def _join(parts: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def uses_adaptive_transfer(url: str, transfer: str) -> bool:
    """Whether ``--transfer`` (``auto``, ``mavsdk`` or ``adaptive``) means the adaptive transfer on ``url``.

    ``auto`` picks it for a serial link (a telemetry radio: SiK, RFD900) and mavsdk's for UDP and TCP.

    >>> uses_adaptive_transfer("serial:///dev/ttyUSB0:57600", "auto"), uses_adaptive_transfer("udpin://:14550", "auto")
    (True, False)
    """
    if transfer == "auto":
        return url.startswith("serial:")
    return transfer == "adaptive"


@dataclass(slots=True)
class _Vehicle:
    """The open link: the pymavlink connection, who answers on it, and the signing key's timestamp store."""

    conn: Any
    url: str
    autopilot: str
    vehicle_type: str
    system_id: int
    key: SigningKey | None

    def client(self, initial_rto_s: float) -> MissionClient:
        """The mission protocol client on this link (several requests in flight on ArduPilot)."""
        return MissionClient(self.conn, pipelined_download=self.autopilot == Autopilot.ARDUPILOT,
                             round_trip=RoundTrip(initial_rto_s=initial_rto_s), heartbeat=self.beat, alive=self.alive)

    def beat(self) -> None:
        self.conn.mav.heartbeat_send(_MAV_TYPE_GCS, _MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def alive(self) -> bool:
        heard = self.conn.messages.get("HEARTBEAT")
        return heard is not None and time.time() - float(getattr(heard, "_timestamp", 0.0)) < LINK_LOST_AFTER_S

    def signing_hint(self) -> str:
        """With a key: why the vehicle may not answer (its messages unsigned or signed with another key), or ""."""
        signing = getattr(self.conn.mav, "signing", None)
        if self.key is None or signing is None:
            return ""
        unsigned, bad, good = int(signing.unsigned_count), int(signing.badsig_count), int(signing.goodsig_count)
        if good or not (unsigned or bad):
            return ""
        return (f"; the vehicle's messages are not signed with the key of {self.key.path} ({unsigned} unsigned, "
                f"{bad} with another key, none with it): it may hold another signing key, or none set by "
                "`gcsplan signing setup`")

    def close(self) -> None:
        signing = getattr(self.conn.mav, "signing", None)
        if self.key is not None and signing is not None and signing.sign_outgoing:
            from gcsplan.upload.signing import TimestampStore

            TimestampStore.beside(self.key).save(int(signing.timestamp))
        self.conn.close()


def _identity(mission: Sequence[RawItem], fence: Sequence[RawItem] | None, storage: str) -> MissionIdentity:
    """What identifies the read-back mission and fence (this pymavlink decodes no opaque ids: hashes only; None: not
    read)."""
    return MissionIdentity(mission_opaque_id=None, fence_opaque_id=None, rally_opaque_id=None,
                           mission_hash=readback_hash(mission, storage, kind="mission"),
                           fence_hash=None if fence is None else readback_hash(fence, storage, kind="fence"))


def _open(url: str, key: SigningKey | None, timeout_s: float) -> _Vehicle:
    """Connect, wait for an autopilot's heartbeat and (with ``key``) start signing."""
    from pymavlink import mavutil

    device, baud = pymavlink_device(url)
    try:
        conn = mavutil.mavlink_connection(device, baud=baud, source_system=_GCS_SYSTEM,
                                          source_component=_GCS_COMPONENT, autoreconnect=False)
    except Exception as exc:  # pymavlink raises socket, serial and OS errors
        raise UploadError(f"cannot open connection {url!r}: {exc}", STATE_UNCHANGED) from exc
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        conn.mav.heartbeat_send(_MAV_TYPE_GCS, _MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is None or hb.type == _MAV_TYPE_GCS or hb.autopilot == _MAV_AUTOPILOT_INVALID:
            continue
        conn.target_system, conn.target_component = hb.get_srcSystem(), hb.get_srcComponent()
        vehicle = _Vehicle(conn=conn, url=url, autopilot=_AUTOPILOTS.get(int(hb.autopilot), Autopilot.GENERIC),
                           vehicle_type=_VEHICLE_TYPES.get(int(hb.type), f"MAV_TYPE {hb.type}"),
                           system_id=hb.get_srcSystem(), key=key)
        if key is not None:
            _start_signing(vehicle, key)
        return vehicle
    conn.close()
    raise VehicleNotFoundError(f"no autopilot answered on {url} within {timeout_s:g} s; check the URL, the link and "
                               "that the vehicle is powered", STATE_UNCHANGED)


def _start_signing(vehicle: _Vehicle, key: SigningKey) -> None:
    """Sign every message from now on, after the last timestamp this key used; accept only signed ones."""
    from gcsplan.upload.signing import TimestampStore

    if not vehicle.conn.mavlink20():
        vehicle.conn.close()
        raise UploadError(f"{vehicle.url}: the vehicle speaks MAVLink 1, which cannot be signed; nothing was sent",
                          STATE_UNCHANGED)
    start = TimestampStore.beside(key).next_start()
    vehicle.conn.setup_signing(key.secret, sign_outgoing=True, initial_timestamp=start)


def _read_parameters(vehicle: _Vehicle, client: MissionClient, names: Sequence[str]) -> dict[str, float]:
    """The named parameters (PARAM_REQUEST_READ, retransmitted on the measured time-out); missing ones left out.

    A vehicle that answers none of three requests for the first name has no parameter protocol: the
    answer is then empty.
    """
    conn, got = vehicle.conn, {}
    for name in names:
        for _ in range(3):
            conn.mav.param_request_read_send(conn.target_system, conn.target_component, name.encode(), -1)
            until = time.monotonic() + client.round_trip.rto_s
            while time.monotonic() < until and name not in got:
                m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
                if m is not None and m.get_srcSystem() == conn.target_system and \
                        str(m.param_id).rstrip("\x00") == name:
                    got[name] = decode_param_value(m.param_value, m.param_type,
                                                   bytewise=vehicle.autopilot == Autopilot.PX4)
            if name in got:
                break
        if not got:
            return got
    return got


def _vehicle_notes(vehicle: _Vehicle, client: MissionClient, pkg: MissionPackage, record: VehicleRecord | None
                   ) -> list[str]:
    if record is None:
        return []
    from gcsplan.upload.vehicle_check import vehicle_notes

    if record.profile != pkg.profile:
        return [f"the mission's vehicle record is for {record.profile}, the package for {pkg.profile}; "
                "vehicle parameters not compared"]
    names = parameter_names(record.profile)
    if not names:
        return []
    return vehicle_notes(pkg, record, names, _read_parameters(vehicle, client, names), vehicle.url)


def _send(client: MissionClient, vehicle: _Vehicle, items: Sequence[RawItem], mission_type: int, retries: int,
          progress: Callable[[int, int], None] | None, warnings: list[str]) -> int:
    """Upload ``items``, starting again after a failed transfer while the vehicle is there; attempts taken."""
    kind = _KINDS[mission_type]
    for attempt in range(1, retries + 2):
        try:
            if not client.upload(items, mission_type, progress):
                warnings.append(f"{kind}: every item was sent but the vehicle's final ACK was not received; "
                                "the read-back decides")
            return attempt
        except TransferFailedError as exc:
            if attempt > retries or not vehicle.alive():
                raise
            client.stats.restarts += 1
            warnings.append(f"{kind} upload attempt {attempt} did not finish ({exc.why}); started again")
    raise AssertionError("unreachable")


#: Read-backs of a plan before its difference counts (a download that broke off, or a plan that changed
#: while it was read, is read again after a pause)
READ_BACK_TRIES = 2


def _read_back(client: MissionClient, sent: Sequence[RawItem], mission_type: int, storage: str
               ) -> tuple[RawItem, ...]:
    """The vehicle's plan of ``mission_type``, read again (after a pause) while it differs from ``sent``."""
    kind = _KINDS[mission_type]
    for attempt in range(1, READ_BACK_TRIES + 1):
        try:
            got = client.download(mission_type)
            if attempt == READ_BACK_TRIES or compare_readback(sent, got, storage, kind=kind).ok:
                return got
        except TransferFailedError:
            if attempt == READ_BACK_TRIES:
                raise
        time.sleep(0.5 * attempt)
    raise AssertionError("unreachable")


def _fence_again(client: MissionClient, vehicle: _Vehicle, fence: Sequence[RawItem], storage: str,
                 got: dict[int, tuple[RawItem, ...]], first: ReadbackComparison, warnings: list[str]
                 ) -> ReadbackComparison:
    """ArduPlane (4.7 SITL) sometimes stores no fence at all after ACKing one that is shorter than the fence it held
    (3 → 2 and 4 → 1 circles, repeatably); sent once more, it is stored. The comparison of the second read-back."""
    warnings.append(f"the vehicle accepted the fence but then held {first.n_received} of its {len(fence)} items "
                    "(ArduPlane loses a fence that is shorter than the one it replaced); sent it again")
    _send(client, vehicle, fence, MISSION_TYPE_FENCE, 1, None, warnings)
    got[MISSION_TYPE_FENCE] = _read_back(client, fence, MISSION_TYPE_FENCE, storage)
    return compare_readback(fence, got[MISSION_TYPE_FENCE], storage, kind="fence")


def _restore(client: MissionClient, vehicle: _Vehicle, storage: str, mission_type: int,
             items: Sequence[RawItem]) -> bool:
    """Make the vehicle hold ``items`` as its plan of ``mission_type``: False when it already did, True when sent.

    A plan that reads back differently after it was sent is sent once more (ArduPlane's fence that is shorter
    than the one it replaced: :func:`_fence_again`); raises :class:`TransferFailedError` when it still differs.
    """
    kind = _KINDS[mission_type]
    if compare_readback(items, client.download(mission_type), storage, kind=kind).ok:
        return False
    for _ in range(2):
        _send(client, vehicle, items, mission_type, 1, None, [])
        if compare_readback(items, _read_back(client, items, mission_type, storage), storage, kind=kind).ok:
            return True
    raise TransferFailedError(f"the restored {_NAMES[mission_type]} read back differently", done=0, total=len(items))


def _recover(client: MissionClient, vehicle: _Vehicle, storage: str, previous: dict[int, tuple[RawItem, ...]],
             *, failed: int = MISSION_TYPE_MISSION, sent: Sequence[int] = ()) -> str:
    """After the upload of the plan ``failed`` did not finish (``sent``: the plans uploaded before it): make the
    vehicle hold its ``previous`` plans again; the vehicle state it ends in, plan by plan."""
    texts = {t: _plan_text(t, len(items)) for t, items in previous.items()}
    if not vehicle.alive():
        if failed == MISSION_TYPE_MISSION:
            return ("undefined: the link to the vehicle was lost during the upload; it may hold part of the new "
                    "mission (ArduPilot replaces items as they arrive) — read it back or upload again before flight")
        done = _join([_NAMES[t] for t in sent])
        return (f"undefined: the link to the vehicle was lost during the {_NAMES[failed]} upload; it holds the new "
                f"{done} (accepted, not read back) and may hold part of the new {_NAMES[failed]} (ArduPilot "
                "replaces items as they arrive) — read them back or upload again before flight")
    restored: list[str] = []
    unchanged: list[str] = []
    for mission_type, items in previous.items():
        try:
            (restored if _restore(client, vehicle, storage, mission_type, items) else unchanged).append(
                texts[mission_type])
        except (TransferFailedError, TransferRejectedError) as exc:
            done = "".join(f"; its previous {_join(parts)} {verb}" for parts, verb in
                           ((restored, "restored"), (unchanged, "unchanged")) if parts)
            return (f"undefined: restoring the vehicle's previous {_NAMES[mission_type]} failed too ({exc}){done}; "
                    f"it may hold part of the new {_NAMES[mission_type]} — upload again before flight")
    them = "it" if len(previous) == 1 else "them"
    if not restored:
        return f"unchanged: the vehicle still holds its previous {_join(unchanged)}, checked by reading {them} back"
    rest = f"; unchanged: its {_join(unchanged)}" if unchanged else ""
    return (f"restored: the vehicle holds its previous {_join(restored)} again, uploaded by gcsplan after the failure "
            f"{'' if failed == MISSION_TYPE_MISSION else f'of the {_NAMES[failed]} upload '}and checked by reading "
            f"{'it' if len(restored) == 1 else 'them'} back{rest}")


def _failure(exc: TransferFailedError | TransferRejectedError, what: str, url: str, state: str, autopilot: str,
             n_previous: int) -> UploadError:
    if isinstance(exc, TransferRejectedError):
        at = f" at item {exc.seq}" if exc.seq is not None else ""
        hint = ""
        if (exc.result == "NO_SPACE" and autopilot == Autopilot.ARDUPILOT and n_previous == 0
                and what == "mission upload"):
            hint = (" (it holds no items, not even home: ArduPlane answers NO_SPACE until its mission storage is "
                    "ready, a few seconds after boot; try again)")
        return VehicleRejectedError(f"the vehicle on {url} rejected the {what}{at}: MAV_MISSION_{exc.result} "
                                    f"({autopilot}){hint}", state, result=exc.result)
    return LinkLostError(f"{what} on {url} failed after {exc.done} of {exc.total} items: {exc.why}", state)


def upload_package_adaptive(
    pkg: MissionPackage,
    url: str,
    *,
    key: SigningKey | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
    progress: Callable[[int, int], None] | None = None,
    vehicle: VehicleRecord | None = None,
) -> UploadReport:
    """Upload a mission (and its fence and rally points) over a slow or lossy link, read them back and verify them.

    The arguments are :func:`~gcsplan.upload.session.upload_package`'s; ``message_timeout_s`` is the
    retransmission time-out until the first round trip is measured, ``retries`` how often a transfer that
    did not finish is started again. With ``key`` every message is signed and only signed ones are taken.

    Raises the errors of :func:`~gcsplan.upload.session.upload_package`; after a transfer that did not
    finish, ``vehicle_state`` says, plan by plan, whether the vehicle still (or again) holds its previous mission,
    fence and rally points. The rally points (``pkg.rally``, mission_type RALLY) go up after the fence with the
    same retransmissions and restarts, are read back and compared (``UploadReport.rally_readback``); a package
    without them leaves the vehicle's rally points alone.
    """
    _check_package(pkg)
    link = _open(url, key, timeout_s)
    try:
        profile, storage, note = _choose_profile(pkg, link.autopilot, url)
        client = link.client(message_timeout_s)
        warnings = list(pkg.warnings) + _vehicle_notes(link, client, pkg, vehicle)
        fence_items = pkg.fence if fence else ()
        plans = {MISSION_TYPE_MISSION: tuple(pkg.items)}
        if fence_items:
            plans[MISSION_TYPE_FENCE] = tuple(fence_items)
        if pkg.rally:  # issue 19: after the fence, as mavsdk's transfer sends them; none: the vehicle's are left
            plans[MISSION_TYPE_RALLY] = tuple(pkg.rally)
        previous: dict[int, tuple[RawItem, ...]] = {}
        for mission_type in plans:
            try:
                previous[mission_type] = client.download(mission_type)
            except (TransferFailedError, TransferRejectedError) as exc:
                raise UploadError(f"{url}: could not read the vehicle's {_NAMES[mission_type]} before uploading "
                                  f"({exc}); nothing was sent{link.signing_hint()}", STATE_UNCHANGED) from exc

        t0 = time.monotonic()
        attempts = 0
        sent: list[int] = []
        for mission_type, items in plans.items():
            what = f"{_NAMES[mission_type]} upload"
            try:
                n = _send(client, link, items, mission_type, retries, progress if not attempts else None, warnings)
            except (TransferFailedError, TransferRejectedError) as exc:
                state = _recover(client, link, storage, previous, failed=mission_type, sent=sent)
                err = _failure(exc, what, url, state, link.autopilot, len(previous[MISSION_TYPE_MISSION]))
                err.args = (str(err) + link.signing_hint(),)
                raise err from exc
            sent.append(mission_type)
            attempts = attempts or n
        upload_time_s = time.monotonic() - t0

        t1 = time.monotonic()
        try:
            got = {mtype: _read_back(client, items, mtype, storage) for mtype, items in plans.items()}
            mission_cmp = compare_readback(pkg.items, got[MISSION_TYPE_MISSION], storage, kind="mission")
            fence_cmp = (compare_readback(fence_items, got[MISSION_TYPE_FENCE], storage, kind="fence")
                         if fence_items else None)
            if fence_cmp is not None and not fence_cmp.ok and link.autopilot == Autopilot.ARDUPILOT:
                fence_cmp = _fence_again(client, link, fence_items, storage, got, fence_cmp, warnings)
            rally_cmp = (compare_readback(pkg.rally, got[MISSION_TYPE_RALLY], storage, kind="rally")
                         if pkg.rally else None)
        except (TransferFailedError, TransferRejectedError) as exc:
            raise LinkLostError(f"read-back on {url} failed: {exc}", STATE_UPLOADED_UNVERIFIED) from exc
        readback_time_s = time.monotonic() - t1
        try:
            _verify((mission_cmp, fence_cmp, rally_cmp), url)
        except UploadError as exc:
            exc.vehicle_state = mismatch_state(mission_cmp, fence_cmp, rally_cmp)
            raise
        identity = _identity(got[MISSION_TYPE_MISSION], got.get(MISSION_TYPE_FENCE), storage)
        signed = "signed, " if key is not None else ""
        return UploadReport(
            url=url, vehicle_autopilot=link.autopilot, vehicle_type=link.vehicle_type, system_id=link.system_id,
            profile=profile, note=note, n_mission_items=len(pkg.items), n_fence_items=len(fence_items),
            fence_note=_fence_note(pkg, fence), mission_attempts=attempts, message_timeout_s=client.round_trip.rto_s,
            upload_time_s=upload_time_s, readback_time_s=readback_time_s, mission_readback=mission_cmp,
            fence_readback=fence_cmp, rally_readback=rally_cmp, warnings=tuple(warnings), identity=identity,
            link_note=(f"adaptive transfer ({signed}gcsplan's mission protocol client): "
                       f"{client.round_trip.describe()}; {client.stats.describe()}"),
        )
    finally:
        link.close()


def check_package_adaptive(
    pkg: MissionPackage,
    url: str,
    *,
    key: SigningKey | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
) -> CheckReport:
    """:func:`~gcsplan.upload.check.check_package` with the adaptive client (and, with ``key``, signed).

    Only downloads: nothing that changes the vehicle is sent. ``retries`` is unused (a download is
    retransmitted item by item).
    """
    from gcsplan.upload.check import STATE_READ_ONLY, CheckReport

    del retries
    try:
        link = _open(url, key, timeout_s)
    except UploadError as exc:
        exc.vehicle_state = STATE_READ_ONLY
        raise
    try:
        profile, storage, note = _choose_profile(pkg, link.autopilot, url)
        client = link.client(message_timeout_s)
        t0 = time.monotonic()
        try:
            mission = client.download(MISSION_TYPE_MISSION)
            fence_items = client.download(MISSION_TYPE_FENCE) if fence else None
        except (TransferFailedError, TransferRejectedError) as exc:
            raise LinkLostError(f"read-back on {url} failed: {exc}", STATE_READ_ONLY) from exc
        readback_time_s = time.monotonic() - t0
        identity = _identity(mission, fence_items, storage)
        return CheckReport(
            url=url, vehicle_autopilot=link.autopilot, vehicle_type=link.vehicle_type, system_id=link.system_id,
            profile=profile, note=note, mission=compare_readback(pkg.items, mission, storage, kind="mission"),
            fence=None if fence_items is None else compare_readback(pkg.fence, fence_items, storage, kind="fence"),
            identity=identity, readback_time_s=readback_time_s,
        )
    except UploadError as exc:
        exc.vehicle_state = STATE_READ_ONLY
        raise
    finally:
        link.close()
