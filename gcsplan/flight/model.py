"""The simulated vehicle: ArduPlane's AUTO mode and PX4's fixed-wing mission mode, each calibrated against its
real firmware (ArduPlane SITL, PX4 SITL).

This is the one seam for the vehicle model. Everything the as-flown checks
(:mod:`gcsplan.asflown.check`), the pre-compensation (:mod:`gcsplan.asflown.precompensate`) and the
resampler's switching rule need from the aircraft goes through a :class:`TrackingModel`;
:func:`simulate` flies a waypoint list with it (numba kernel :func:`gcsplan.flight._kernels.fly_kernel`, or for
``rule`` px4 :func:`gcsplan.flight._npfg.fly_npfg_kernel`: NPFG, PX4's switching and the SIH airplane,
:data:`PX4_DEFAULTS`; docs/px4.md). What follows is the ArduPlane model (the ``ardupilot`` and ``generic``
rules).

The model (ArduPilot sources: ``AP_L1_Control.cpp``, ``ArduPlane/commands_logic.cpp``, ``AP_RollController.cpp``):

- **L1 waypoint law** ``update_waypoint``: L1 = ζ·T·V/π, lateral acceleration 4ζ²V²/L1·sin η, 45° capture
  angle, the NAVL1_XTRACK_I integrator (|η1| < 5°, clipped to 0.1 rad), the "behind A" and "3 s past B"
  branches and ``_prevent_indecision``; navigation at 10 Hz.
- **Loiter** ``update_loiter``: capture vs PD circle law with centripetal feed-forward; the radius flown is
  the stored radius × EAS2TAS² (NAVL1_LIM_BANK = 0).
- **Switching** ``verify_nav_wp``: ArduPlane takes param2 if > 0, else
  ``min(WP_RADIUS·EAS2TAS², L1)·min(1, turn/90°)``; (PX4: ``max(NAV_ACC_RAD, NPFG switch distance)``, its own
  kernel);
  generic param2 if > 0 else the vehicle's acceptance radius. Every rule also switches past the finish line.
- **Bank**: demanded bank atan(a/g) limited to ROLL_LIMIT_DEG; rate demand (φ_d − φ)/RLL2SRV_TCONST limited
  to RLL2SRV_RMAX, then a first-order rate-loop lag (calibrated 0.05 s); integrated at 50 Hz.
- **Kinematics**: course rate = k_turn·g·tan φ / V at constant ground speed V (k_turn calibrated 0.746: the
  SITL plane turns at about 75 % of the coordinated-turn rate for its bank).
- **Wind** (``wind_east_m_s``, ``wind_north_m_s``): V is the true airspeed and the course above the air
  heading; the ground velocity is V·u(ψ) + W, and L1 = ζ·T·|v_g|/π, η, the lateral acceleration K|v_g|²/L1,
  the "past B" rule, the loiter law and the switching distance all use the ground velocity (as
  ``AP_L1_Control`` does with ``groundspeed_vector()``). Nothing was refitted for wind: against SITL in 5–10
  m/s winds the track RMS is 0.19–0.30 m (``tests/fixtures/sitl_wind_flights``; ``tests/test_tracking_wind.py``
  bounds it at 1 m). Still air is bit-identical.

Calibration (``tools/calibrate_tracking.py`` against ``tests/fixtures/sitl_flights``): RATE_LAG_S = 0.05 s,
K_TURN = 0.746, EAS2TAS² = 1.053 and the ground speed 23.11 m/s at AIRSPEED_CRUISE 22 m/s (factor 1.0505);
flown-vs-simulated track RMS 0.23–0.42 m on 14 mission flights, minimum clearance error −0.69…+0.12 m.

**Aircraft the SITL defaults cannot describe** (the turn at R_min would need more than half the bank
authority, e.g. the paper's 1870 m/s with R_min 90 km) fly the *dynamically similar* SITL plane
(:meth:`TrackingModel.scaled`): lengths × sL = R/150 m, times × sT = (R/V)/(150 m/23.11 m/s), rates ÷ sT,
gravity × sL/sT², so bank angles, damping and k_turn keep their values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from gcsplan.flight._kernels import KIND_LOITER, KIND_WP, FlightParams, FlightPlan, FlightState, FlightTrack, fly_kernel
from gcsplan.flight._npfg import NpfgParams, fly_npfg_kernel
from gcsplan.flight.noise import TrackNoise
from gcsplan.settings import Autopilot
from gcsplan.units import G_M_S2, FloatArray

#: calibrated against ArduPlane SITL (tools/calibrate_tracking.py): first-order rate-loop lag
RATE_LAG_S = 0.05
#: calibrated: course rate / (g tan(roll) / V)
K_TURN = 0.746
#: calibrated: EAS2TAS of the SITL at its ~520 m AMSL field (EAS2TAS² = 1.053)
SITL_EAS2TAS = math.sqrt(1.053)
#: measured: SITL ground speed / AIRSPEED_CRUISE at zero wind (23.11 m/s at 22 m/s)
GROUND_SPEED_PER_AIRSPEED = 23.11 / 22.0
#: the reference aircraft of the similarity law: the SITL plane flying R_min 150 m at 23.11 m/s
REFERENCE_RADIUS_M = 150.0
REFERENCE_GROUND_SPEED_M_S = 23.11
#: an aircraft whose R_min turn needs more than this share of the SITL bank authority flies the similar plane
SIMILARITY_THRESHOLD = 0.5
#: ArduPlane's navigation period (10 Hz) and the attitude step (50 Hz, SCHED_LOOP_RATE)
NAV_PERIOD_S = 0.1
STEP_S = 0.02
#: AP_L1_Control: "more than 3 s of flight past B: fly to B"
PAST_B_S = 3.0
#: a transport delay on the demanded bank the kernel can model; the calibrated model has none
BANK_COMMAND_DELAY_S = 0.0

#: measured (15 SITL flights in 0-10 m/s, tools/bench_wind_flown.py): NAV_TAKEOFF holds the heading, so the
#: point where the climb ends moves with the wind by W_along x 10.8 s along the start heading and W_across x
#: 8.5 s across it (residual RMS 1.8 m and 1.2 m; 46 m across unmodelled), for the climb-out of 120 m at 15 deg;
#: in still air it ends 84 m short of the planned climb-out end (on the line to it: immaterial without wind)
TAKEOFF_SHORT_M = 84.0
TAKEOFF_DRIFT_ALONG_S = 10.8
TAKEOFF_DRIFT_ACROSS_S = 8.5
#: the climb-out length of that calibration (120 m / tan 15 deg); other lengths scale the drift times
TAKEOFF_DRIFT_CLIMB_M = 120.0 / math.tan(math.radians(15.0))

_RULES = {Autopilot.ARDUPILOT: 0, Autopilot.PX4: 1, Autopilot.GENERIC: 2}

#: PX4's AirspeedDirectionController gain (rad/s): its default ``p_gain_`` 4π·0.7071/10, which the lateral
#: controller never changes (``src/lib/npfg/AirspeedDirectionController.hpp``)
NPFG_P_GAIN_1PS = 0.8885
#: calibrated against PX4 SITL (tools/calibrate_tracking.py --autopilot px4): the SIH airframe's roll lag
PX4_ROLL_LAG_S = 0.076
#: calibrated: course rate / (g tan(roll) / V) of the SIH airframe
PX4_K_TURN = 1.066
#: measured (tools/calibrate_tracking.py --autopilot px4): the SIH airplane's lateral wander about the model's
#: track, standard deviation and Gaussian correlation time (gcsplan.flight.noise)
PX4_NOISE_SD_M = 0.85
PX4_NOISE_CORRELATION_S = 3.9
#: the PX4 reference aircraft of the similarity law: the SIH airplane flying R_min 100 m at its 13.94 m/s
PX4_REFERENCE_RADIUS_M = 100.0
PX4_REFERENCE_GROUND_SPEED_M_S = 13.94
#: what the shared PX4 SITL reports (FW_R_LIM 50, NAV_ACC_RAD 10, NAV_LOITER_RAD 80; NPFG_* are field
#: defaults) and the calibration
PX4_DEFAULTS: dict[str, float] = {
    "roll_limit_deg": 50.0, "acceptance_radius_m": 10.0, "wp_loiter_radius_m": 80.0,
    "roll_time_constant_s": PX4_ROLL_LAG_S, "k_turn": PX4_K_TURN, "eas2tas": 1.0,
    "speed_m_s": PX4_REFERENCE_GROUND_SPEED_M_S,
    "noise_sd_m": PX4_NOISE_SD_M, "noise_correlation_s": PX4_NOISE_CORRELATION_S,
}
#: PX4 parameter names accepted in ``export.vehicle`` -> TrackingModel fields
PX4_PARAMETERS = {
    "NPFG_PERIOD": "npfg_period_s", "NPFG_DAMPING": "npfg_damping", "NPFG_SW_DST_MLT": "npfg_switch_multiplier",
    "FW_R_LIM": "roll_limit_deg", "FW_PN_R_SLEW_MAX": "roll_slew_deg_s", "NAV_ACC_RAD": "acceptance_radius_m",
    "NAV_LOITER_RAD": "wp_loiter_radius_m",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackingModel:
    """The vehicle's parameters (defaults: what the shared ArduPlane SITL reports, and the calibration).

    Parameters
    ----------
    rule : Autopilot
        The switching rule (see the module docstring).
    speed_m_s : float
        True airspeed, > 0 (constant; in still air also the ground speed).
    wind_east_m_s, wind_north_m_s : float
        A steady wind: the velocity of the air mass in the local plane (where it blows to), slower than
        ``speed_m_s``. The heading then turns in the air and the ground velocity adds the wind; ArduPlane's
        L1 law, its "past B" rule and its switching distance use the ground velocity (module doc).
    l1_period_s, l1_damping, l1_xtrack_i : float
        NAVL1_PERIOD (15), NAVL1_DAMPING (0.75), NAVL1_XTRACK_I (0.02).
    wp_radius_m, wp_loiter_radius_m : float
        WP_RADIUS (50), WP_LOITER_RAD (80).
    eas2tas : float
        Scales WP_RADIUS and loiter radii by its square (ArduPlane ``loiter_radius()``).
    roll_limit_deg, roll_time_constant_s, roll_rate_max_deg_s : float
        ROLL_LIMIT_DEG (65), RLL2SRV_TCONST (0.25), RLL2SRV_RMAX (90).
    acceptance_radius_m : float
        PX4 / generic vehicle acceptance radius; 0 = the L1 distance.
    rate_lag_s, k_turn : float
        Calibrated (:data:`RATE_LAG_S`, :data:`K_TURN`).
    nav_period_s, step_s, past_b_s, gravity_m_s2 : float
        Navigation period, integration step, the "past B" time and the gravity of the bank law (all four
        change only under the similarity law).
    npfg_period_s, npfg_damping, npfg_switch_multiplier, roll_slew_deg_s : float
        PX4 (``rule`` px4, :mod:`gcsplan.flight._npfg`): NPFG_PERIOD (10), NPFG_DAMPING (0.7), NPFG_SW_DST_MLT
        (0.32) and FW_PN_R_SLEW_MAX (90); for PX4 ``roll_limit_deg`` is FW_R_LIM, ``acceptance_radius_m``
        NAV_ACC_RAD, ``wp_loiter_radius_m`` NAV_LOITER_RAD and ``roll_time_constant_s`` the airframe's roll lag
        (:data:`PX4_DEFAULTS`).
    noise_sd_m, noise_correlation_s : float
        The vehicle's lateral track noise about the model (:mod:`gcsplan.flight.noise`; 0 = none: ArduPlane;
        PX4's SIH airplane: :data:`PX4_NOISE_SD_M`, :data:`PX4_NOISE_CORRELATION_S`).
    """

    rule: Autopilot = Autopilot.ARDUPILOT
    speed_m_s: float = REFERENCE_GROUND_SPEED_M_S
    l1_period_s: float = 15.0
    l1_damping: float = 0.75
    l1_xtrack_i: float = 0.02
    wp_radius_m: float = 50.0
    wp_loiter_radius_m: float = 80.0
    eas2tas: float = SITL_EAS2TAS
    roll_limit_deg: float = 65.0
    roll_time_constant_s: float = 0.25
    roll_rate_max_deg_s: float = 90.0
    acceptance_radius_m: float = 0.0
    rate_lag_s: float = RATE_LAG_S
    k_turn: float = K_TURN
    nav_period_s: float = NAV_PERIOD_S
    step_s: float = STEP_S
    past_b_s: float = PAST_B_S
    gravity_m_s2: float = G_M_S2
    scaled_from_reference: bool = False
    wind_east_m_s: float = 0.0
    wind_north_m_s: float = 0.0
    npfg_period_s: float = 10.0
    npfg_damping: float = 0.7
    npfg_switch_multiplier: float = 0.32
    roll_slew_deg_s: float = 90.0
    npfg_p_gain_1ps: float = NPFG_P_GAIN_1PS
    npfg_switch_cap_m: float = 500.0
    noise_sd_m: float = 0.0
    noise_correlation_s: float = 1.0

    def __post_init__(self) -> None:
        if self.rule not in Autopilot.__members__.values():
            raise ValueError(f"rule must be ardupilot, px4 or generic, got {self.rule!r}")
        object.__setattr__(self, "rule", Autopilot(self.rule))
        for name in ("speed_m_s", "l1_period_s", "l1_damping", "roll_time_constant_s", "step_s", "nav_period_s",
                     "k_turn", "gravity_m_s2", "eas2tas", "npfg_period_s", "npfg_damping", "npfg_switch_multiplier",
                     "roll_slew_deg_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v}")
        if not 0.0 < self.roll_limit_deg < 90.0:
            raise ValueError(f"roll_limit_deg must be in (0, 90), got {self.roll_limit_deg}")
        if not (math.isfinite(self.wind_speed_m_s) and self.wind_speed_m_s < self.speed_m_s):
            raise ValueError(f"the wind ({self.wind_speed_m_s:g} m/s) must be slower than the airspeed "
                             f"({self.speed_m_s:g} m/s)")

    @property
    def wind_speed_m_s(self) -> float:
        """Speed of the steady wind (0 in still air)."""
        return math.hypot(self.wind_east_m_s, self.wind_north_m_s)

    @property
    def min_ground_speed_m_s(self) -> float:
        """The slowest ground speed over all courses: airspeed minus wind speed."""
        return self.speed_m_s - self.wind_speed_m_s

    def in_wind(self, east_m_s: float, north_m_s: float) -> TrackingModel:
        """The same vehicle in a steady wind (air-mass velocity in the local plane, m/s)."""
        return replace(self, wind_east_m_s=east_m_s + 0.0, wind_north_m_s=north_m_s + 0.0)

    @property
    def l1_distance_m(self) -> float:
        """ArduPlane's L1 distance ζ·T·V/π."""
        return self.l1_damping * self.l1_period_s * self.speed_m_s / math.pi

    @property
    def track_noise(self) -> TrackNoise | None:
        """The vehicle's lateral track noise (PX4 SITL's SIH airplane), or None (ArduPlane: deterministic)."""
        if self.noise_sd_m <= 0.0:
            return None
        return TrackNoise(sd_m=self.noise_sd_m, correlation_s=self.noise_correlation_s)

    @property
    def guidance_length_m(self) -> float:
        """The guidance's length scale: ArduPlane's L1 distance; for PX4 the same form ζ·P·V/π of NPFG's."""
        if self.rule == Autopilot.PX4:
            return self.npfg_damping * self.npfg_period_s * self.speed_m_s / math.pi
        return self.l1_distance_m

    @property
    def guidance_period_s(self) -> float:
        """NAVL1_PERIOD, or PX4's NPFG_PERIOD."""
        return self.npfg_period_s if self.rule == Autopilot.PX4 else self.l1_period_s

    @property
    def npfg_switch_distance_m(self) -> float:
        """PX4's waypoint switch distance at the model's slowest ground speed: max(NAV_ACC_RAD, k_sw·V·P·ζ)."""
        v = self.speed_m_s - self.wind_speed_m_s
        teb = v * self.npfg_period_s * self.npfg_damping if v > 1.0 else (
            0.5 * self.npfg_period_s * self.npfg_damping * (v * v + 1.0))
        return max(self.acceptance_radius_m, min(self.npfg_switch_cap_m, self.npfg_switch_multiplier * teb))

    @property
    def eas2tas_sq(self) -> float:
        """EAS2TAS², the factor on WP_RADIUS and the loiter radius."""
        return self.eas2tas * self.eas2tas

    @property
    def turn_radius_m(self) -> float:
        """The tightest steady turn: V² / (k_turn g tan φ_max)."""
        return self.speed_m_s**2 / (self.k_turn * self.gravity_m_s2 * math.tan(math.radians(self.roll_limit_deg)))

    @property
    def vehicle_acceptance_m(self) -> float:
        """PX4's switch distance; the generic acceptance radius in force (the L1 distance when not set)."""
        if self.rule == Autopilot.PX4:
            return self.npfg_switch_distance_m
        return self.acceptance_radius_m if self.acceptance_radius_m > 0 else self.l1_distance_m

    def switch_distance_m(self, turn_rad: float, item_acceptance_m: float = 0.0) -> float:
        """Distance before a waypoint at which the vehicle moves on to the next leg."""
        if self.rule == Autopilot.ARDUPILOT:
            if item_acceptance_m > 0:
                return item_acceptance_m
            d90 = min(self.wp_radius_m * self.eas2tas_sq, self.l1_distance_m)
            return d90 * min(1.0, abs(turn_rad) / (0.5 * math.pi))
        if self.rule == Autopilot.PX4:
            return self.vehicle_acceptance_m
        return item_acceptance_m if item_acceptance_m > 0 else self.vehicle_acceptance_m

    def kernel_params(self) -> FlightParams:
        """The parameters as :func:`~gcsplan.flight._kernels.fly_kernel` reads them."""
        return FlightParams(
            speed_m_s=float(self.speed_m_s), l1_period_s=float(self.l1_period_s), l1_damping=float(self.l1_damping),
            l1_xtrack_i=float(self.l1_xtrack_i), wp_radius_m=float(self.wp_radius_m),
            wp_loiter_radius_m=float(self.wp_loiter_radius_m), eas2tas_sq=float(self.eas2tas_sq),
            roll_limit_deg=float(self.roll_limit_deg), roll_time_constant_s=float(self.roll_time_constant_s),
            roll_rate_max_deg_s=float(self.roll_rate_max_deg_s), rate_lag_s=float(self.rate_lag_s),
            k_turn=float(self.k_turn), nav_period_s=float(self.nav_period_s), step_s=float(self.step_s),
            bank_command_delay_s=BANK_COMMAND_DELAY_S, rule=_RULES[self.rule],
            acceptance_radius_m=float(self.vehicle_acceptance_m), gravity_m_s2=float(self.gravity_m_s2),
            past_b_s=float(self.past_b_s), wind_north_m_s=float(self.wind_north_m_s),
            wind_east_m_s=float(self.wind_east_m_s),
        )

    def npfg_params(self) -> NpfgParams:
        """The parameters as :func:`~gcsplan.flight._npfg.fly_npfg_kernel` reads them (PX4)."""
        return NpfgParams(
            speed_m_s=float(self.speed_m_s), period_s=float(self.npfg_period_s), damping=float(self.npfg_damping),
            p_gain_1ps=float(self.npfg_p_gain_1ps),
            switch_multiplier=float(self.npfg_switch_multiplier), switch_cap_m=float(self.npfg_switch_cap_m),
            acceptance_radius_m=float(self.acceptance_radius_m),
            loiter_radius_m=float(self.wp_loiter_radius_m), roll_limit_deg=float(self.roll_limit_deg),
            roll_slew_deg_s=float(self.roll_slew_deg_s), roll_time_constant_s=float(self.roll_time_constant_s),
            k_turn=float(self.k_turn), step_s=float(self.step_s), gravity_m_s2=float(self.gravity_m_s2),
            wind_north_m_s=float(self.wind_north_m_s), wind_east_m_s=float(self.wind_east_m_s),
        )

    def scaled(self, min_turn_radius_m: float, speed_m_s: float) -> TrackingModel:
        """The dynamically similar aircraft flying R_min ``min_turn_radius_m`` at ``speed_m_s`` (module doc).

        ``self`` is the reference aircraft at R_min :data:`REFERENCE_RADIUS_M` (PX4:
        :data:`PX4_REFERENCE_RADIUS_M`); EAS2TAS becomes 1 (the given speed is the true speed).
        """
        ref_r = PX4_REFERENCE_RADIUS_M if self.rule == Autopilot.PX4 else REFERENCE_RADIUS_M
        s_l = min_turn_radius_m / ref_r
        s_t = (min_turn_radius_m / speed_m_s) / (ref_r / self.speed_m_s)
        return replace(
            self, speed_m_s=speed_m_s, l1_period_s=self.l1_period_s * s_t, l1_xtrack_i=self.l1_xtrack_i / s_t,
            wp_radius_m=self.wp_radius_m * s_l, wp_loiter_radius_m=self.wp_loiter_radius_m * s_l, eas2tas=1.0,
            roll_time_constant_s=self.roll_time_constant_s * s_t, roll_rate_max_deg_s=self.roll_rate_max_deg_s / s_t,
            acceptance_radius_m=self.acceptance_radius_m * s_l, rate_lag_s=self.rate_lag_s * s_t,
            nav_period_s=self.nav_period_s * s_t, step_s=self.step_s * s_t, past_b_s=self.past_b_s * s_t,
            gravity_m_s2=self.gravity_m_s2 * s_l / (s_t * s_t), scaled_from_reference=True,
            npfg_period_s=self.npfg_period_s * s_t, roll_slew_deg_s=self.roll_slew_deg_s / s_t,
            npfg_p_gain_1ps=self.npfg_p_gain_1ps / s_t, noise_sd_m=self.noise_sd_m * s_l,
            npfg_switch_cap_m=self.npfg_switch_cap_m * s_l,
            noise_correlation_s=self.noise_correlation_s * s_t,
        )

    def describe(self) -> str:
        """One line for reports: the parameters that shape the flight."""
        if self.rule == Autopilot.PX4:
            text = (f"PX4 NPFG period {self.npfg_period_s:.3g} s, damping {self.npfg_damping:g}, switch distance "
                    f"{self.npfg_switch_distance_m:.4g} m (NAV_ACC_RAD {self.acceptance_radius_m:.4g} m, "
                    f"NPFG_SW_DST_MLT {self.npfg_switch_multiplier:g}), roll limit {self.roll_limit_deg:g} deg, "
                    "roll lag "
                    f"{self.roll_time_constant_s:.3g} s, ground speed {self.speed_m_s:.4g} m/s")
        else:
            text = (f"L1 period {self.l1_period_s:.3g} s, damping {self.l1_damping:g} (L1 {self.l1_distance_m:.4g} m), "
                    f"WP_RADIUS {self.wp_radius_m:.4g} m, roll limit {self.roll_limit_deg:g} deg, roll time constant "
                    f"{self.roll_time_constant_s:.3g} s, ground speed {self.speed_m_s:.4g} m/s")
        if self.wind_speed_m_s > 0.0:
            text = text.replace("ground speed", "airspeed") + (
                f", wind {self.wind_east_m_s:.3g} m/s east, {self.wind_north_m_s:.3g} m/s north")
        if self.scaled_from_reference:
            text += " (dynamically similar to the SITL plane)" if self.rule != Autopilot.PX4 else (
                " (dynamically similar to the PX4 SIH airplane)")
        return text


