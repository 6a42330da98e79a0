"""Peer (b): a numba-compiled fixed-step classical RK4 — what a performance-minded user writes.

Fixed step h = 2 pi / steps_per_period in tau (steps_per_period steps per undamped natural
period). With `locate_events` (the default) a step across a contact boundary (x = +-b) or, in
contact, across a sign change of the penetration rate (the Hunt–Crossley kink) is cut at the
crossing, found by Illinois iteration on the RK4 step length, and the march goes on with full
steps from there; without it RK4 steps blindly through the non-smooth points. The excitation
is evaluated once per distinct instant (t, t + h/2, t + h) and reused by the stages.
DF: the step ends of the record are kept; the force maximum is refined with golden-section
search on the cubic Hermite interpolant (x, x', x'') of every step within 1 % of the largest.
"""
from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

from .model import P_F0, P_TAU0, P_TAUREC, Params
from .numba_kernels import NJIT, accel, df_from_steps, excitation, static_state


@nb.njit(**NJIT)
def _rk4(t, x, v, a, h, p):
    """One RK4 step from (t, x, v) with a = x''(t) known; returns x, v and the excitation at t + h."""
    hh = 0.5 * h
    km, bm, dbm = excitation(t + hh, p)
    x2 = x + hh * v
    v2 = v + hh * a
    a2 = accel(x2, v2, km, bm, dbm, p)
    x3 = x + hh * v2
    v3 = v + hh * a2
    a3 = accel(x3, v3, km, bm, dbm, p)
    k1, b1, db1 = excitation(t + h, p)
    x4 = x + h * v3
    v4 = v + h * a3
    a4 = accel(x4, v4, k1, b1, db1, p)
    xn = x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    vn = v + h / 6.0 * (a + 2.0 * a2 + 2.0 * a3 + a4)
    return xn, vn, k1, b1, db1


@nb.njit(**NJIT)
def _g(i, x, v, b, db):
    if i == 0:
        return x - b
    if i == 1:
        return x + b
    if i == 2:
        return v - db
    return v + db


@nb.njit(**NJIT)
def _sgn(g):
    return 1.0 if g > 0.0 else -1.0


@nb.njit(**NJIT)
def _locate(i, t, x, v, a, h, g_start_sign, g_start, p):
    """Illinois iteration for the crossing of event i inside the step (0, h]; returns the step
    length that ends just past the crossing, the state there and the RK4 steps taken."""
    lo, hi = 0.0, h
    # the side before the crossing is the remembered sign (the value may sit on 0 after an event)
    flo = g_start if _sgn(g_start) == g_start_sign else g_start_sign * 1e-300
    xh, vh, kh, bh, dbh = _rk4(t, x, v, a, h, p)
    fhi = _g(i, xh, vh, bh, dbh)
    side = 0
    it = 1
    for _ in range(60):
        if hi - lo <= 1e-14 * h:
            break
        s = hi - fhi * (hi - lo) / (fhi - flo) if fhi != flo else 0.5 * (lo + hi)
        if not (lo < s < hi):
            s = 0.5 * (lo + hi)
        xs, vs, ks, bs, dbs = _rk4(t, x, v, a, s, p)
        it += 1
        fs = _g(i, xs, vs, bs, dbs)
        if _sgn(fs) == g_start_sign:
            lo, flo = s, fs
            if side == -1:
                fhi *= 0.5
            side = -1
        else:
            hi, fhi = s, fs
            xh, vh, kh, bh, dbh = xs, vs, ks, bs, dbs
            if side == 1:
                flo *= 0.5
            side = 1
        if abs(fs) < 1e-15:
            break
    return hi, xh, vh, kh, bh, dbh, it


