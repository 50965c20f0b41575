"""The MAVLink mission protocol for real links: gcsplan's own client on pymavlink (issue 20, part 2).

mavsdk's transfer gives up where a radio link is slow: it answers every MISSION_REQUEST it receives,
so when the vehicle re-requests an item on its own timer (ArduPilot: every second) before the item
arrived, the item goes out twice, the vehicle answers the duplicate with a non-fatal
``MISSION_ACK(INVALID_SEQUENCE)`` and mavsdk takes that ACK as the end of the transfer. This client:

- times its retransmissions from the measured round trip (:class:`RoundTrip`, the retransmission
  timer of RFC 6298 with Karn's rule: only items sent once are sampled), starting from MAVLink's
  recommended 1.5 s and doubling on every time-out;
- answers a repeated request for the item it sent less than one round trip ago with nothing (the
  item is on its way), a request for an item the vehicle already moved past with nothing, and a
  request further on by sending that item (requests may come out of order);
- treats ``MISSION_ACK(INVALID_SEQUENCE)`` during a transfer as the vehicle's notice of a duplicate,
  not as a failure (ArduPilot keeps the transfer open; ``MissionItemProtocol::handle_mission_item``);
- downloads with several requests in flight where the vehicle answers each on its own (ArduPilot),
  one at a time elsewhere (PX4 and MAVSDK-based vehicles serve requests in order).

It works on any pymavlink connection (signed or not); :mod:`gcsplan.upload.adaptive` is the upload
built on it. A transfer that cannot finish raises :class:`TransferFailedError` saying how far it got.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from gcsplan.mavlink.items import RawItem
from gcsplan.upload.transfer import raw_item_of

__all__ = [
    "MISSION_RESULT_NAMES",
    "MissionClient",
    "RoundTrip",
    "TransferFailedError",
    "TransferRejectedError",
    "TransferStats",
]

#: MAV_MISSION_RESULT names (MAVLink common.xml)
MISSION_RESULT_NAMES = {
    0: "ACCEPTED", 1: "ERROR", 2: "UNSUPPORTED_FRAME", 3: "UNSUPPORTED", 4: "NO_SPACE", 5: "INVALID",
    6: "INVALID_PARAM1", 7: "INVALID_PARAM2", 8: "INVALID_PARAM3", 9: "INVALID_PARAM4",
    10: "INVALID_PARAM5_X", 11: "INVALID_PARAM6_Y", 12: "INVALID_PARAM7", 13: "INVALID_SEQUENCE",
    14: "DENIED", 15: "OPERATION_CANCELLED",
}
_ACCEPTED, _INVALID_SEQUENCE, _DENIED, _CANCELLED = 0, 13, 14, 15

#: MAVLink's recommended protocol time-out before anything was measured (microservices, mission protocol)
INITIAL_RTO_S = 1.5
#: No retransmission sooner than this, however short the round trip (a loopback link's ~1 ms would
#: resend items the vehicle is still writing to storage)
MIN_RTO_S = 0.25
#: Nor later than this (a satellite link's 2-3 s round trip, doubled)
MAX_RTO_S = 8.0
#: Consecutive time-outs of one step before the transfer is given up
MAX_TIMEOUTS = 6


@dataclass(slots=True)
class RoundTrip:
    """The retransmission timer of RFC 6298 fed with the mission protocol's own round trips."""

    initial_rto_s: float = INITIAL_RTO_S
    srtt_s: float | None = None
    rttvar_s: float = 0.0
    samples: int = 0
    backoff: float = 1.0
    smallest_s: float = field(default=float("inf"))
    largest_s: float = 0.0

    def sample(self, rtt_s: float) -> None:
        """One measured round trip (a request answered by what it asked for, sent once)."""
        if self.srtt_s is None:
            self.srtt_s, self.rttvar_s = rtt_s, rtt_s / 2.0
        else:
            self.rttvar_s = 0.75 * self.rttvar_s + 0.25 * abs(self.srtt_s - rtt_s)
            self.srtt_s = 0.875 * self.srtt_s + 0.125 * rtt_s
        self.samples += 1
        self.backoff = 1.0
        self.smallest_s, self.largest_s = min(self.smallest_s, rtt_s), max(self.largest_s, rtt_s)

    def timed_out(self) -> None:
        """A retransmission time-out: wait twice as long next time (until a new sample)."""
        self.backoff = min(self.backoff * 2.0, 4.0)

    @property
    def rto_s(self) -> float:
        """Seconds to wait for an answer before sending again."""
        base = self.initial_rto_s if self.srtt_s is None else self.srtt_s + max(4.0 * self.rttvar_s, 0.1)
        return min(MAX_RTO_S, max(MIN_RTO_S, base * self.backoff))

    @property
    def duplicate_guard_s(self) -> float:
        """A repeated request this soon after the item was sent crossed it on the link: not answered."""
        if self.srtt_s is None:
            return 0.0
        return min(MAX_RTO_S, 0.9 * self.srtt_s)

    def describe(self) -> str:
        """``round trip 1.52 s (1.48-1.61 s over 40 samples), retransmission time-out 1.9 s``."""
        if self.srtt_s is None:
            return f"round trip not measured; retransmission time-out {self.rto_s:.2g} s"
        return (f"round trip {self.srtt_s:.2f} s ({self.smallest_s:.2f}-{self.largest_s:.2f} s over "
                f"{self.samples} samples), retransmission time-out {self.rto_s:.2g} s")


