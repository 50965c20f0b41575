"""Read the vehicle parameters a mission was built for from a vehicle, and compare them with its record.

The parameters are those of :func:`gcsplan.asflown.vehicle_record.parameter_fields` plus the cruise airspeed
(ArduPilot names: NAVL1_PERIOD, NAVL1_DAMPING, NAVL1_XTRACK_I, WP_RADIUS, WP_LOITER_RAD, ROLL_LIMIT_DEG,
RLL2SRV_TCONST, RLL2SRV_RMAX, AIRSPEED_CRUISE; PX4: NPFG_PERIOD, NPFG_DAMPING, NPFG_SW_DST_MLT, FW_R_LIM,
FW_PN_R_SLEW_MAX, NAV_ACC_RAD, NAV_LOITER_RAD, FW_AIRSPD_TRIM), read one by one with mavsdk's Param plugin.
A value differs when it is off the record by more than
:data:`~gcsplan.asflown.vehicle_record.RELATIVE_TOLERANCE` (2 %).
"""

from __future__ import annotations

import asyncio
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from gcsplan.asflown.vehicle_record import CRUISE_PARAMETER, parameter_fields, within_tolerance
from gcsplan.errors import UploadError
from gcsplan.settings import Autopilot
from gcsplan.upload.native import create_mavsdk, destroy_mavsdk
from gcsplan.upload.report import STATE_UNCHANGED

#: MAV_PARAM_TYPE_UINT8 .. MAV_PARAM_TYPE_INT32: integers that PX4 sends bytewise inside PARAM_VALUE's float
_BYTEWISE_INT_TYPES = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}


def decode_param_value(param_value: float, param_type: int, *, bytewise: bool) -> float:
    """The value of a PARAM_VALUE: PX4 (``bytewise``) puts an integer's bytes in the float, ArduPilot its value.

    >>> decode_param_value(struct.unpack("<f", struct.pack("<i", 25))[0], 6, bytewise=True)
    25.0
    >>> decode_param_value(25.0, 6, bytewise=False)
    25.0
    """
    fmt = _BYTEWISE_INT_TYPES.get(int(param_type)) if bytewise else None
    if fmt is None:
        return float(param_value)
    raw = struct.pack("<f", param_value)
    return float(struct.unpack(fmt, raw[: struct.calcsize(fmt)])[0])


def parameter_names(profile: str) -> tuple[str, ...]:
    """The parameters compared for ``profile`` (sorted; empty for ``generic``)."""
    names = set(parameter_fields(profile))
    if profile in CRUISE_PARAMETER:
        names.add(CRUISE_PARAMETER[Autopilot(profile)])
    return tuple(sorted(names))


@dataclass(frozen=True, slots=True, kw_only=True)
class ParameterDifference:
    """One parameter the vehicle holds with another value than the mission was built with."""

    name: str
    recorded: float
    vehicle: float

    def describe(self) -> str:
        """``NAVL1_PERIOD 25 on the vehicle, 15 in the mission``."""
        return f"{self.name} {self.vehicle:g} on the vehicle, {self.recorded:g} in the mission"


def differences(recorded: Mapping[str, float], vehicle: Mapping[str, float]) -> tuple[ParameterDifference, ...]:
    """The parameters of ``recorded`` the vehicle reports outside the tolerance (sorted by name)."""
    return tuple(
        ParameterDifference(name=n, recorded=float(recorded[n]), vehicle=float(vehicle[n]))
        for n in sorted(recorded) if n in vehicle and not within_tolerance(float(recorded[n]), float(vehicle[n]))
    )


async def read_parameters(system: Any, names: Sequence[str]) -> dict[str, float]:
    """The named parameters of a connected mavsdk ``System``; a name the vehicle does not report is left out.

    A vehicle that lets the first request time out (one without a parameter protocol, like the built-in
    simulated vehicle) is asked nothing more: the answer is then empty. The time-out is mavsdk's own (five
    per-message time-outs): a blocked mavsdk call cannot be cancelled from asyncio.
    """
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.plugins.param import ParamError, ParamResult

    param = ParamAsync(system)
    got: dict[str, float] = {}
    for name in names:
        for getter in (param.get_param_float, param.get_param_int):
            try:
                got[name] = float(await getter(name))
                break
            except ParamError as exc:
                if exc.result == ParamResult.WRONG_TYPE:
                    continue  # ArduPilot's int16 parameters (WP_RADIUS) are read as ints
                if exc.result == ParamResult.TIMEOUT and not got:
                    return got
                break
    return got


async def _read_from(url: str, names: Sequence[str], timeout_s: float) -> tuple[str, dict[str, float]]:
    from mavsdk.asyncio import ComponentType, Configuration

    from gcsplan.upload.session import _autopilot_name, _find_autopilot

    instance = create_mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        system = await _find_autopilot(instance, url, timeout_s)
        autopilot = _autopilot_name(await system.autopilot_type())
        return autopilot, await read_parameters(system, names)
    finally:
        destroy_mavsdk(instance)


def read_vehicle_parameters(url: str, profile: str, *, timeout_s: float = 30.0) -> tuple[str, dict[str, float]]:
    """Connect to ``url`` and read the parameters of ``profile``: (the vehicle's autopilot, name -> value).

    Raises :class:`~gcsplan.errors.UploadError` when no autopilot answers or it reports none of them.
    """
    names = parameter_names(profile)
    if not names:
        raise UploadError(f"--vehicle-from {url}: the {profile} profile has no vehicle parameters to read; "
                          "use --autopilot ardupilot or px4", STATE_UNCHANGED)
    autopilot, values = asyncio.run(_read_from(url, names, timeout_s))
    if not values:
        raise UploadError(f"--vehicle-from {url}: the vehicle ({autopilot}) reported none of "
                          f"{', '.join(names)}", STATE_UNCHANGED)
    return autopilot, values
