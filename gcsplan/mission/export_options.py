"""The ``export:`` block of a mission file: options of the mission-export stage.

Every field is optional; lengths that are not given are derived from the aircraft when the mission
is exported (see :class:`ExportOptions`). Unknown keys are errors, like everywhere else in a
mission file::

    export:
      cross_track_tolerance_m: 2.0     # polygon vs planned arc (default min(0.01 R_min, margin/4))
      flat_map_tolerance_m: 0.5        # autopilot's flat-map leg vs planned line (default tolerance/4)
      acceptance_radius_m: 30          # NAV_WAYPOINT param2 on every waypoint (default: per-vertex hint)
      takeoff: true                    # start on the ground: NAV_TAKEOFF first
      takeoff_pitch_deg: 15
      takeoff_climb_angle_deg: 12      # climb-out length = altitude / tan(angle)
      final_loiter_radius_m: 200       # >= aircraft.min_turn_radius_m (default: equal to it)
      final_loiter_direction: auto     # auto | cw | ccw
      rally: auto                      # off (default) | check | auto: rally points for failsafe returns
      home_altitude_amsl_m: 488        # plannedHomePosition altitude
      goal_tolerance_m: 15             # simulated flight must pass this close to the goal
      asflown_buffer_m: 2              # kept beyond the margin in the simulation (default 2 m × R_min / 150 m)
      vehicle:                         # the simulated ArduPlane (defaults: what the shared SITL reports)
        l1_period_s: 15                # NAVL1_PERIOD
        l1_damping: 0.75               # NAVL1_DAMPING
        l1_xtrack_i: 0.02              # NAVL1_XTRACK_I
        wp_radius_m: 50                # WP_RADIUS
        wp_loiter_radius_m: 80         # WP_LOITER_RAD
        roll_limit_deg: 65             # ROLL_LIMIT_DEG (alias: bank_limit_deg)
        roll_time_constant_s: 0.25     # RLL2SRV_TCONST
        roll_rate_max_deg_s: 90        # RLL2SRV_RMAX
        eas2tas: 1.026                 # WP_RADIUS and loiter radii scale with its square
        ground_speed_m_s: 23.11        # default: aircraft.cruise_speed_m_s × 1.0505 (measured in SITL)
        acceptance_radius_m: 0         # PX4 NAV_ACC_RAD / generic default (0: the L1 distance)
        l1_distance_m: 83              # instead of l1_period_s: sets NAVL1_PERIOD = π·L1/(ζ·V)
        similarity: auto               # auto | on | off: fly the dynamically similar SITL plane
        # PX4 (--autopilot px4; defaults: what the shared PX4 SITL reports), snake_case or PX4's names:
        npfg_period_s: 10              # NPFG_PERIOD
        npfg_damping: 0.7              # NPFG_DAMPING
        npfg_switch_multiplier: 0.32   # NPFG_SW_DST_MLT
        roll_slew_deg_s: 90            # FW_PN_R_SLEW_MAX
        FW_R_LIM: 50                   # = roll_limit_deg;  NAV_ACC_RAD = acceptance_radius_m (10);
                                       #   NAV_LOITER_RAD = wp_loiter_radius_m (80)

The model constants calibrated against ArduPlane SITL (rate-loop lag 0.05 s, k_turn 0.746) are in
:mod:`gcsplan.flight.model`. ``similarity: auto`` scales the SITL plane to aircraft whose R_min turn needs
more than half its bank authority (the paper's 1870 m/s, R_min 90 km): lengths × R/150 m, times ×
(R/V)/(150 m / 23.11 m/s); ``export.vehicle`` values then describe the reference plane at 150 m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_value as _show

LOITER_DIRECTIONS = ("auto", "cw", "ccw")
#: export.rally: ``off`` (default; ``auto`` for a mission with ``landing:``) neither models the failsafe returns nor
#: places rally points (the mission as it was); ``check`` models and reports them; ``auto`` also places rally
#: points where a return would miss the margin
RALLY_CHOICES = ("off", "check", "auto")


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleOptions:
    """Parameters of the simulated autopilot; None = the SITL default (:mod:`gcsplan.flight.model`)."""

    l1_period_s: float | None = None
    l1_damping: float | None = None
    l1_xtrack_i: float | None = None
    wp_radius_m: float | None = None
    wp_loiter_radius_m: float | None = None
    roll_limit_deg: float | None = None
    roll_time_constant_s: float | None = None
    roll_rate_max_deg_s: float | None = None
    eas2tas: float | None = None
    ground_speed_m_s: float | None = None
    acceptance_radius_m: float | None = None
    l1_distance_m: float | None = None
    similarity: str = "auto"
    npfg_period_s: float | None = None
    npfg_damping: float | None = None
    npfg_switch_multiplier: float | None = None
    roll_slew_deg_s: float | None = None

    def overrides(self) -> dict[str, float]:
        """The SITL parameters given (``l1_distance_m``, ``ground_speed_m_s`` and ``similarity`` excluded)."""
        keys = ("l1_period_s", "l1_damping", "l1_xtrack_i", "wp_radius_m", "wp_loiter_radius_m", "roll_limit_deg",
                "roll_time_constant_s", "roll_rate_max_deg_s", "eas2tas", "acceptance_radius_m", "npfg_period_s",
                "npfg_damping", "npfg_switch_multiplier", "roll_slew_deg_s")
        return {k: float(getattr(self, k)) for k in keys if getattr(self, k) is not None}


@dataclass(frozen=True, slots=True, kw_only=True)
class ExportOptions:
    """Options of the export stage; None means "derive from the aircraft and margin".

    Attributes
    ----------
    cross_track_tolerance_m : float or None
        Tolerance of the waypoint polygon (with modelled corner cuts) from the planned arcs, > 0.
        Default ``min(0.01 R_min, margin/4)`` (``0.01 R_min`` when the margin is 0).
    flat_map_tolerance_m : float or None
        Largest distance of the autopilot's flat-map leg from the planned line, > 0.
        Default: a quarter of the cross-track tolerance.
    slack_fraction : float
        Share of an arc's clearance beyond the margin the polygon may spend towards a zone, (0, 1].
    acceptance_radius_m : float or None
        NAV_WAYPOINT param2 for every waypoint (ArduPilot: whole metres 0..255); default: the
        per-vertex turn-anticipation hint.
    takeoff : bool
        Add a NAV_TAKEOFF (the mission starts on the ground, runway heading = start heading).
    takeoff_pitch_deg : float
        NAV_TAKEOFF param1 (minimum pitch), in (0, 45].
    takeoff_climb_angle_deg : float
        Climb-out angle; the climb-out ends ``altitude / tan(angle)`` ahead of the start, (0, 45].
    final_loiter_radius_m : float or None
        Radius of the final loiter, >= the minimum turn radius. Default: the minimum turn radius.
    final_loiter_direction : str
        ``auto`` (continue the last turn; the other side if that one is not clear), ``cw``, ``ccw``.
    home_altitude_amsl_m : float
        Altitude of the planned home (QGC plannedHomePosition, ArduPilot home placeholder).
    goal_tolerance_m : float or None
        How close the simulated flight must pass the goal. Default ``0.1 R_min``.
    goal_heading_tolerance_deg : float
        Largest heading error when passing the goal, (0, 180].
    max_repairs : int
        Rounds of waypoint pre-compensation (one simulated flight each), >= 0.
    asflown_buffer_m : float or None
        Clearance kept beyond the margin in the simulated flight. Default ``2 m × R_min / 150 m`` (3× the
        largest model error measured against SITL, scaled with the aircraft).
    vehicle : VehicleOptions
        The simulated autopilot.
    rally : str
        ``off`` (default, but ``auto`` for a mission with ``landing:``): the failsafe returns are not modelled
        (they cost seconds a plan) and no rally point is placed; ``check``: the returns are modelled and reported,
        and unsafe stretches named; ``auto``: rally points too, where a return would miss the margin (or, for a
        landing, the mission as its return path; ArduPilot profile; docs/returns.md).
    """

    cross_track_tolerance_m: float | None = None
    flat_map_tolerance_m: float | None = None
    slack_fraction: float = 0.5
    acceptance_radius_m: float | None = None
    takeoff: bool = False
    takeoff_pitch_deg: float = 15.0
    takeoff_climb_angle_deg: float = 15.0
    final_loiter_radius_m: float | None = None
    final_loiter_direction: str = "auto"
    home_altitude_amsl_m: float = 0.0
    goal_tolerance_m: float | None = None
    goal_heading_tolerance_deg: float = 15.0
    max_repairs: int = 40
    asflown_buffer_m: float | None = None
    vehicle: VehicleOptions = VehicleOptions()
    rally: str = "off"

    def tolerance_m(self, min_turn_radius_m: float, margin_m: float) -> float:
        """The cross-track tolerance in force for an aircraft and margin."""
        if self.cross_track_tolerance_m is not None:
            return self.cross_track_tolerance_m
        tol = 0.01 * min_turn_radius_m
        if margin_m > 0:
            tol = min(tol, 0.25 * margin_m)
        return tol

    def flat_tolerance_m(self, tolerance_m: float) -> float:
        """The flat-map tolerance in force."""
        return self.flat_map_tolerance_m if self.flat_map_tolerance_m is not None else 0.25 * tolerance_m


_FLOAT_FIELDS: dict[str, tuple[str, float | None, float | None, bool]] = {
    # name: (kind of bound, low, high, optional-none-allowed)
    "cross_track_tolerance_m": ("gt", 0.0, None, True),
    "flat_map_tolerance_m": ("gt", 0.0, None, True),
    "slack_fraction": ("gt_le", 0.0, 1.0, False),
    "acceptance_radius_m": ("ge", 0.0, None, True),
    "takeoff_pitch_deg": ("gt_le", 0.0, 45.0, False),
    "takeoff_climb_angle_deg": ("gt_le", 0.0, 45.0, False),
    "final_loiter_radius_m": ("gt", 0.0, None, True),
    "home_altitude_amsl_m": ("range", -500.0, 10_000.0, False),
    "goal_tolerance_m": ("gt", 0.0, None, True),
    "goal_heading_tolerance_deg": ("gt_le", 0.0, 180.0, False),
    "asflown_buffer_m": ("ge", 0.0, None, True),
}
_VEHICLE_FIELDS: dict[str, tuple[str, float | None, float | None]] = {
    "l1_period_s": ("gt", 0.0, None),
    "l1_damping": ("gt", 0.0, None),
    "l1_xtrack_i": ("ge", 0.0, None),
    "wp_radius_m": ("ge", 0.0, None),
    "wp_loiter_radius_m": ("gt", 0.0, None),
    "roll_limit_deg": ("gt_lt", 0.0, 90.0),
    "bank_limit_deg": ("gt_lt", 0.0, 90.0),
    "roll_time_constant_s": ("gt", 0.0, None),
    "roll_rate_max_deg_s": ("gt", 0.0, None),
    "eas2tas": ("gt", 0.0, None),
    "ground_speed_m_s": ("gt", 0.0, None),
    "acceptance_radius_m": ("ge", 0.0, None),
    "l1_distance_m": ("gt", 0.0, None),
    "npfg_period_s": ("gt", 0.0, None),
    "npfg_damping": ("gt_le", 0.0, 1.0),
    "npfg_switch_multiplier": ("gt", 0.0, None),
    "roll_slew_deg_s": ("gt", 0.0, None),
}
#: PX4's parameter names accepted in export.vehicle, and the field each sets
PX4_VEHICLE_NAMES = {
    "NPFG_PERIOD": "npfg_period_s", "NPFG_DAMPING": "npfg_damping", "NPFG_SW_DST_MLT": "npfg_switch_multiplier",
    "FW_PN_R_SLEW_MAX": "roll_slew_deg_s", "FW_R_LIM": "roll_limit_deg", "NAV_ACC_RAD": "acceptance_radius_m",
    "NAV_LOITER_RAD": "wp_loiter_radius_m",
}
SIMILARITY_CHOICES = ("auto", "on", "off")
_OTHER_FIELDS = ("takeoff", "final_loiter_direction", "max_repairs", "vehicle", "rally")




def _number(value: object, where: str, kind: str, lo: float | None, hi: float | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionFileError(f"{where} must be a number, got {_show(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise MissionFileError(f"{where} must be finite, got {_show(value)}")
    lo_v = -math.inf if lo is None else lo
    hi_v = math.inf if hi is None else hi
    if kind == "gt":
        ok, text = v > lo_v, f"> {lo_v:g}"
    elif kind == "ge":
        ok, text = v >= lo_v, f">= {lo_v:g}"
    elif kind == "gt_le":
        ok, text = lo_v < v <= hi_v, f"in ({lo_v:g}, {hi_v:g}]"
    elif kind == "gt_lt":
        ok, text = lo_v < v < hi_v, f"in ({lo_v:g}, {hi_v:g})"
    else:
        ok, text = lo_v <= v <= hi_v, f"in [{lo_v:g}, {hi_v:g}]"
    if not ok:
        raise MissionFileError(f"{where} must be {text}, got {_show(value)}")
    return v


def parse_export_options(raw: Mapping[str, Any], source: str) -> ExportOptions:
    """Validate the ``export:`` block of a mission file.

    Parameters
    ----------
    raw : mapping
        The block as loaded from YAML (``{}`` when absent).
    source : str
        The file name, for error messages.

    Raises
    ------
    MissionFileError
        ``"<source>: export.<field> must be …, got …"`` for any invalid or unknown field.

    Examples
    --------
    >>> parse_export_options({"takeoff": True}, "m.yaml").takeoff
    True
    >>> parse_export_options({"final_loiter_direction": "left"}, "m.yaml")
    Traceback (most recent call last):
    ...
    gcsplan.errors.MissionFileError: m.yaml: export.final_loiter_direction must be one of auto, cw, ccw, got 'left'
    """
    if not isinstance(raw, Mapping):
        raise MissionFileError(f"{source}: export must be a mapping, got {_show(raw)}")
    known = set(_FLOAT_FIELDS) | set(_OTHER_FIELDS)
    for key in raw:
        if not isinstance(key, str) or key not in known:
            raise MissionFileError(
                f"{source}: export.{key} is not a known key (expected one of: {', '.join(sorted(known))})"
            )
    values: dict[str, Any] = {}
    for name, (kind, lo, hi, nullable) in _FLOAT_FIELDS.items():
        if name not in raw:
            continue
        v = raw[name]
        if v is None and nullable:
            values[name] = None
            continue
        values[name] = _number(v, f"{source}: export.{name}", kind, lo, hi)
    if "takeoff" in raw:
        if not isinstance(raw["takeoff"], bool):
            raise MissionFileError(f"{source}: export.takeoff must be true or false, got {_show(raw['takeoff'])}")
        values["takeoff"] = raw["takeoff"]
    if "final_loiter_direction" in raw:
        d = raw["final_loiter_direction"]
        if not isinstance(d, str) or d not in LOITER_DIRECTIONS:
            raise MissionFileError(
                f"{source}: export.final_loiter_direction must be one of {', '.join(LOITER_DIRECTIONS)}, got {_show(d)}"
            )
        values["final_loiter_direction"] = d
    if "rally" in raw:
        if raw["rally"] not in RALLY_CHOICES:
            raise MissionFileError(f"{source}: export.rally must be one of {', '.join(RALLY_CHOICES)}, "
                                   f"got {_show(raw['rally'])}")
        values["rally"] = raw["rally"]
    if "max_repairs" in raw:
        n = raw["max_repairs"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise MissionFileError(f"{source}: export.max_repairs must be a whole number >= 0, got {_show(n)}")
        values["max_repairs"] = int(n)
    if "vehicle" in raw:
        vb = raw["vehicle"]
        if vb is None:
            vb = {}
        if not isinstance(vb, Mapping):
            raise MissionFileError(f"{source}: export.vehicle must be a mapping, got {_show(vb)}")
        vv: dict[str, Any] = {}
        for key in vb:
            if not isinstance(key, str) or (key not in _VEHICLE_FIELDS and key not in PX4_VEHICLE_NAMES
                                            and key != "similarity"):
                raise MissionFileError(
                    f"{source}: export.vehicle.{key} is not a known key (expected one of: "
                    f"{', '.join(sorted([*_VEHICLE_FIELDS, 'similarity']))}, or PX4's "
                    f"{', '.join(PX4_VEHICLE_NAMES)})"
                )
        for alias, name in PX4_VEHICLE_NAMES.items():
            if alias in vb and name in vb:
                raise MissionFileError(f"{source}: export.vehicle gives both {alias} and {name} (the same parameter); "
                                       "keep one")
        for name, (kind, lo, hi) in _VEHICLE_FIELDS.items():
            key = next((a for a, n in PX4_VEHICLE_NAMES.items() if n == name and a in vb), name)
            if key in vb:
                vv[name] = None if vb[key] is None else _number(
                    vb[key], f"{source}: export.vehicle.{key}", kind, lo, hi)
        if "bank_limit_deg" in vv:
            vv["roll_limit_deg"] = vv.pop("bank_limit_deg")
        if "similarity" in vb:
            sim = vb["similarity"]
            if isinstance(sim, bool):
                sim = "on" if sim else "off"
            if sim not in SIMILARITY_CHOICES:
                raise MissionFileError(f"{source}: export.vehicle.similarity must be one of "
                                       f"{', '.join(SIMILARITY_CHOICES)}, got {_show(vb['similarity'])}")
            vv["similarity"] = sim
        values["vehicle"] = VehicleOptions(**vv)
    return ExportOptions(**values)
