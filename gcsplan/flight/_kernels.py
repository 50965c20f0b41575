# ruff: noqa: E702, E741, SIM108, RUF046
"""Numba kernels of the as-flown simulation and of waypoint pre-compensation (untyped numba code).

:func:`fly_kernel` is the calibrated ArduPlane AUTO model of :mod:`gcsplan.flight.model` (port of the
SITL calibration's ``trackmodel``; NED internally: n = north, e = east, course clockwise from north, roll
positive right; in a steady wind (:attr:`FlightParams.wind_north_m_s`, :attr:`FlightParams.wind_east_m_s`:
the air mass's velocity) the course integrated is the air-relative heading and the ground velocity adds the
wind, validated against ArduPlane SITL in 5–10 m/s winds: track RMS 0.19–0.30 m). :func:`project_track`,
:func:`violations` and :func:`assign` serve :mod:`gcsplan.asflown.precompensate`.

The kernels take and return named records (:class:`typing.NamedTuple`, which numba compiles as structs):
:class:`FlightParams` (built by :meth:`gcsplan.flight.model.TrackingModel.kernel_params`), the waypoint list
:class:`FlightPlan` and the initial state :class:`FlightState` in, the track :class:`FlightTrack` out; the
path samples :class:`PathFrame` and the :class:`Projection` of a track onto them, the :class:`Needs` and the
waypoints' :class:`Stations` of the pre-compensation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from gcsplan.units import FloatArray

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

KIND_WP = 0
KIND_LOITER = 1
#: the gravity of the kinematic law is FlightParams.gravity_m_s2; this module has no other constants


class FlightParams(NamedTuple):
    """The vehicle's parameters as :func:`fly_kernel` reads them (see :class:`gcsplan.flight.model.TrackingModel`).

    ``eas2tas_sq`` scales WP_RADIUS and the loiter radius; ``rule`` is the switching rule (0 ArduPlane, 1 PX4,
    2 generic); ``acceptance_radius_m`` is the vehicle acceptance radius in force (PX4, generic);
    ``bank_command_delay_s`` delays the demanded bank (a transport delay, whole steps).
    """

    speed_m_s: float
    l1_period_s: float
    l1_damping: float
    l1_xtrack_i: float
    wp_radius_m: float
    wp_loiter_radius_m: float
    eas2tas_sq: float
    roll_limit_deg: float
    roll_time_constant_s: float
    roll_rate_max_deg_s: float
    rate_lag_s: float
    k_turn: float
    nav_period_s: float
    step_s: float
    bank_command_delay_s: float
    rule: int
    acceptance_radius_m: float
    gravity_m_s2: float
    past_b_s: float
    wind_north_m_s: float
    wind_east_m_s: float


class FlightPlan(NamedTuple):
    """The mission as the vehicle holds it, one row per navigation item (NED: north, east metres).

    ``kind`` is :data:`KIND_WP` or :data:`KIND_LOITER`; ``acceptance_m`` the item's param2 (0 = none);
    ``loiter_radius_m`` the stored loiter radius (<= 1: WP_LOITER_RAD) and ``loiter_direction`` +1 clockwise,
    -1 counter-clockwise.
    """

    kind: IntArray
    north_m: FloatArray
    east_m: FloatArray
    acceptance_m: FloatArray
    loiter_radius_m: FloatArray
    loiter_direction: FloatArray


class FlightState(NamedTuple):
    """The vehicle's state at the start: the item flown to, the start of its leg, position, course and bank.

    ``crosstrack``: the leg from (``prev_north_m``, ``prev_east_m``) is cross-tracked (False: flown from the
    current position, as after NAV_TAKEOFF); ``course_rad`` is the air heading clockwise from north and
    ``roll_rad`` the bank (positive right).
    """

    item_index: int
    prev_north_m: float
    prev_east_m: float
    crosstrack: bool
    north_m: float
    east_m: float
    course_rad: float
    roll_rad: float


class FlightTrack(NamedTuple):
    """The flight of :func:`fly_kernel`, one row per step (after it): NED position, air heading, bank.

    ``nav_roll_rad`` is the bank demanded by navigation, ``active_index`` the item flown to and
    ``ground_course_rad`` the course of the ground velocity (the air heading in still air).
    """

    time_s: FloatArray
    north_m: FloatArray
    east_m: FloatArray
    course_rad: FloatArray
    roll_rad: FloatArray
    nav_roll_rad: FloatArray
    active_index: IntArray
    ground_course_rad: FloatArray


class PathFrame(NamedTuple):
    """Samples of the planned path as :func:`project_track` reads them: positions and unit left normals."""

    x_m: FloatArray
    y_m: FloatArray
    nx: FloatArray
    ny: FloatArray


class Projection(NamedTuple):
    """Each track point's nearest path sample and its signed offset along that sample's left normal."""

    sample_index: IntArray
    offset_m: FloatArray


class Needs(NamedTuple):
    """Per path sample: the largest move to the left and to the right (both >= 0) its flown points need."""

    left_m: FloatArray
    right_m: FloatArray


class Stations(NamedTuple):
    """The waypoints as :func:`assign` reads them: the path station each stands for and whether it may move."""

    station_m: FloatArray
    movable: BoolArray


@njit(cache=True)
def _wrap_pi(a):
    while a > math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


@njit(cache=True)
def _turn_angle_deg(kind, wn, we, i, pn, pe):
    # setup_turn_angle: bearing(next, next+1) - bearing(prev, next), 90 when no next nav location
    if i + 1 >= kind.shape[0]:
        return 90.0
    b1 = math.atan2(we[i + 1] - we[i], wn[i + 1] - wn[i])
    b0 = math.atan2(we[i] - pe, wn[i] - pn)
    return math.degrees(_wrap_pi(b1 - b0))


@njit(cache=True)
def loiter_swept(kind, wn, we, i, n, e, circling, a_prev, swept):
    """The angle swept about the closing loiter's centre once the aircraft flies it (the last item, a
    KIND_LOITER, is active): (circling, angle now, swept so far), one step on (steps are far below pi)."""
    last = kind.shape[0] - 1
    if last < 0 or i < last or kind[last] != KIND_LOITER:
        return circling, a_prev, swept
    a = math.atan2(n - wn[last], e - we[last])
    if not circling:
        return True, a, 0.0
    return True, a, swept + _wrap_pi(a - a_prev)


@njit(cache=True)
def fly_kernel(plan, state, P, duration, stop_rad=0.0):
    """Fly ``plan`` (:class:`FlightPlan`) from ``state`` (:class:`FlightState`) with the vehicle ``P``
    (:class:`FlightParams`) for ``duration`` seconds: the :class:`FlightTrack`.

    With ``stop_rad > 0`` the flight ends early, once it has swept ``stop_rad`` about the closing loiter's
    centre (:func:`loiter_swept`): the steps up to there are the same."""
    kind = plan.kind; wn = plan.north_m; we = plan.east_m; p2 = plan.acceptance_m; rad = plan.loiter_radius_m
    ldir = plan.loiter_direction
    i0 = state.item_index; pn0 = state.prev_north_m; pe0 = state.prev_east_m; xt0 = state.crosstrack
    n0 = state.north_m; e0 = state.east_m; chi0 = state.course_rad; phi0 = state.roll_rad
    V = P.speed_m_s; period = P.l1_period_s; zeta = P.l1_damping; xi_gain = P.l1_xtrack_i
    wp_radius = P.wp_radius_m; loit_def = P.wp_loiter_radius_m; e2t2 = P.eas2tas_sq
    roll_lim = math.radians(P.roll_limit_deg); tcon = P.roll_time_constant_s; rmax = math.radians(P.roll_rate_max_deg_s)
    tau_r = P.rate_lag_s; k_turn = P.k_turn; nav_dt = P.nav_period_s; dt = P.step_s; delay = P.bank_command_delay_s
    rule = P.rule; acc_rad = P.acceptance_radius_m; Gv = P.gravity_m_s2; past_b = P.past_b_s
    wnd_n = P.wind_north_m_s; wnd_e = P.wind_east_m_s
    # steady wind (the air mass's velocity): V is then the true airspeed, chi the air-relative heading, and
    # every quantity ArduPlane's L1 controller takes from the ground-speed vector uses v_g = V u(chi) + W
    windy = wnd_n != 0.0 or wnd_e != 0.0
    nsteps = int(duration / dt) + 1
    T = np.empty(nsteps); N = np.empty(nsteps); E = np.empty(nsteps); C = np.empty(nsteps)
    R = np.empty(nsteps); NR = np.empty(nsteps); A = np.empty(nsteps, dtype=np.int64); GC = np.empty(nsteps)
    nwp = kind.shape[0]
    n = n0; e = e0; chi = chi0; phi = phi0; rate = 0.0
    i = i0; pn = pn0; pe = pe0; crosstrack = xt0
    K = 4.0 * zeta * zeta
    L1 = zeta * period * V / math.pi
    xi = 0.0
    last_nu = 0.0
    nav_roll = phi0
    turn = _turn_angle_deg(kind, wn, we, i, pn, pe) if i < nwp else 90.0
    loiter_started = False
    nav_every = max(1, int(round(nav_dt / dt)))
    ndelay = int(round(delay / dt))
    buf = np.full(ndelay + 1, phi0)
    bi = 0
    circling = False; a_prev = 0.0; swept = 0.0; used = nsteps
    for k in range(nsteps):
        if k % nav_every == 0 and i < nwp:
            gn = V * math.cos(chi); ge = V * math.sin(chi)
            gs = V
            if windy:
                gn += wnd_n; ge += wnd_e
                gs = max(math.hypot(gn, ge), 0.1)
                L1 = zeta * period * gs / math.pi
            # ---------------- navigation (10 Hz)
            if kind[i] == KIND_WP or (kind[i] == KIND_LOITER and not loiter_started and crosstrack and
                                       math.hypot(wn[i] - n, we[i] - e) > 3.0 * (rad[i] if rad[i] > 1 else loit_def)):
                if crosstrack:
                    an = pn; ae = pe
                else:
                    an = n; ae = e
                bn = wn[i]; be = we[i]
                abn = bn - an; abe = be - ae
                ab_len = math.hypot(abn, abe)
                if ab_len < 1e-6:
                    abn = bn - n; abe = be - e
                    if math.hypot(abn, abe) < 1e-6:
                        abn = math.cos(chi); abe = math.sin(chi)
                l = math.hypot(abn, abe)
                abn /= l; abe /= l
                aan = n - an; aae = e - ae
                xtrack = aan * abe - aae * abn
                wa = math.hypot(aan, aae)
                along = aan * abn + aae * abe
                target_brg = math.atan2(be - e, bn - n)
                if wa > L1 and along / max(wa, 1.0) < -0.7071:
                    un = -aan / wa; ue = -aae / wa
                    nu = math.atan2(gn * ue - ge * un, gn * un + ge * ue)
                elif along > ab_len + gs * past_b:
                    bbn = n - bn; bbe = e - be
                    bl = math.hypot(bbn, bbe)
                    un = -bbn / bl; ue = -bbe / bl
                    nu = math.atan2(gn * ue - ge * un, gn * un + ge * ue)
                else:
                    xv = gn * abe - ge * abn
                    lv = gn * abn + ge * abe
                    nu2 = math.atan2(xv, lv)
                    s1 = xtrack / max(L1, 0.1)
                    s1 = min(0.7071, max(-0.7071, s1))
                    nu1 = math.asin(s1)
                    if xi_gain > 0 and abs(nu1) < math.radians(5.0):
                        xi += nu1 * xi_gain * nav_dt
                        xi = min(0.1, max(-0.1, xi))
                    elif xi_gain <= 0:
                        xi = 0.0
                    nu1 += xi
                    nu = nu1 + nu2
                # prevent indecision
                if (abs(nu) > 0.9 * math.pi and abs(last_nu) > 0.9 * math.pi and
                        abs(_wrap_pi(target_brg - chi)) > math.radians(120.0) and nu * last_nu < 0.0):
                    nu = last_nu
                last_nu = nu
                nu = min(1.5708, max(-1.5708, nu))
                acc = K * gs * gs / L1 * math.sin(nu)
            else:
                # loiter: update_loiter
                radius = (rad[i] if rad[i] > 1 else loit_def) * e2t2
                d = ldir[i]
                omega = 6.2832 / period
                Kx = omega * omega
                Kv = 2.0 * zeta * omega
                aan = n - wn[i]; aae = e - we[i]
                al = math.hypot(aan, aae)
                if al > 0.1:
                    un = aan / al; ue = aae / al
                else:
                    un = math.cos(chi); ue = math.sin(chi)
                xvc = un * ge - ue * gn
                lvc = -(gn * un + ge * ue)
                nu = math.atan2(xvc, lvc)
                target_brg = math.atan2(we[i] - e, wn[i] - n)
                if (abs(nu) > 0.9 * math.pi and abs(last_nu) > 0.9 * math.pi and
                        abs(_wrap_pi(target_brg - chi)) > math.radians(120.0) and nu * last_nu < 0.0):
                    nu = last_nu
                last_nu = nu
                nu = min(math.pi / 2, max(-math.pi / 2, nu))
                acap = K * gs * gs / L1 * math.sin(nu)
                xvcirc = -lvc
                xerr = al - radius
                pd = xerr * Kx + xvcirc * Kv
                vt = xvc * d
                if lvc < 0.0 and vt < 0.0:
                    pd = max(pd, 0.0)
                ctr = vt * vt / max(0.5 * radius, radius + xerr)
                acirc = d * (pd + ctr)
                if xerr > 0.0 and d * acap < d * acirc:
                    acc = acap
                else:
                    acc = acirc
                    loiter_started = True
                if al < radius:
                    loiter_started = True
            nav_roll = math.atan(acc / Gv)
            nav_roll = min(roll_lim, max(-roll_lim, nav_roll))
            # ---------------- waypoint switching (verify_nav_wp)
            if kind[i] == KIND_WP:
                dist = math.hypot(wn[i] - n, we[i] - e)
                if rule == 1:
                    acc_d = acc_rad
                elif rule == 2:
                    acc_d = p2[i] if p2[i] > 0 else acc_rad
                elif p2[i] > 0:
                    acc_d = p2[i]
                else:
                    acc_d = min(wp_radius * e2t2, L1) * min(1.0, abs(turn) / 90.0)
                vn_ = wn[i] - pn; ve_ = we[i] - pe
                l2 = vn_ * vn_ + ve_ * ve_
                if l2 < 1e-9:
                    past = True
                else:
                    past = ((n - pn) * vn_ + (e - pe) * ve_) / l2 >= 1.0
                if dist <= acc_d or past:
                    pn = wn[i]; pe = we[i]
                    crosstrack = True
                    i += 1
                    loiter_started = False
                    if i < nwp:
                        turn = _turn_angle_deg(kind, wn, we, i, pn, pe)
        # ---------------- bank dynamics (50 Hz)
        buf[bi] = nav_roll
        cmd = buf[(bi + 1) % (ndelay + 1)] if ndelay > 0 else nav_roll
        bi = (bi + 1) % (ndelay + 1)
        rd = (cmd - phi) / tcon
        if rmax > 0:
            rd = min(rmax, max(-rmax, rd))
        if tau_r > 0:
            rate += (rd - rate) * (1.0 - math.exp(-dt / tau_r))
        else:
            rate = rd
        phi += rate * dt
        chid = k_turn * Gv * math.tan(phi) / V
        cm = chi + 0.5 * chid * dt
        if windy:
            n += (V * math.cos(cm) + wnd_n) * dt
            e += (V * math.sin(cm) + wnd_e) * dt
        else:
            n += V * math.cos(cm) * dt
            e += V * math.sin(cm) * dt
        chi = _wrap_pi(chi + chid * dt)
        T[k] = (k + 1) * dt; N[k] = n; E[k] = e; C[k] = chi; R[k] = phi; NR[k] = nav_roll
        A[k] = i
        GC[k] = math.atan2(V * math.sin(chi) + wnd_e, V * math.cos(chi) + wnd_n) if windy else chi
        if stop_rad > 0.0:
            circling, a_prev, swept = loiter_swept(kind, wn, we, i, n, e, circling, a_prev, swept)
            if abs(swept) >= stop_rad:
                used = k + 1
                break
    return FlightTrack(T[:used], N[:used], E[:used], C[:used], R[:used], NR[:used], A[:used], GC[:used])


@njit(cache=True)
def project_track(tx, ty, path, back, fwd):  # pragma: no cover - numba
    """Monotone nearest-sample projection of the track (tx, ty) onto the :class:`PathFrame` ``path``.

    Each point searches the samples from ``back`` before to ``fwd`` after the previous point's; the
    :class:`Projection`.
    """
    px = path.x_m; py = path.y_m; nx = path.nx; ny = path.ny
    M = tx.shape[0]
    K = px.shape[0]
    J = np.empty(M, dtype=np.int64)
    D = np.empty(M)
    j = 0
    for m in range(M):
        best = 1e300
        bj = j
        a = max(0, j - back)
        b = min(K - 1, j + fwd)
        for q in range(a, b + 1):
            d2 = (tx[m] - px[q]) ** 2 + (ty[m] - py[q]) ** 2
            if d2 < best:
                best = d2
                bj = q
        j = bj
        J[m] = j
        D[m] = (tx[m] - px[j]) * nx[j] + (ty[m] - py[j]) * ny[j]
    return Projection(J, D)


@njit(cache=True)
def violations(projection, lo, hi, eps):  # pragma: no cover - numba
    """The :class:`Needs` of the path samples: the flown offsets of the :class:`Projection` against the band
    ``[lo + eps, hi - eps]`` (one value per path sample)."""
    J = projection.sample_index
    D = projection.offset_m
    K = lo.shape[0]
    need_left = np.zeros(K)
    need_right = np.zeros(K)
    for m in range(J.shape[0]):
        k = J[m]
        a = (lo[k] + eps) - D[m]
        if a > need_left[k]:
            need_left[k] = a
        b = D[m] - (hi[k] - eps)
        if b > need_right[k]:
            need_right[k] = b
    return Needs(need_left, need_right)


@njit(cache=True)
def assign(values, s, waypoints, half_back, half_fwd):  # pragma: no cover - numba
    """Per waypoint of the :class:`Stations` ``waypoints``: the largest value of the samples (``values`` at the
    path stations ``s``) it is responsible for.

    A sample belongs to every movable waypoint whose station lies in [s - fwd, s + back] (the
    waypoints that shape the track there); a sample with none in reach belongs to the nearest movable
    waypoint before and after it (the ends of the leg it lies on).
    """
    station = waypoints.station_m
    movable = waypoints.movable
    n = station.shape[0]
    out = np.zeros(n)
    K = s.shape[0]
    for k in range(K):
        v = values[k]
        if v <= 0.0:
            continue
        sk = s[k]
        hit = False
        for i in range(n):
            if movable[i] and station[i] >= sk - half_fwd and station[i] <= sk + half_back:
                hit = True
                if v > out[i]:
                    out[i] = v
        if not hit:
            ib = -1
            ia = -1
            for i in range(n):
                if movable[i]:
                    if station[i] < sk:
                        ib = i
                    elif ia < 0:
                        ia = i
            for i in (ib, ia):
                if i >= 0 and v > out[i]:
                    out[i] = v
    return out