@dataclass(slots=True)
class TransferStats:
    """Counts of one client's transfers (for the report and the benchmark)."""

    items_sent: int = 0
    items_resent: int = 0
    requests_ignored: int = 0  # duplicates and requests for items the vehicle already had
    invalid_sequence_acks: int = 0
    timeouts: int = 0
    restarts: int = 0

    def describe(self) -> str:
        """``41 items sent, 3 resent; 5 duplicate requests not answered; 2 INVALID_SEQUENCE notices``."""
        return (f"{self.items_sent} item messages sent, {self.items_resent} of them again; "
                f"{self.requests_ignored} duplicate requests not answered; {self.invalid_sequence_acks} "
                f"INVALID_SEQUENCE notices; {self.timeouts} time-outs; {self.restarts} restarts")


class TransferFailedError(Exception):
    """A transfer that did not finish: ``done`` items of ``total`` got through; ``why`` says what happened."""

    def __init__(self, why: str, *, done: int, total: int, vehicle_cancelled: bool = False) -> None:
        super().__init__(why)
        self.why, self.done, self.total, self.vehicle_cancelled = why, done, total, vehicle_cancelled


class TransferRejectedError(Exception):
    """The vehicle ended a transfer with a MISSION_ACK other than ACCEPTED (``result`` is its name)."""

    def __init__(self, result: str, *, seq: int | None) -> None:
        super().__init__(result)
        self.result, self.seq = result, seq


def _type_of(msg: Any) -> int:
    return int(getattr(msg, "mission_type", 0) or 0)