#: export.vehicle keys (mission file) -> TrackingModel fields
VEHICLE_FIELDS = ("l1_period_s", "l1_damping", "l1_xtrack_i", "wp_radius_m", "wp_loiter_radius_m",
                  "roll_limit_deg", "roll_time_constant_s", "roll_rate_max_deg_s", "eas2tas", "acceptance_radius_m",
                  "npfg_period_s", "npfg_damping", "npfg_switch_multiplier", "roll_slew_deg_s")


def px4_model() -> TrackingModel:
    """The PX4 SIH airplane as the shared PX4 SITL flies it (:data:`PX4_DEFAULTS`, at its own ground speed)."""
    values: dict[str, Any] = dict(PX4_DEFAULTS)
    return TrackingModel(rule=Autopilot.PX4, **values)


def needs_similarity(min_turn_radius_m: float, speed_m_s: float, reference: TrackingModel) -> bool:
    """True when an R_min turn at ``speed_m_s`` needs more than half the reference's bank authority."""
    need = speed_m_s**2 / min_turn_radius_m
    have = reference.k_turn * reference.gravity_m_s2 * math.tan(math.radians(reference.roll_limit_deg))
    return need > SIMILARITY_THRESHOLD * have


def default_tracking_model(
    rule: Autopilot | str,
    *,
    min_turn_radius_m: float,
    cruise_speed_m_s: float,
    ground_speed_m_s: float | None = None,
    similarity: bool | None = None,
    **overrides: float,
) -> TrackingModel:
    """The simulated vehicle for ``rule`` and an aircraft: the SITL plane, or its similar copy.

    ``overrides`` are :data:`VEHICLE_FIELDS` values (``export.vehicle``); ``ground_speed_m_s`` defaults to
    ``cruise_speed_m_s × GROUND_SPEED_PER_AIRSPEED`` for the SITL plane (PX4: ``cruise_speed_m_s``, over
    :data:`PX4_DEFAULTS`). ``similarity`` None = decide with
    :func:`needs_similarity`; with similarity the overrides describe the reference aircraft at 150 m.

    >>> m = default_tracking_model("ardupilot", min_turn_radius_m=150.0, cruise_speed_m_s=22.0)
    >>> round(m.speed_m_s, 2), round(m.l1_distance_m, 1), m.scaled_from_reference
    (23.11, 82.8, False)
    >>> p = default_tracking_model("px4", min_turn_radius_m=100.0, cruise_speed_m_s=14.0)
    >>> round(p.npfg_switch_distance_m, 1), p.roll_limit_deg, p.scaled_from_reference
    (31.4, 50.0, False)
    """
    unknown = set(overrides) - set(VEHICLE_FIELDS)
    if unknown:
        raise ValueError(f"unknown vehicle parameter(s): {', '.join(sorted(unknown))}")
    px4 = Autopilot(rule) == Autopilot.PX4
    values: dict[str, Any] = dict(PX4_DEFAULTS) if px4 else {}
    values.update({k: float(v) for k, v in overrides.items()})
    base = TrackingModel(rule=Autopilot(rule), **values)
    if similarity is None:
        similarity = needs_similarity(min_turn_radius_m, cruise_speed_m_s, base)
    if similarity:
        ref = replace(base, speed_m_s=PX4_REFERENCE_GROUND_SPEED_M_S if px4 else REFERENCE_GROUND_SPEED_M_S)
        return ref.scaled(min_turn_radius_m, ground_speed_m_s or cruise_speed_m_s)
    if ground_speed_m_s is not None:
        v = ground_speed_m_s
    else:
        v = cruise_speed_m_s if px4 else cruise_speed_m_s * GROUND_SPEED_PER_AIRSPEED
    return replace(base, speed_m_s=v)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlownWaypoint:
    """A waypoint as the vehicle holds it: local position and its param2 acceptance radius."""

    x_m: float
    y_m: float
    acceptance_m: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class FlownLoiter:
    """The final loiter as the vehicle holds it: centre, radius, direction (and the planned radius)."""

    x_m: float
    y_m: float
    radius_m: float
    planned_radius_m: float
    ccw: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulatedFlight:
    """The raw track of :func:`simulate` (local east/north metres, ENU yaw).

    ``track_xy_m`` (n, 2) are the positions after each step, ``yaw_rad`` and ``roll_deg`` the course and bank
    there, ``active_index`` the waypoint flown to at each step (``len(waypoints)`` in the loiter),
    ``goal_index`` the step at which the goal waypoint was passed (-1 when it was not) and ``time_step_s``
    the step.
    """

    track_xy_m: FloatArray = field(repr=False)
    active_index: npt.NDArray[np.int64] = field(repr=False)
    goal_index: int
    time_step_s: float
    yaw_rad: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))
    roll_deg: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))

    @property
    def time_s(self) -> FloatArray:
        """Time of each track point since the start."""
        return np.arange(1, self.track_xy_m.shape[0] + 1, dtype=np.float64) * self.time_step_s

    @property
    def length_m(self) -> float:
        """Length of the mission part of the track (up to the goal)."""
        end = self.goal_index if self.goal_index >= 0 else self.track_xy_m.shape[0]
        seg = np.diff(self.track_xy_m[:end], axis=0)
        return float(np.hypot(seg[:, 0], seg[:, 1]).sum())


