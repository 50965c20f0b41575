"""``--vehicle-from URL``: plan for the vehicle on a link, and the vehicle record an upload checks against.

:func:`mission_for_vehicle` reads the autopilot parameters of the simulated vehicle
(:mod:`gcsplan.upload.vehicle_params`) from a connected vehicle and puts them into the mission's
``export.vehicle`` (and ``AIRSPEED_CRUISE`` / ``FW_AIRSPD_TRIM`` into ``aircraft.cruise_speed_m_s``), so the
mission is built and checked as that vehicle flies. :func:`upload_record` is the record of a mission just
planned or read from a file, which :func:`gcsplan.upload.session.upload_package` compares with the vehicle.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from gcsplan.asflown.build import export_options_of
from gcsplan.asflown.vehicle_record import (
    CRUISE_PARAMETER,
    VehicleRecord,
    parameter_fields,
    parse_vehicle_record,
    within_tolerance,
)
from gcsplan.mission import Mission
from gcsplan.settings import Autopilot


def mission_for_vehicle(mission: Mission, url: str, autopilot: Autopilot | str) -> tuple[Mission, str]:
    """``mission`` with the vehicle's parameters as ``export.vehicle`` overrides, and a summary line.

    Raises :class:`~gcsplan.errors.UploadError` when no vehicle answers or it reports none of them.
    """
    from gcsplan.upload.vehicle_params import read_vehicle_parameters

    profile = Autopilot(autopilot)
    seen, values = read_vehicle_parameters(url, profile)
    fields = parameter_fields(profile)
    opts = export_options_of(mission)
    over: dict[str, Any] = {fields[k]: v for k, v in values.items() if k in fields}
    vehicle = dataclasses.replace(opts.vehicle, **over)
    mission = dataclasses.replace(mission, export=dataclasses.replace(opts, vehicle=vehicle))
    cruise = CRUISE_PARAMETER.get(profile)
    notes = []
    if cruise in values and not within_tolerance(mission.aircraft.cruise_speed_m_s, values[cruise]):
        notes.append(f"aircraft.cruise_speed_m_s {mission.aircraft.cruise_speed_m_s:g} -> {values[cruise]:g}")
        mission = dataclasses.replace(
            mission, aircraft=dataclasses.replace(mission.aircraft, cruise_speed_m_s=float(values[cruise])))
    missing = sorted((set(fields) | ({cruise} if cruise else set())) - set(values))
    text = (f"from {url} ({seen}): " + ", ".join(f"{k} {v:g}" for k, v in sorted(values.items()))
            + " (export.vehicle overrides" + (f"; {'; '.join(notes)}" if notes else "") + ")"
            + (f"; not reported: {', '.join(missing)}" if missing else ""))
    return mission, text


def upload_record(document: dict[str, Any] | None = None, path: str | Path | None = None) -> VehicleRecord | None:
    """The vehicle record of a planned mission (its trajectory.json ``document``) or of a mission file."""
    if document is not None and document.get("vehicle") is not None:
        return parse_vehicle_record(document["vehicle"], "trajectory.json")
    if path is not None and Path(path).suffix.lower() in (".plan", ".waypoints"):
        from gcsplan.upload.vehicle_check import record_of_file

        return record_of_file(path)
    return None