@nb.njit(**NJIT)
def run_rk4(p, steps_per_period, locate_events, wall_limit_steps):
    """Transient from static equilibrium, then one revolution. Returns
    (DF, steps, rhs evaluations, events located, done) with done = False when stopped early at
    wall_limit_steps steps."""
    h = 2.0 * math.pi / steps_per_period
    tau = p[P_TAU0]
    x, v = static_state(tau, p)
    k, b, db = excitation(tau, p)
    a = accel(x, v, k, b, db, p)
    nrhs = 1
    steps = 0
    nev = 0
    tracked = 1 if x - b > 0.0 else (2 if -x - b > 0.0 else 0)
    sg = np.empty(4)
    for i in range(4):
        sg[i] = _sgn(_g(i, x, v, b, db))
    cap = int(p[P_TAUREC] / h) + 1024
    ts = np.empty(cap)
    xs = np.empty(cap)
    vs = np.empty(cap)
    acs = np.empty(cap)
    n = 0
    for phase in range(2):
        t_end = 0.0 if phase == 0 else p[P_TAUREC]
        if phase == 1:
            ts[0] = tau
            xs[0] = x
            vs[0] = v
            acs[0] = a
            n = 1
        while tau < t_end:
            hs = h
            if t_end - tau < 1.5 * h:  # land on t_end without a sliver step
                hs = t_end - tau if t_end - tau <= h else 0.5 * (t_end - tau)
            xn, vn, kn, bn, dbn = _rk4(tau, x, v, a, hs, p)
            nrhs += 3
            hit = -1
            if locate_events:
                best_s = hs
                for i in range(4):
                    if i == 2 and tracked != 1:
                        continue
                    if i == 3 and tracked != 2:
                        continue
                    if _sgn(_g(i, xn, vn, bn, dbn)) != sg[i]:
                        s, xe, ve, ke, be, dbe, it = _locate(i, tau, x, v, a, hs, sg[i], _g(i, x, v, b, db), p)
                        nrhs += 3 * it
                        if s < best_s and s > 1e-9 * h:
                            best_s = s
                            hit = i
                            xn, vn, kn, bn, dbn = xe, ve, ke, be, dbe
                if hit >= 0:
                    hs = best_s
                    nev += 1
            tau = tau + hs if hs < t_end - tau else t_end
            x, v, k, b, db = xn, vn, kn, bn, dbn
            a = accel(x, v, k, b, db, p)
            nrhs += 1
            steps += 1
            old = sg[hit] if hit >= 0 else 0.0
            for i in range(4):
                sg[i] = _sgn(_g(i, x, v, b, db))
            if hit >= 0:
                sg[hit] = -old  # just past the crossing by construction
                if hit == 0:
                    tracked = 1 if old < 0.0 else 0
                elif hit == 1:
                    tracked = 2 if old > 0.0 else 0
            else:
                tracked = 1 if x - b > 0.0 else (2 if -x - b > 0.0 else 0)
            if phase == 1:
                if n == ts.size:
                    ts = np.concatenate((ts, np.empty(ts.size)))
                    xs = np.concatenate((xs, np.empty(xs.size)))
                    vs = np.concatenate((vs, np.empty(vs.size)))
                    acs = np.concatenate((acs, np.empty(acs.size)))
                ts[n] = tau
                xs[n] = x
                vs[n] = v
                acs[n] = a
                n += 1
            if steps >= wall_limit_steps:
                return -1.0, steps, nrhs, nev, False
    fmax, tmax = df_from_steps(ts, xs, vs, acs, n, p)
    return fmax / p[P_F0], steps, nrhs, nev, True


def simulate(params: Params, steps_per_period: float, locate_events: bool = True) -> dict:
    t = time.perf_counter()
    df, steps, nrhs, nev, done = run_rk4(params.array, float(steps_per_period), bool(locate_events), 1 << 62)
    return dict(df=float(df), steps=int(steps), rhs_evals=int(nrhs), events=int(nev),
                wall_s=time.perf_counter() - t, setting=f"h = T_n/{steps_per_period:g}")


def warm_up() -> None:
    from .model import make_params
    run_rk4(make_params(3000.0, 5000.0).array, 20.0, True, 1 << 62)