class MissionClient:
    """The ground-station side of the mission protocol with one vehicle on a pymavlink connection.

    ``conn`` is a ``mavutil`` connection whose ``target_system``/``target_component`` are the vehicle's;
    ``pipelined_download``: the vehicle answers MISSION_REQUEST_INT for any item at any time
    (ArduPilot), so a download keeps several requests in flight.
    """

    def __init__(self, conn: Any, *, pipelined_download: bool = False, round_trip: RoundTrip | None = None,
                 heartbeat: Callable[[], None] | None = None, alive: Callable[[], bool] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._conn = conn
        self._pipelined = pipelined_download
        self.round_trip = round_trip or RoundTrip()
        self.stats = TransferStats()
        self._clock = clock
        self._heartbeat = heartbeat
        self._alive = alive
        self._last_beat = -1e9

    # ---- plumbing -------------------------------------------------------------------------------------
    def _mine(self, msg: Any, mission_type: int) -> bool:
        if msg.get_srcSystem() != self._conn.target_system or _type_of(msg) != mission_type:
            return False
        target = getattr(msg, "target_system", None)
        return target in (None, 0, self._conn.mav.srcSystem)

    def _receive(self, kinds: list[str], mission_type: int, until: float) -> Any:
        """The next message of ``kinds`` about ``mission_type`` from the vehicle before ``until``, or None."""
        while True:
            now = self._clock()
            if self._heartbeat is not None and now - self._last_beat >= 1.0:
                self._heartbeat()  # a ground station the vehicle hears from (MAVLink: once a second)
                self._last_beat = now
            left = until - now
            if left <= 0:
                return None
            msg = self._conn.recv_match(type=kinds, blocking=True, timeout=min(left, 0.5))
            if msg is not None and self._mine(msg, mission_type):
                return msg

    def _send_item(self, item: RawItem, mission_type: int) -> None:
        t = self._conn
        t.mav.mission_item_int_send(t.target_system, t.target_component, item.seq, item.frame, item.command,
                                    item.current, item.autocontinue, item.param1, item.param2, item.param3,
                                    item.param4, item.x, item.y, item.z, mission_type)
        self.stats.items_sent += 1

    def _count(self, n: int, mission_type: int) -> None:
        t = self._conn
        t.mav.mission_count_send(t.target_system, t.target_component, n, mission_type)

    def _timeout(self, what: str, done: int, total: int, timeouts: int) -> int:
        """Count a time-out; raise TransferFailedError after :data:`MAX_TIMEOUTS` in a row."""
        self.stats.timeouts += 1
        self.round_trip.timed_out()
        if self._alive is not None and not self._alive():
            raise TransferFailedError(f"{what}: the link was lost (no heartbeat from the vehicle)", done=done,
                                      total=total)
        if timeouts + 1 >= MAX_TIMEOUTS:
            raise TransferFailedError(f"{what}: no answer to {MAX_TIMEOUTS} retransmissions in a row "
                                 f"({self.round_trip.describe()})", done=done, total=total)
        return timeouts + 1

    # ---- upload ---------------------------------------------------------------------------------------
    def upload(self, items: Sequence[RawItem], mission_type: int,
               progress: Callable[[int, int], None] | None = None) -> bool:
        """Send ``items`` as the vehicle's plan of ``mission_type``.

        Returns True when the vehicle accepted it with MISSION_ACK(ACCEPTED), False when every item
        went out but the final ACK never came (lost on the link: only a read-back can tell).

        Raises
        ------
        TransferRejectedError
            The vehicle refused the plan (an ACK other than ACCEPTED or INVALID_SEQUENCE).
        TransferFailedError
            The vehicle stopped answering, or cancelled the transfer on its own time-out.
        """
        n = len(items)
        what = f"upload of {n} items (mission_type {mission_type})"
        first_sent: dict[int, float] = {}  # seq (-1: the COUNT) -> when first sent
        sends: dict[int, int] = {}
        last_sent_at: dict[int, float] = {}
        wanted = -1  # the seq the vehicle asks for now (-1: not asked yet)
        timeouts = 0

        def send(seq: int) -> None:
            now = self._clock()
            if seq < 0:
                self._count(n, mission_type)
            else:
                self._send_item(items[seq], mission_type)
                if seq in sends:
                    self.stats.items_resent += 1
            first_sent.setdefault(seq, now)
            sends[seq] = sends.get(seq, 0) + 1
            last_sent_at[seq] = now

        def answered(seq: int) -> None:
            """The vehicle has item ``seq`` (or the COUNT, seq -1): a round trip, if it went once."""
            if sends.get(seq) == 1:
                self.round_trip.sample(self._clock() - first_sent[seq])

        send(-1)
        while True:
            waiting_on = wanted if wanted >= 0 else -1
            until = last_sent_at[waiting_on] + self.round_trip.rto_s
            msg = self._receive(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], mission_type, until)
            if msg is None:
                done = max(wanted, 0)
                if wanted == n - 1 and sends.get(n - 1, 0) >= 3:
                    return False  # the last item went out three times: the ACK is what got lost
                timeouts = self._timeout(what, done, n, timeouts)
                send(waiting_on)
                continue
            if msg.get_type() == "MISSION_ACK":
                result = int(msg.type)
                if result == _ACCEPTED and (n == 0 or n - 1 in sends):
                    answered(n - 1 if n else -1)
                    if progress is not None:
                        progress(n, n)
                    return True
                if result in (_ACCEPTED, _INVALID_SEQUENCE):
                    self.stats.invalid_sequence_acks += result == _INVALID_SEQUENCE
                    continue  # a duplicate reached the vehicle, or an ACK of an earlier transfer
                if n and sends.get(n - 1, 0) > 1:
                    return False  # a repeated last item met a finished transfer (ArduPilot: ERROR); read back
                if result == _CANCELLED:
                    raise TransferFailedError(f"{what}: the vehicle cancelled the transfer on its own time-out after "
                                         f"{max(wanted, 0)} items", done=max(wanted, 0), total=n,
                                         vehicle_cancelled=True)
                raise TransferRejectedError(MISSION_RESULT_NAMES.get(result, str(result)), seq=wanted if wanted >= 0
                                       else None)
            seq = int(msg.seq)
            if not 0 <= seq < n or seq < wanted:
                self.stats.requests_ignored += 1
                continue
            timeouts = 0
            if seq > wanted:
                answered(seq - 1)
                wanted = seq
                if progress is not None:
                    progress(seq, n)
                send(seq)
            elif self._clock() - last_sent_at[seq] >= self.round_trip.duplicate_guard_s:
                send(seq)  # asked again after a round trip: the item (or its request) was lost
            else:
                self.stats.requests_ignored += 1

    # ---- clear ----------------------------------------------------------------------------------------
    def clear(self, mission_type: int) -> None:
        """Delete the vehicle's plan of ``mission_type`` (MISSION_CLEAR_ALL, retransmitted until ACKed).

        Raises :class:`TransferRejectedError` (the vehicle refused) or :class:`TransferFailedError` (no answer).
        """
        t = self._conn
        timeouts = 0
        while True:
            sent_at = self._clock()
            t.mav.mission_clear_all_send(t.target_system, t.target_component, mission_type)
            msg = self._receive(["MISSION_ACK"], mission_type, sent_at + self.round_trip.rto_s)
            if msg is None:
                timeouts = self._timeout(f"clear (mission_type {mission_type})", 0, 0, timeouts)
                continue
            if int(msg.type) != _ACCEPTED:
                raise TransferRejectedError(MISSION_RESULT_NAMES.get(int(msg.type), str(msg.type)), seq=None)
            return

    # ---- download -------------------------------------------------------------------------------------
    def download(self, mission_type: int) -> tuple[RawItem, ...]:
        """What the vehicle holds as its plan of ``mission_type``.

        Raises
        ------
        TransferRejectedError
            The vehicle refused the download (e.g. DENIED while another upload is open on it).
        TransferFailedError
            The vehicle stopped answering.
        """
        t = self._conn
        what = f"download (mission_type {mission_type})"
        timeouts = 0
        count: int | None = None
        while count is None:
            sent_at = self._clock()
            t.mav.mission_request_list_send(t.target_system, t.target_component, mission_type)
            msg = self._receive(["MISSION_COUNT", "MISSION_ACK"], mission_type, sent_at + self.round_trip.rto_s)
            if msg is None:
                timeouts = self._timeout(what, 0, 0, timeouts)
            elif msg.get_type() == "MISSION_ACK":
                result = int(msg.type)
                if result == _DENIED:  # another transfer is open on the vehicle: wait for it to end
                    timeouts = self._timeout(what + " (the vehicle is busy with another transfer)", 0, 0, timeouts)
                    time.sleep(self.round_trip.rto_s)
                elif result != _ACCEPTED:
                    raise TransferRejectedError(MISSION_RESULT_NAMES.get(result, str(result)), seq=None)
            else:
                if timeouts == 0:
                    self.round_trip.sample(self._clock() - sent_at)
                count = int(msg.count)
        got = self._download_items(count, mission_type, what)
        t.mav.mission_ack_send(t.target_system, t.target_component, _ACCEPTED, mission_type)
        return got

    def _window(self) -> int:
        """Requests in flight: enough to fill the round trip on ArduPilot, one elsewhere."""
        return 6 if self._pipelined else 1

    def _download_items(self, count: int, mission_type: int, what: str) -> tuple[RawItem, ...]:
        t = self._conn
        got: dict[int, RawItem] = {}
        asked: dict[int, tuple[float, int]] = {}  # seq -> (last sent, times sent)
        timeouts = 0
        next_seq = 0

        def ask(seq: int) -> None:
            t.mav.mission_request_int_send(t.target_system, t.target_component, seq, mission_type)
            asked[seq] = (self._clock(), asked.get(seq, (0.0, 0))[1] + 1)

        while len(got) < count:
            while next_seq < count and len(asked) < self._window():
                ask(next_seq)
                next_seq += 1
            oldest = min(asked, key=lambda s: asked[s][0])
            msg = self._receive(["MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"], mission_type,
                                asked[oldest][0] + self.round_trip.rto_s)
            if msg is None:
                timeouts = self._timeout(what, len(got), count, timeouts)
                ask(oldest)
                continue
            if msg.get_type() == "MISSION_ACK":
                result = int(msg.type)
                if result == _INVALID_SEQUENCE:  # ArduPilot: an item past what it holds now
                    raise TransferFailedError(f"{what}: the vehicle no longer holds the {count} items it announced",
                                         done=len(got), total=count)
                if result != _ACCEPTED:
                    raise TransferRejectedError(MISSION_RESULT_NAMES.get(result, str(result)), seq=oldest)
                continue
            seq = int(msg.seq)
            if seq not in asked:
                continue  # a late duplicate of an item already here
            sent_at, times = asked.pop(seq)
            if times == 1:
                self.round_trip.sample(self._clock() - sent_at)
            timeouts = 0
            item = raw_item_of(msg)
            if msg.get_type() == "MISSION_ITEM":  # float degrees: the vehicle does not speak MISSION_ITEM_INT
                item = replace(item, x=round(float(msg.x) * 1e7), y=round(float(msg.y) * 1e7))
            got[seq] = item
        return tuple(got[s] for s in range(count))
