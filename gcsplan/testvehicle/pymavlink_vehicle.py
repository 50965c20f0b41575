"""The ArduPilot / PX4 behaving simulated vehicle, on pymavlink's MAVLink 2 message layer.

mavsdk's MissionRawServer can neither announce another autopilot nor refuse an upload, so these
two are a vehicle of their own (heartbeat, upload, download, clear, AUTOPILOT_VERSION). It models
what a ground station sees of the real firmware (observed on ArduPlane SITL, tests/fixtures/sitl_storage/):

- heartbeat at 1 Hz with ``MAV_TYPE_FIXED_WING`` and ``MAV_AUTOPILOT_ARDUPILOTMEGA`` or
  ``MAV_AUTOPILOT_PX4``;
- item limits: ArduPilot 655 items including home, PX4 500 (the px4 profile's NuttX boards; PX4 SITL
  holds 10000); a larger MISSION_COUNT is refused at once with ``MAV_MISSION_NO_SPACE``
  (ArduPilot also sends the STATUSTEXT "Only 655 items are
  supported");
- ArduPilot: item 0 is replaced by the vehicle's home; it asks for items with MISSION_REQUEST
  (#40); an upload is not atomic (MISSION_COUNT truncates the stored mission and items are written
  as they arrive);
- the parameter protocol (PARAM_REQUEST_READ by name or index, PARAM_REQUEST_LIST, PARAM_SET answered with
  PARAM_VALUE) for the parameters an upload compares (:mod:`gcsplan.testvehicle.params`; a name it does not
  have is not answered, like both firmwares); ``parameters=None`` answers nothing (a vehicle without one);
- PX4 (observed on PX4 SITL, tests/fixtures/px4_storage/): asks with MISSION_REQUEST_INT, stores a
  mission only when the upload completes, refuses terrain and local frames with
  ``MAV_MISSION_UNSUPPORTED_FRAME``, and with ``MAV_MISSION_UNSUPPORTED`` a command PX4 does not parse in
  the item's frame (NAV_LOITER_TURNS; DO_CHANGE_SPEED in a global frame; NAV_WAYPOINT in
  MAV_FRAME_MISSION); NaN parameters are accepted; fence and rally items are stored as PX4 keeps them and
  limited to 64 and 32 (a larger MISSION_COUNT: ``MAV_MISSION_NO_SPACE``, no STATUSTEXT).

What each stores of an accepted item (whole metres, centimetre altitudes, frames without ``_INT``,
...) is :func:`gcsplan.upload.storage.stored_item`, the model the read-back tolerances use too;
the rest of the behaviour is :mod:`gcsplan.testvehicle.model`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.mavlink.frames import frame_without_int
from gcsplan.mavlink.items import RawItem
from gcsplan.settings import Autopilot
from gcsplan.testvehicle.model import (
    MISSION_TYPE_NAMES,
    VehicleModel,
    check_item,
    log_item,
    vehicle_model,
)
from gcsplan.testvehicle.params import SimParameter, decode_param_value, encode_param_value
from gcsplan.testvehicle.transports import MavlinkWriter, Transport
from gcsplan.units import deg_e7_to_deg, deg_to_deg_e7
from gcsplan.upload.storage import stored_item
from gcsplan.upload.transfer import raw_item_of

__all__ = ["PymavlinkVehicle", "run_pymavlink_vehicle"]

_LOG = logging.getLogger("gcsplan.testvehicle")

_SYSTEM_ID = 1
_COMPONENT_ID = mavlink2.MAV_COMP_ID_AUTOPILOT1

_MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
_FENCE = mavlink2.MAV_MISSION_TYPE_FENCE
_RALLY = mavlink2.MAV_MISSION_TYPE_RALLY
_TYPE_NAMES = MISSION_TYPE_NAMES


@dataclass(slots=True)
class _Upload:
    gcs: tuple[int, int]
    mission_type: int
    count: int
    next_seq: int = 0
    received: list[RawItem] = field(default_factory=list)
    last_progress: float = 0.0
    last_request: float = 0.0


class PymavlinkVehicle:
    """The vehicle side of the MAVLink mission protocol for one :class:`VehicleModel`."""

    def __init__(
        self,
        transport: Transport,
        model: VehicleModel,
        *,
        home_lat_deg: float,
        home_lon_deg: float,
        home_alt_m: float,
        fault_readback_seq: int | None,
        parameters: Sequence[SimParameter] | None = (),
    ) -> None:
        self._transport = transport
        self._model = model
        self._mav = mavlink2.MAVLink(MavlinkWriter(transport), srcSystem=_SYSTEM_ID, srcComponent=_COMPONENT_ID)
        self._mav.robust_parsing = True
        self._home = RawItem(
            seq=0,
            frame=mavlink2.MAV_FRAME_GLOBAL,
            command=mavlink2.MAV_CMD_NAV_WAYPOINT,
            current=0,
            autocontinue=1,
            param1=0.0,
            param2=0.0,
            param3=0.0,
            param4=0.0,
            x=deg_to_deg_e7(home_lat_deg),
            y=deg_to_deg_e7(home_lon_deg),
            z=home_alt_m,
            mission_type=_MISSION,
        )
        self._store: dict[int, list[RawItem]] = {
            _MISSION: [self._home] if model.home_in_item0 else [],
            _FENCE: [],
            _RALLY: [],
        }
        self._upload: _Upload | None = None
        self._fault_readback_seq = fault_readback_seq
        self._gcs_seen: set[tuple[int, int]] = set()
        self._boot = time.monotonic()
        self._param_protocol = parameters is not None
        self._params: dict[str, SimParameter] = {p.name: p for p in parameters or ()}
        self._param_names = [p.name for p in parameters or ()]

    # -- sending ----------------------------------------------------------------------

    def _send(self, msg: Any) -> None:
        self._mav.send(msg)

    def _heartbeat(self) -> None:
        self._send(
            self._mav.heartbeat_encode(
                mavlink2.MAV_TYPE_FIXED_WING,
                self._model.mav_autopilot,
                mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                0,
                mavlink2.MAV_STATE_STANDBY,
            )
        )

    def _ack(self, gcs: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(self._mav.mission_ack_encode(gcs[0], gcs[1], result, mission_type))

    def _statustext(self, text: str, severity: int = mavlink2.MAV_SEVERITY_WARNING) -> None:
        self._send(self._mav.statustext_encode(severity, text.encode()[:50]))

    def _request(self, upload: _Upload) -> None:
        gcs = upload.gcs
        if self._model.legacy_request:  # ArduPilot MissionItemProtocol: MISSION_REQUEST for every type
            msg = self._mav.mission_request_encode(gcs[0], gcs[1], upload.next_seq, upload.mission_type)
        else:
            msg = self._mav.mission_request_int_encode(gcs[0], gcs[1], upload.next_seq, upload.mission_type)
        self._send(msg)
        upload.last_request = time.monotonic()

    def _send_item(self, gcs: tuple[int, int], item: RawItem, *, as_int: bool) -> None:
        z = item.z
        if item.mission_type == _MISSION and item.seq == self._fault_readback_seq:
            z += 1.0  # test hook: this vehicle misreports one item on read-back
        frame = item.frame
        if not as_int and self._model.autopilot == Autopilot.PX4:
            frame = frame_without_int(frame)  # PX4 answers MISSION_REQUEST with the frames without _INT
        head = (gcs[0], gcs[1], item.seq, frame, item.command, item.current, item.autocontinue)
        params = (item.param1, item.param2, item.param3, item.param4)
        if as_int:
            msg = self._mav.mission_item_int_encode(*head, *params, item.x, item.y, z, item.mission_type)
        else:
            x_deg, y_deg = deg_e7_to_deg(item.x), deg_e7_to_deg(item.y)
            msg = self._mav.mission_item_encode(*head, *params, x_deg, y_deg, z, item.mission_type)
        self._send(msg)

    # -- receiving --------------------------------------------------------------------

    def _for_us(self, msg: Any) -> bool:
        return getattr(msg, "target_system", 0) in (0, _SYSTEM_ID) and getattr(msg, "target_component", 0) in (
            0,
            _COMPONENT_ID,
        )

    def handle(self, msg: Any) -> None:
        kind = msg.get_type()
        gcs = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            if gcs not in self._gcs_seen:
                self._gcs_seen.add(gcs)
                _LOG.info("ground station %d/%d seen", gcs[0], gcs[1])
            return
        if kind == "BAD_DATA" or not self._for_us(msg):
            return
        handler: Callable[[Any, tuple[int, int]], None] | None = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear,
            "COMMAND_LONG": self._on_command,
            "MISSION_ITEM": self._on_float_item,
            "PARAM_REQUEST_READ": self._on_param_read,
            "PARAM_REQUEST_LIST": self._on_param_list,
            "PARAM_SET": self._on_param_set,
        }.get(kind)
        if handler is not None:
            handler(msg, gcs)

    def _on_count(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        count = int(msg.count)
        name = _TYPE_NAMES.get(mtype)
        if name is None:
            self._ack(gcs, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)
            return
        current = self._upload
        if current is not None and current.gcs != gcs:
            _LOG.warning("refusing upload from %d/%d: an upload from %d/%d is in progress", *gcs, *current.gcs)
            self._ack(gcs, mavlink2.MAV_MISSION_DENIED, mtype)
            return
        limit = {_MISSION: self._model.mission_limit, _FENCE: self._model.fence_limit,
                 _RALLY: self._model.rally_limit}[mtype]
        if limit is not None and count > limit:
            _LOG.warning("refusing %s upload of %d items: only %d are supported (NO_SPACE)", name, count, limit)
            if self._model.autopilot == Autopilot.ARDUPILOT and mtype == _MISSION:
                self._statustext(f"Only {limit} items are supported")
            self._ack(gcs, mavlink2.MAV_MISSION_NO_SPACE, mtype)
            self._upload = None
            return
        if mtype == _MISSION and not self._model.atomic_upload:
            # ArduPilot truncates at once and writes each item as it arrives (not atomic).
            self._store[mtype] = self._store[mtype][:count]
        if count == 0:
            self._commit(_Upload(gcs=gcs, mission_type=mtype, count=0))
            self._ack(gcs, mavlink2.MAV_MISSION_ACCEPTED, mtype)
            return
        now = time.monotonic()
        if current is None or current.mission_type != mtype or current.count != count or current.next_seq:
            _LOG.info("%s upload of %d items started by %d/%d", name, count, *gcs)
        self._upload = _Upload(gcs=gcs, mission_type=mtype, count=count, last_progress=now)
        self._request(self._upload)

    def _on_float_item(self, msg: Any, gcs: tuple[int, int]) -> None:
        upload = self._upload
        if upload is not None and upload.gcs == gcs:
            # Only MISSION_ITEM_INT is supported here (the mission protocol says: use the INT variant).
            self._ack(gcs, mavlink2.MAV_MISSION_UNSUPPORTED, int(msg.mission_type))
            self._abort(upload, "float MISSION_ITEM received")

    def _on_item(self, msg: Any, gcs: tuple[int, int]) -> None:
        upload = self._upload
        if upload is None or upload.gcs != gcs or int(msg.mission_type) != upload.mission_type:
            return
        if int(msg.seq) != upload.next_seq:
            return  # duplicate or out of order: the request timer asks again
        item = raw_item_of(msg)  # its mission_type is the upload's (checked above)
        result = check_item(self._model, item)
        if result != mavlink2.MAV_MISSION_ACCEPTED:
            name = mavlink2.enums["MAV_MISSION_RESULT"][result].name
            _LOG.warning(
                "refusing %s item %d (frame %d, command %d): %s",
                _TYPE_NAMES[upload.mission_type],
                item.seq,
                item.frame,
                item.command,
                name,
            )
            self._ack(gcs, result, upload.mission_type)
            self._abort(upload, name)
            return
        item = self._stored_form(item)
        upload.received.append(item)
        if upload.mission_type == _MISSION and not self._model.atomic_upload:
            store = self._store[_MISSION]
            if item.seq < len(store):
                store[item.seq] = item
            else:
                store.append(item)
        _LOG.debug("%s item %d: %s", _TYPE_NAMES[upload.mission_type], item.seq, item)
        upload.next_seq += 1
        upload.last_progress = time.monotonic()
        if upload.next_seq == upload.count:
            self._commit(upload)
            self._ack(gcs, mavlink2.MAV_MISSION_ACCEPTED, upload.mission_type)
            self._upload = None
        else:
            self._request(upload)

    def _stored_form(self, item: RawItem) -> RawItem:
        if item.mission_type != _MISSION and self._model.autopilot != Autopilot.PX4:
            return item
        if self._model.home_in_item0 and item.seq == 0:
            return self._home  # ArduPilot: item 0 is always home
        return stored_item(self._model.autopilot, item)

    def _commit(self, upload: _Upload) -> None:
        mtype = upload.mission_type
        if mtype == _MISSION and self._model.home_in_item0 and upload.count == 0:
            self._store[mtype] = [self._home]
        elif mtype != _MISSION or self._model.atomic_upload:
            self._store[mtype] = list(upload.received)
        self._log_received(mtype)

    def _log_received(self, mtype: int) -> None:
        items = self._store[mtype]
        name = _TYPE_NAMES[mtype]
        _LOG.info("%s upload accepted: %d items", name, len(items))
        for item in items:
            if mtype == _FENCE and item.command == mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
                _LOG.info(
                    "  fence %d: exclusion circle r=%.1f m at %.7f, %.7f",
                    item.seq,
                    item.param1,
                    deg_e7_to_deg(item.x),
                    deg_e7_to_deg(item.y),
                )
            elif mtype == _FENCE and item.command in (
                mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            ):
                excl = item.command == mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                kind = "exclusion" if excl else "inclusion"
                _LOG.info(
                    "  fence %d: %s polygon vertex (of %d) at %.7f, %.7f",
                    item.seq,
                    kind,
                    round(item.param1),
                    deg_e7_to_deg(item.x),
                    deg_e7_to_deg(item.y),
                )
            elif mtype == _MISSION and self._model.home_in_item0 and item.seq == 0:
                _LOG.info(
                    "  item 0: home %.7f, %.7f, %.2f m AMSL", deg_e7_to_deg(item.x), deg_e7_to_deg(item.y), item.z
                )
            else:
                log_item(_LOG, name, item)

    def _abort(self, upload: _Upload, reason: str) -> None:
        name = _TYPE_NAMES[upload.mission_type]
        if upload.mission_type == _MISSION and not self._model.atomic_upload:
            store = self._store[_MISSION]
            _LOG.warning(
                "%s upload aborted after %d of %d items (%s); the stored mission now holds "
                "%d items, a mix of the new and the previous mission",
                name,
                upload.next_seq,
                upload.count,
                reason,
                len(store),
            )
        else:
            _LOG.warning(
                "%s upload aborted after %d of %d items (%s); the previous %s is kept",
                name,
                upload.next_seq,
                upload.count,
                reason,
                name,
            )
        self._upload = None

    def _on_request_list(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        if mtype not in self._store:
            self._ack(gcs, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)
            return
        count = len(self._store[mtype])
        _LOG.info("%s download by %d/%d: %d items", _TYPE_NAMES[mtype], *gcs, count)
        self._send(self._mav.mission_count_encode(gcs[0], gcs[1], count, mtype))

    def _on_request(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        items = self._store.get(mtype)
        if items is None or not 0 <= int(msg.seq) < len(items):
            self._ack(gcs, mavlink2.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        self._send_item(gcs, items[int(msg.seq)], as_int=msg.get_type() == "MISSION_REQUEST_INT")

    def _on_ack(self, msg: Any, gcs: tuple[int, int]) -> None:
        upload = self._upload
        if upload is not None and upload.gcs == gcs and int(msg.type) == mavlink2.MAV_MISSION_OPERATION_CANCELLED:
            self._abort(upload, "cancelled by the ground station")

    def _on_clear(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        types = list(self._store) if mtype == mavlink2.MAV_MISSION_TYPE_ALL else [mtype]
        for t in types:
            if t in self._store:
                self._store[t] = [self._home] if (t == _MISSION and self._model.home_in_item0) else []
                _LOG.info("%s cleared by %d/%d", _TYPE_NAMES[t], *gcs)
        self._ack(gcs, mavlink2.MAV_MISSION_ACCEPTED, mtype)

    def _send_param(self, name: str) -> None:
        param = self._params[name]
        self._send(self._mav.param_value_encode(
            name.encode(), encode_param_value(self._model.autopilot, param), param.param_type,
            len(self._param_names), self._param_names.index(name)))

    def _on_param_read(self, msg: Any, gcs: tuple[int, int]) -> None:
        if not self._param_protocol:
            return
        index = int(msg.param_index)
        if index >= 0:
            if index < len(self._param_names):
                self._send_param(self._param_names[index])
            return
        name = _param_id(msg.param_id)
        if name in self._params:
            _LOG.debug("parameter %s read by %d/%d", name, *gcs)
            self._send_param(name)

    def _on_param_list(self, msg: Any, gcs: tuple[int, int]) -> None:
        if not self._param_protocol:
            return
        _LOG.info("parameter list read by %d/%d: %d parameters", *gcs, len(self._param_names))
        for name in self._param_names:
            self._send_param(name)

    def _on_param_set(self, msg: Any, gcs: tuple[int, int]) -> None:
        name = _param_id(msg.param_id)
        param = self._params.get(name)
        if not self._param_protocol or param is None:
            return
        value = decode_param_value(self._model.autopilot, param, float(msg.param_value))
        self._params[name] = param.stored(value)
        _LOG.info("parameter %s set to %g by %d/%d", name, self._params[name].value, *gcs)
        self._send_param(name)

    def _on_command(self, msg: Any, gcs: tuple[int, int]) -> None:
        command = int(msg.command)
        wants_version = command == mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES or (
            command == mavlink2.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        )
        result = mavlink2.MAV_RESULT_ACCEPTED if wants_version else mavlink2.MAV_RESULT_UNSUPPORTED
        self._send(self._mav.command_ack_encode(command, result, 0, 0, gcs[0], gcs[1]))
        if wants_version:
            capabilities = (
                mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            )
            self._send(
                self._mav.autopilot_version_encode(
                    capabilities,
                    self._model.flight_sw_version,
                    0,
                    0,
                    0,
                    [0] * 8,
                    [0] * 8,
                    [0] * 8,
                    0,
                    0,
                    0,
                )
            )

    # -- main loop --------------------------------------------------------------------

    def _tick(self, now: float) -> None:
        upload = self._upload
        if upload is None:
            return
        if now - upload.last_progress > self._model.upload_timeout_s:
            if self._model.autopilot == Autopilot.ARDUPILOT:
                self._statustext("Mission upload timeout")
            self._ack(upload.gcs, mavlink2.MAV_MISSION_OPERATION_CANCELLED, upload.mission_type)
            self._abort(upload, "timeout")
        elif now - upload.last_request >= self._model.request_interval_s:
            self._request(upload)

    def run(self, stop_event: threading.Event) -> None:
        next_heartbeat = 0.0
        while not stop_event.is_set():
            now = time.monotonic()
            if now >= next_heartbeat:
                self._heartbeat()
                next_heartbeat = now + 1.0
            self._tick(now)
            data = self._transport.recv(0.05)
            if data:
                for msg in self._mav.parse_buffer(data) or ():
                    self.handle(msg)


def _param_id(raw: Any) -> str:
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


def run_pymavlink_vehicle(
    transport: Transport,
    autopilot: str,
    *,
    home_lat_deg: float,
    home_lon_deg: float,
    home_alt_m: float,
    stop_event: threading.Event,
    fault_readback_seq: int | None,
    ready: Callable[[str], None],
    parameters: Sequence[SimParameter] | None = (),
) -> None:
    """Run the ``ardupilot`` or ``px4`` vehicle on ``transport`` until ``stop_event``; close it after.

    ``parameters``: what it serves over the parameter protocol (None: it answers no parameter request).
    """
    model = vehicle_model(autopilot)
    vehicle = PymavlinkVehicle(
        transport,
        model,
        home_lat_deg=home_lat_deg,
        home_lon_deg=home_lon_deg,
        home_alt_m=home_alt_m,
        fault_readback_seq=fault_readback_seq,
        parameters=parameters,
    )
    try:
        ready(transport.describe())
        vehicle.run(stop_event)
    finally:
        transport.close()
