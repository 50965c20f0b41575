"""The parameters the simulated ``ardupilot`` / ``px4`` vehicle holds and serves over the MAVLink parameter protocol.

They are the parameters an upload compares with the mission's vehicle record
(:func:`gcsplan.upload.vehicle_params.parameter_names`), with the values of the stock simulated vehicle the
packaged missions are built with: the :class:`~gcsplan.flight.model.TrackingModel` defaults (PX4: over
:data:`~gcsplan.flight.model.PX4_DEFAULTS`) and a cruise airspeed of 22 m/s (ArduPlane SITL's AIRSPEED_CRUISE,
the packaged UAV missions' ``aircraft.cruise_speed_m_s``), plus the vehicle's system id (SYSID_THISMAV /
MAV_SYS_ID, an integer). A mission built by default from uav-airfield, uav-route or uav-polygons therefore
matches; ``--param NAME=VALUE`` starts the vehicle with other values.

Wire encoding as the firmware does it: values are stored as float32; ArduPilot sends an integer parameter as
its value cast to float (``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST``), PX4 puts the integer's four bytes
into the float field (``PARAM_ENCODE_BYTEWISE``, as :mod:`gcsplan.sitl.px4_flight` decodes it).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.asflown.vehicle_record import CRUISE_PARAMETER, parameter_fields
from gcsplan.flight.model import GROUND_SPEED_PER_AIRSPEED, REFERENCE_GROUND_SPEED_M_S, TrackingModel, px4_model
from gcsplan.settings import Autopilot
from gcsplan.testvehicle.model import SimVehicleError

__all__ = [
    "STOCK_CRUISE_SPEED_M_S",
    "SimParameter",
    "decode_param_value",
    "encode_param_value",
    "parse_param_assignment",
    "stock_parameters",
]

#: the stock vehicle's cruise airspeed (AIRSPEED_CRUISE / FW_AIRSPD_TRIM): ArduPlane SITL's 22 m/s
STOCK_CRUISE_SPEED_M_S = round(REFERENCE_GROUND_SPEED_M_S / GROUND_SPEED_PER_AIRSPEED, 6)

_REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
_INT16 = mavlink2.MAV_PARAM_TYPE_INT16
_INT32 = mavlink2.MAV_PARAM_TYPE_INT32
#: ArduPlane's integer parameters among the compared ones (AP_Int16: WP_RADIUS, WP_LOITER_RAD, RLL2SRV_RMAX)
_ARDUPILOT_INT16 = frozenset({"WP_RADIUS", "WP_LOITER_RAD", "RLL2SRV_RMAX", "SYSID_THISMAV"})
#: the system id parameter (an integer on both autopilots: AP_Int16, PX4 INT32)
_SYSID = {Autopilot.ARDUPILOT: ("SYSID_THISMAV", _INT16), Autopilot.PX4: ("MAV_SYS_ID", _INT32)}
_INT_FORMATS = {
    mavlink2.MAV_PARAM_TYPE_UINT8: "<B", mavlink2.MAV_PARAM_TYPE_INT8: "<b", mavlink2.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink2.MAV_PARAM_TYPE_INT16: "<h", mavlink2.MAV_PARAM_TYPE_UINT32: "<I", mavlink2.MAV_PARAM_TYPE_INT32: "<i",
}
_INT_RANGES = {t: (-(2 ** (8 * struct.calcsize(f) - 1)), 2 ** (8 * struct.calcsize(f) - 1) - 1) if f.islower()
               else (0, 2 ** (8 * struct.calcsize(f)) - 1) for t, f in _INT_FORMATS.items()}


@dataclass(frozen=True, slots=True, kw_only=True)
class SimParameter:
    """One vehicle parameter: its name, value (as the vehicle stores it) and MAV_PARAM_TYPE."""

    name: str
    value: float
    param_type: int

    @property
    def is_int(self) -> bool:
        """True for the integer MAV_PARAM_TYPEs."""
        return self.param_type in _INT_FORMATS

    def stored(self, value: float) -> SimParameter:
        """This parameter holding ``value`` as the vehicle stores it: float32, or an integer as ArduPilot's
        ``AP_Param::set_float`` makes it (0.01 added away from zero, truncated, constrained to the type's range:
        WP_LOITER_RAD 48000 is stored as 32767)."""
        if self.is_int:
            lo, hi = _INT_RANGES[self.param_type]
            v = float(min(max(math.trunc(value + math.copysign(0.01, value)), lo), hi))
        else:
            v = struct.unpack("<f", struct.pack("<f", value))[0]
        return SimParameter(name=self.name, value=v, param_type=self.param_type)


def encode_param_value(autopilot: Autopilot | str, param: SimParameter) -> float:
    """PARAM_VALUE.param_value of ``param``: PX4 integers bytewise, everything else cast to float."""
    if param.is_int and Autopilot(autopilot) == Autopilot.PX4:
        fmt = _INT_FORMATS[param.param_type]
        raw = struct.pack(fmt, int(param.value)).ljust(4, b"\x00")
        return float(struct.unpack("<f", raw)[0])
    return float(param.value)


def decode_param_value(autopilot: Autopilot | str, param: SimParameter, wire: float) -> float:
    """The value a PARAM_SET of ``param`` carries in ``wire`` (the inverse of :func:`encode_param_value`)."""
    if param.is_int and Autopilot(autopilot) == Autopilot.PX4:
        fmt = _INT_FORMATS[param.param_type]
        raw = struct.pack("<f", wire)
        return float(struct.unpack(fmt, raw[: struct.calcsize(fmt)])[0])
    return float(wire)


def stock_parameters(autopilot: Autopilot | str, overrides: Mapping[str, float] | None = None
                     ) -> tuple[SimParameter, ...]:
    """The parameters of the ``ardupilot`` / ``px4`` vehicle in index order (sorted by name), with ``overrides``.

    Raises
    ------
    SimVehicleError
        For the generic autopilot with overrides, or an override the vehicle does not have.
    """
    ap = Autopilot(autopilot)
    overrides = dict(overrides or {})
    if ap not in _SYSID:
        if overrides:
            raise SimVehicleError(f"--param {', '.join(sorted(overrides))}: the generic vehicle (mavsdk's "
                                  "MissionRawServer) has no parameters; use --autopilot ardupilot or px4")
        return ()
    model = px4_model() if ap == Autopilot.PX4 else TrackingModel()
    values = {name: float(getattr(model, f)) for name, f in parameter_fields(ap).items()}
    values[CRUISE_PARAMETER[ap]] = STOCK_CRUISE_SPEED_M_S
    sysid, sysid_type = _SYSID[ap]
    values[sysid] = 1.0
    unknown = sorted(set(overrides) - set(values))
    if unknown:
        raise SimVehicleError(f"--param {', '.join(unknown)}: the simulated {ap.value} vehicle has no such "
                              f"parameter; expected one of {', '.join(sorted(values))}")
    out = []
    for name in sorted(values):
        kind = sysid_type if name == sysid else (_INT16 if ap == Autopilot.ARDUPILOT and name in _ARDUPILOT_INT16
                                                 else _REAL32)
        out.append(SimParameter(name=name, value=0.0, param_type=kind).stored(overrides.get(name, values[name])))
    return tuple(out)


def parse_param_assignment(text: str) -> tuple[str, float]:
    """``NAVL1_PERIOD=25`` -> (``NAVL1_PERIOD``, 25.0) (the ``--param`` option).

    Raises
    ------
    ValueError
        When ``text`` is not NAME=NUMBER with a finite number.
    """
    name, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not sep or not name.strip() or number != number or number in (float("inf"), float("-inf")):
        raise ValueError(f"--param {text!r}: expected NAME=NUMBER, e.g. NAVL1_PERIOD=25")
    return name.strip(), number
