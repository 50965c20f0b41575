# ruff: noqa: E702, SIM108
"""Numba kernel of PX4's fixed-wing AUTO mission: NPFG guidance, PX4's switching, the calibrated SIH airframe.

:func:`fly_npfg_kernel` takes the same :class:`~gcsplan.flight._kernels.FlightPlan` and
:class:`~gcsplan.flight._kernels.FlightState` as the ArduPlane kernel and returns the same
:class:`~gcsplan.flight._kernels.FlightTrack`; the vehicle is a :class:`NpfgParams`. The model
(PX4 sources: ``src/lib/npfg/DirectionalGuidance.cpp``, ``AirspeedDirectionController.cpp``,
``CourseToAirspeedRefMapper.cpp``, ``src/modules/fw_mode_manager/FixedWingModeManager.cpp``,
``src/modules/fw_lateral_longitudinal_control/``, ``src/modules/navigator/mission_block.cpp``), all at 50 Hz:

- **Path**: the line from the previous to the current waypoint; direct to the current one when there is no
  previous leg (after NAV_TAKEOFF: ``FlightState.crosstrack`` False), when more than the switch distance
  behind the previous waypoint (direct to it) or past the current one; the loiter circle (curvature ±1/R).
- **NPFG**: track-error bound ``Vg·P·ζ``, look-ahead ``λ = π/2 (1 − |e|/bound)²``, bearing
  ``cos λ ê + sin λ t̂``, curvature feed-forward ``Va·κ'·v_t·sin²λ``; switch distance ``min(500 m, k_sw·bound)``
  (PX4 calls ``switchDistance(500)``; the 500 m scale with a similar aircraft).
- **Course to roll**: the bearing through the wind triangle to an air heading; lateral acceleration
  ``k_p·Va·sin(ψ_sp − ψ)`` (``k_p·Va`` beyond 90°) plus the feed-forward, limited to ``g·tan FW_R_LIM``;
  roll setpoint ``atan(a/g)`` slewed at FW_PN_R_SLEW_MAX.
- **Switching**: a waypoint is reached within ``max(NAV_ACC_RAD, switch distance)`` or past the line through
  it perpendicular to its leg; LOITER_UNLIM is never reached.
- **Airframe** (calibrated against the PX4 SITL): the roll follows its setpoint with a first-order lag
  ``roll_time_constant_s``; course rate ``k_turn·g·tan φ / Va`` at constant true airspeed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from gcsplan.flight._kernels import KIND_WP, FlightTrack, loiter_swept

__all__ = ["NpfgParams", "fly_npfg_kernel"]


class NpfgParams(NamedTuple):
    """PX4's parameters as :func:`fly_npfg_kernel` reads them (see :class:`gcsplan.flight.model.TrackingModel`)."""

    speed_m_s: float
    period_s: float
    damping: float
    p_gain_1ps: float
    switch_multiplier: float
    switch_cap_m: float
    acceptance_radius_m: float
    loiter_radius_m: float
    roll_limit_deg: float
    roll_slew_deg_s: float
    roll_time_constant_s: float
    k_turn: float
    step_s: float
    gravity_m_s2: float
    wind_north_m_s: float
    wind_east_m_s: float


@njit(cache=True)
def _wrap_pi(a):
    while a > math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