#: how far (rad) past the loiter turns :func:`simulate` keeps the kernel flying: far above the rounding of
#: the swept angle, so the cut (numpy's unwrapped angle) always falls within what was flown
LOITER_STOP_SLACK_RAD = 0.1


def simulate(
    waypoints: Sequence[FlownWaypoint],
    *,
    start_xy_yaw: tuple[float, float, float],
    model: TrackingModel,
    loiter: FlownLoiter | None,
    path_length_m: float,
    loiter_turns: float = 1.0,
    max_time_factor: float = 1.6,
    goal_waypoint: int | None = None,
    crosstrack_first_leg: bool = True,
    duration_s: float | None = None,
    prev_xy_m: tuple[float, float] | None = None,
    start_roll_deg: float = 0.0,
) -> SimulatedFlight:
    """Fly the waypoint list from ``start_xy_yaw`` and then ``loiter_turns`` of the loiter.

    The first leg runs from the start position to waypoint 0 (cross-tracked, as a leg after a waypoint;
    ``crosstrack_first_leg=False`` is the leg after NAV_TAKEOFF, flown from the current position). The
    flight lasts ``max_time_factor`` times the time to fly ``path_length_m`` plus the loiter and 20 L1
    periods (or ``duration_s``), and ends after ``loiter_turns`` turns about the loiter centre.
    ``goal_waypoint`` (default: the last) is the waypoint whose passing ends the mission part.
    ``prev_xy_m`` (default: the start position) is the start of the first leg and ``start_roll_deg`` the
    bank at the start (positive right): a flight picked up mid-mission, as from a recorded SITL state.
    """
    v = model.speed_m_s if model.wind_speed_m_s == 0.0 else model.min_ground_speed_m_s
    n_wp = len(waypoints)
    kinds = [KIND_WP] * n_wp
    xs = [w.x_m for w in waypoints]
    ys = [w.y_m for w in waypoints]
    p2 = [w.acceptance_m for w in waypoints]
    rad = [0.0] * n_wp
    ldir = [1.0] * n_wp
    r_flown = 0.0
    if loiter is not None:
        kinds.append(KIND_LOITER)
        xs.append(loiter.x_m)
        ys.append(loiter.y_m)
        p2.append(0.0)
        rad.append(loiter.radius_m)
        ldir.append(-1.0 if loiter.ccw else 1.0)
        r_flown = loiter.radius_m * model.eas2tas_sq
    if duration_s is None:
        t_loiter = (2 * math.pi * r_flown * loiter_turns + 4.0 * r_flown) / v
        duration_s = max_time_factor * path_length_m / v + t_loiter + 20.0 * model.guidance_period_s
    x0, y0, yaw0 = start_xy_yaw
    px, py = prev_xy_m if prev_xy_m is not None else (x0, y0)
    chi0 = 0.5 * math.pi - yaw0 if model.wind_speed_m_s == 0.0 else heading_for_course(model, yaw0)
    plan = FlightPlan(
        kind=np.array(kinds, dtype=np.int64), north_m=np.array(ys, dtype=np.float64),
        east_m=np.array(xs, dtype=np.float64), acceptance_m=np.array(p2, dtype=np.float64),
        loiter_radius_m=np.array(rad, dtype=np.float64), loiter_direction=np.array(ldir, dtype=np.float64))
    state = FlightState(item_index=0, prev_north_m=float(py), prev_east_m=float(px),
                        crosstrack=bool(crosstrack_first_leg), north_m=float(y0), east_m=float(x0),
                        course_rad=float(chi0), roll_rad=math.radians(start_roll_deg))
    # the kernel stops a little after the loiter turns counted below (the track is cut there anyway)
    stop = 2 * math.pi * loiter_turns + LOITER_STOP_SLACK_RAD if loiter is not None and loiter_turns > 0 else 0.0
    if model.rule == Autopilot.PX4:
        flown: FlightTrack = fly_npfg_kernel(plan, state, model.npfg_params(), float(duration_s), stop)
    else:
        flown = fly_kernel(plan, state, model.kernel_params(), float(duration_s), stop)
    n_arr, e_arr, r_arr, act, course = (flown.north_m, flown.east_m, flown.roll_rad, flown.active_index,
                                        flown.ground_course_rad)
    gw = n_wp - 1 if goal_waypoint is None else goal_waypoint
    passed = np.nonzero(act > gw)[0]
    goal_index = int(passed[0]) if passed.size else -1
    end = act.shape[0]
    if loiter is not None:
        in_loiter = np.nonzero(act >= n_wp)[0]
        if in_loiter.size:
            k0 = int(in_loiter[0])
            ang = np.unwrap(np.arctan2(n_arr[k0:] - loiter.y_m, e_arr[k0:] - loiter.x_m))
            done = np.nonzero(np.abs(ang - ang[0]) >= 2 * math.pi * loiter_turns)[0]
            if done.size:
                end = k0 + int(done[0]) + 1
    elif goal_index >= 0:
        end = goal_index + 1
    track = np.column_stack([e_arr[:end], n_arr[:end]])
    return SimulatedFlight(track_xy_m=track, active_index=act[:end].copy(), goal_index=goal_index,
                           time_step_s=model.step_s, yaw_rad=0.5 * math.pi - course[:end],
                           roll_deg=np.degrees(r_arr[:end]))


