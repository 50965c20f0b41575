# ruff: noqa: E702, E741, SIM108, RUF046
"""Numba kernels of the as-flown simulation and of waypoint pre-compensation (untyped numba code).

:func:`fly_kernel` is the calibrated ArduPlane AUTO model of :mod:`gcsplan.flight.model` (port of the
SITL calibration's ``trackmodel``; NED internally: n = north, e = east, course clockwise from north, roll
positive right; in a steady wind ``P[19:21]`` (north, east m/s of the air mass) the course integrated is the
air-relative heading and the ground velocity adds the wind, validated against ArduPlane SITL in 5–10 m/s
winds: track RMS 0.19–0.30 m). :func:`project_track`, :func:`violations` and :func:`assign` serve
:mod:`gcsplan.asflown.precompensate`. The parameter vector ``P`` is built by
:meth:`gcsplan.flight.model.TrackingModel.kernel_vector` (its order is documented there).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_WP = 0
KIND_LOITER = 1
#: the gravity of the kinematic law is P[17]; this module has no other constants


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
def fly_kernel(kind, wn, we, p2, rad, ldir, i0, pn0, pe0, xt0, n0, e0, chi0, phi0, P, duration):
    V = P[0]; period = P[1]; zeta = P[2]; xi_gain = P[3]; wp_radius = P[4]; loit_def = P[5]
    e2t2 = P[6]; roll_lim = math.radians(P[7]); tcon = P[8]; rmax = math.radians(P[9])
    tau_r = P[10]; k_turn = P[11]; nav_dt = P[12]; dt = P[13]; delay = P[14]
    rule = int(P[15]); acc_rad = P[16]; Gv = P[17]; past_b = P[18]; wnd_n = P[19]; wnd_e = P[20]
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
    return T, N, E, C, R, NR, A, GC


@njit(cache=True)
def project_track(tx, ty, px, py, nx, ny, back, fwd):  # pragma: no cover - numba
    """Monotone nearest-sample projection of a track onto path samples: (sample index, signed offset)."""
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
    return J, D


@njit(cache=True)
def violations(J, D, lo, hi, eps, K):  # pragma: no cover - numba
    """Per sample: largest needed move to the left (+) and to the right (+) from the flown offsets."""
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
    return need_left, need_right


@njit(cache=True)
def assign(values, s, station, movable, half_back, half_fwd):  # pragma: no cover - numba
    """Per waypoint: the largest value of the samples it is responsible for.

    A sample belongs to every movable waypoint whose station lies in [s - fwd, s + back] (the
    waypoints that shape the track there); a sample with none in reach belongs to the nearest movable
    waypoint before and after it (the ends of the leg it lies on).
    """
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