@njit(cache=True)
def fly_npfg_kernel(plan, state, P, duration, stop_rad=0.0):
    """Fly ``plan`` from ``state`` with the PX4 vehicle ``P`` (:class:`NpfgParams`) for ``duration`` seconds
    (``stop_rad``: as :func:`gcsplan.flight._kernels.fly_kernel`)."""
    kind = plan.kind; wn = plan.north_m; we = plan.east_m; rad = plan.loiter_radius_m; ldir = plan.loiter_direction
    V = P.speed_m_s; per = P.period_s; zeta = P.damping; kp = P.p_gain_1ps; ksw = P.switch_multiplier
    acc_rad = P.acceptance_radius_m; loit_def = P.loiter_radius_m; Gv = P.gravity_m_s2
    a_max = math.tan(math.radians(P.roll_limit_deg)) * Gv
    slew = math.radians(P.roll_slew_deg_s); tau = P.roll_time_constant_s; k_turn = P.k_turn; dt = P.step_s
    wnd_n = P.wind_north_m_s; wnd_e = P.wind_east_m_s
    W = math.hypot(wnd_n, wnd_e)
    nsteps = int(duration / dt) + 1
    T = np.empty(nsteps); N = np.empty(nsteps); E = np.empty(nsteps); C = np.empty(nsteps)
    R = np.empty(nsteps); NR = np.empty(nsteps); A = np.empty(nsteps, dtype=np.int64); GC = np.empty(nsteps)
    nwp = kind.shape[0]
    n = state.north_m; e = state.east_m; chi = state.course_rad; phi = state.roll_rad; phi_sp = phi
    i = state.item_index; pn = state.prev_north_m; pe = state.prev_east_m; direct = not state.crosstrack
    sw = 0.0
    lag = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
    circling = False; a_prev = 0.0; swept = 0.0; used = nsteps
    for k in range(nsteps):
        gn = V * math.cos(chi) + wnd_n; ge = V * math.sin(chi) + wnd_e
        vg = math.hypot(gn, ge)
        if i < nwp:
            kappa = 0.0
            if kind[i] == KIND_WP:
                bn = wn[i]; be = we[i]
                go_n = bn; go_e = be
                line = not direct
                if line:
                    abn = bn - pn; abe = be - pe
                    ab = math.hypot(abn, abe)
                    if ab < 1e-6:
                        line = False
                    elif abn * (n - pn) + abe * (e - pe) < 0.0 and math.hypot(n - pn, e - pe) > sw:
                        line = False; go_n = pn; go_e = pe
                    elif abn * (n - bn) + abe * (e - be) > 0.0:
                        line = False
                if line:
                    tn = abn / ab; te = abe / ab
                    # signed track error, > 0 right of the path
                    err = tn * (e - pe) - te * (n - pn)
                else:
                    dn = go_n - n; de = go_e - e
                    dl = max(math.hypot(dn, de), 1e-6)
                    tn = dn / dl; te = de / dl
                    err = 0.0
            else:
                r0 = rad[i] if rad[i] > 0.0 else loit_def
                m = ldir[i]
                rn = n - wn[i]; re = e - we[i]
                rl = math.hypot(rn, re)
                if rl > 0.1:
                    rn /= rl; re /= rl
                elif vg > 0.1:
                    rn = gn / vg; re = ge / vg
                else:
                    rn = 1.0; re = 0.0
                tn = -m * re; te = m * rn
                kappa = m / r0
                err = tn * (re * (rl - r0)) - te * (rn * (rl - r0))
            teb = vg * per * zeta if vg > 1.0 else 0.5 * per * zeta * (vg * vg + 1.0)
            ne = min(abs(err) / teb, 1.0)
            lam = 0.5 * math.pi * (ne - 1.0) * (ne - 1.0)
            sgn = 1.0 if err >= 0.0 else -1.0
            # e_hat = -sign(e) * n_hat, n_hat = (-t_e, t_n) (90 deg right of the tangent)
            en = sgn * te; ee = -sgn * tn
            bn_ = math.cos(lam) * en + math.sin(lam) * tn
            be_ = math.cos(lam) * ee + math.sin(lam) * te
            prox = math.sin(lam) ** 2
            a_ff = 0.0
            if kappa != 0.0:
                wct = wnd_n * te - wnd_e * tn
                wdt = wnd_n * tn + wnd_e * te
                kp_ = kappa / max(1.0 - kappa * err, abs(kappa) * 0.5)
                vt = max(gn * tn + ge * te, 0.0)
                sr = 1.0 + wdt / max(math.sqrt(max(V * V - wct * wct, 0.0)), 1e-6)
                a_ff = V * sr * kp_ * vt * prox
            sw = min(P.switch_cap_m, ksw * teb)
            # course to air heading (wind triangle)
            if W > 0.0:
                wc = wnd_n * be_ - wnd_e * bn_
                wd = wnd_n * bn_ + wnd_e * be_
                if abs(wc) < V and (wd > 0.0 or W < V):
                    s = math.sqrt(V * V - wc * wc)
                    an = s * bn_ - wc * be_; ae = s * be_ + wc * bn_
                else:
                    s = math.sqrt(max(W * W - V * V, 0.0))
                    an = s * bn_ - wnd_n; ae = s * be_ - wnd_e
                psi_sp = math.atan2(ae, an)
            else:
                psi_sp = math.atan2(be_, bn_)
            d = _wrap_pi(psi_sp - chi)
            if math.cos(d) >= 0.0:
                a_fb = kp * V * math.sin(d)
            else:
                a_fb = kp * V * (1.0 if d >= 0.0 else -1.0)
            acc = min(a_max, max(-a_max, a_fb + a_ff))
            target = math.atan(acc / Gv)
            phi_sp += min(slew * dt, max(-slew * dt, target - phi_sp))
            # waypoint acceptance (navigator)
            if kind[i] == KIND_WP:
                dist = math.hypot(wn[i] - n, we[i] - e)
                vn_ = wn[i] - pn; ve_ = we[i] - pe
                passed = (vn_ * vn_ + ve_ * ve_ > 1e-12) and (vn_ * (n - wn[i]) + ve_ * (e - we[i]) > 0.0)
                if dist <= max(acc_rad, sw) or passed:
                    pn = wn[i]; pe = we[i]
                    direct = False
                    i += 1
        # airframe: first-order roll, coordinated turn at constant airspeed
        phi += (phi_sp - phi) * lag
        chid = k_turn * Gv * math.tan(phi) / V
        cm = chi + 0.5 * chid * dt
        n += (V * math.cos(cm) + wnd_n) * dt
        e += (V * math.sin(cm) + wnd_e) * dt
        chi = _wrap_pi(chi + chid * dt)
        T[k] = (k + 1) * dt; N[k] = n; E[k] = e; C[k] = chi; R[k] = phi; NR[k] = phi_sp
        A[k] = i
        GC[k] = math.atan2(V * math.sin(chi) + wnd_e, V * math.cos(chi) + wnd_n)
        if stop_rad > 0.0:
            circling, a_prev, swept = loiter_swept(kind, wn, we, i, n, e, circling, a_prev, swept)
            if abs(swept) >= stop_rad:
                used = k + 1
                break
    return FlightTrack(T[:used], N[:used], E[:used], C[:used], R[:used], NR[:used], A[:used], GC[:used])