def heading_for_course(model: TrackingModel, yaw_rad: float) -> float:
    """The air heading (rad, clockwise from north, as the kernel's) whose ground velocity has ENU course ``yaw_rad``.

    The crab angle: sin(ψ − χ) = −w⊥ / V_a, with w⊥ the wind across the course (to the right of it).
    """
    chi = 0.5 * math.pi - yaw_rad
    w_perp = -model.wind_north_m_s * math.sin(chi) + model.wind_east_m_s * math.cos(chi)
    return chi + math.asin(max(-1.0, min(1.0, -w_perp / model.speed_m_s)))


def course_for_heading(model: TrackingModel, heading_yaw_rad: float) -> float:
    """ENU ground course of the aircraft holding the ENU air heading ``heading_yaw_rad`` in the model's wind."""
    v = model.speed_m_s
    return math.atan2(v * math.sin(heading_yaw_rad) + model.wind_north_m_s,
                      v * math.cos(heading_yaw_rad) + model.wind_east_m_s)


def takeoff_drift_m(model: TrackingModel, yaw_rad: float, climb_m: float) -> tuple[float, float]:
    """(east, north) from the planned climb-out end to where NAV_TAKEOFF ends in the model's wind (SITL-measured).

    Used in wind only (in still air the flight after take-off starts at the planned end, as it did before the
    wind model: the 84 m short climb is on the line to it). The terms scale with ``climb_m`` /
    :data:`TAKEOFF_DRIFT_CLIMB_M` (measured at that length only).
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    k = climb_m / TAKEOFF_DRIFT_CLIMB_M
    along = ((model.wind_east_m_s * c + model.wind_north_m_s * s) * TAKEOFF_DRIFT_ALONG_S - TAKEOFF_SHORT_M) * k
    across = (model.wind_north_m_s * c - model.wind_east_m_s * s) * TAKEOFF_DRIFT_ACROSS_S * k
    return along * c - across * s, along * s + across * c


def model_fields() -> tuple[str, ...]:
    """Names of the :class:`TrackingModel` fields (for documentation and the fixtures' parameter check)."""
    return tuple(f.name for f in fields(TrackingModel))
