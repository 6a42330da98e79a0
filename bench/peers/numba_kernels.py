"""The model of model.py as numba-compiled kernels, shared by the compiled peers.

All kernels take the packed parameter vector `p` (model.Params.array). An excitation is the
tuple (k/k0, b, db/dtau) at one instant; it is computed once per instant and reused.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .model import (P_F0, P_H0, P_HCA, P_HCP, P_HM, P_HS, P_KC, P_KS, P_N, P_OMEGA1, P_RATE, P_TESCALE, P_XI2,
                    P_Z1)

NJIT = dict(cache=True, nogil=True, error_model="numpy")


@nb.njit(**NJIT)
def excitation(tau, p):
    """(k/k0, b, db/dtau) at tau."""
    w1 = p[P_OMEGA1]
    z1 = p[P_Z1]
    th1 = w1 * tau
    thm = z1 * th1
    c1 = math.cos(th1)
    s1 = math.sin(th1)
    c2 = 2.0 * c1 * c1 - 1.0
    s2 = 2.0 * s1 * c1
    c3 = 2.0 * c1 * c2 - c1
    s3 = 2.0 * c1 * s2 - s1
    e = p[P_H0] + p[P_HS] * s1 + p[P_HS + 1] * s2 + p[P_HS + 2] * s3
    de = w1 * (p[P_HS] * c1 + 2.0 * p[P_HS + 1] * c2 + 3.0 * p[P_HS + 2] * c3)
    cm = math.cos(thm)
    sm = math.sin(thm)
    two_c = 2.0 * cm
    k = 1.0
    cprev, sprev = 1.0, 0.0
    cr, sr = cm, sm
    dem = 0.0
    for r in range(10):
        k += p[P_KC + r] * cr + p[P_KS + r] * sr
        if r < 3:
            e += p[P_HM + r] * sr
            dem += (r + 1) * p[P_HM + r] * cr
        cn = two_c * cr - cprev
        sn = two_c * sr - sprev
        cprev, sprev = cr, sr
        cr, sr = cn, sn
    de += dem * z1 * w1
    sc = p[P_TESCALE]
    return k, 1.0 + sc * e, sc * de


@nb.njit(**NJIT)
def force(x, v, k, b, db, p):
    """Contact force phi = DMF/(k0 B), signed, given the excitation (k, b, db)."""
    if x - b > 0.0:
        delta = x - b
        r = v - db
        s = 1.0
    elif -x - b > 0.0:
        delta = -x - b
        r = -v - db
        s = -1.0
    else:
        return 0.0
    n = p[P_N]
    if n == 1.0:
        el = delta
    elif n == 1.5:
        el = delta * math.sqrt(delta)
    else:
        el = delta ** n
    vm = abs(r) * p[P_RATE]
    dp = 0.0
    if vm > 0.0:
        e = 1.0 - p[P_HCA] * vm ** p[P_HCP]
        q = 2.0 * e - 1.0
        h = 6.0 * (1.0 - e) / (q * q + 3.0)
        dp = h if r > 0.0 else -h
    m = 1.0 + dp
    if m < 0.0:
        m = 0.0
    return s * k * el * m


@nb.njit(**NJIT)
def accel(x, v, k, b, db, p):
    """x'' given the excitation."""
    return p[P_F0] - p[P_XI2] * v - force(x, v, k, b, db, p)


@nb.njit(**NJIT)
def force_at(tau, x, v, p):
    k, b, db = excitation(tau, p)
    return force(x, v, k, b, db, p)


@nb.njit(**NJIT)
def static_state(tau, p):
    k, b, db = excitation(tau, p)
    return b + (p[P_F0] / k) ** (1.0 / p[P_N]), db


@nb.njit(**NJIT)
def golden_max_hermite(ta, tb, lo, hi, x0, v0, a0, x1, v1, a1, p):
    """Max of the force along the cubic Hermite interpolant of step [ta, tb] on [lo, hi]."""
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    a, b = lo, hi
    c = b - gr * (b - a)
    d = a + gr * (b - a)
    fc = hermite_force(c, ta, tb, x0, v0, a0, x1, v1, a1, p)
    fd = hermite_force(d, ta, tb, x0, v0, a0, x1, v1, a1, p)
    for _ in range(80):
        if b - a <= 1e-13 * max(1.0, abs(a)):
            break
        if fc > fd:
            b = d
            d = c
            fd = fc
            c = b - gr * (b - a)
            fc = hermite_force(c, ta, tb, x0, v0, a0, x1, v1, a1, p)
        else:
            a = c
            c = d
            fc = fd
            d = a + gr * (b - a)
            fd = hermite_force(d, ta, tb, x0, v0, a0, x1, v1, a1, p)
    if fc > fd:
        return c, fc
    return d, fd


@nb.njit(**NJIT)
def hermite_force(t, ta, tb, x0, v0, a0, x1, v1, a1, p):
    h = tb - ta
    th = (t - ta) / h
    th2 = th * th
    th3 = th2 * th
    h00 = 2.0 * th3 - 3.0 * th2 + 1.0
    h10 = th3 - 2.0 * th2 + th
    h01 = -2.0 * th3 + 3.0 * th2
    h11 = th3 - th2
    x = h00 * x0 + h10 * h * v0 + h01 * x1 + h11 * h * v1
    v = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1
    return abs(force_at(t, x, v, p))


@nb.njit(**NJIT)
def df_from_steps(ts, xs, vs, accs, n, p):
    """(DF, t of max) from stored step ends (t, x, x', x'') with cubic Hermite dense output:
    every step whose ends or midpoint come within 1 % of the largest is scanned and refined."""
    mids = np.empty(n - 1)
    ends = np.empty(n)
    best = 0.0
    for i in range(n):
        ends[i] = abs(force_at(ts[i], xs[i], vs[i], p))
        if ends[i] > best:
            best = ends[i]
    for i in range(n - 1):
        tm = 0.5 * (ts[i] + ts[i + 1])
        mids[i] = hermite_force(tm, ts[i], ts[i + 1], xs[i], vs[i], accs[i], xs[i + 1], vs[i + 1], accs[i + 1], p)
        if mids[i] > best:
            best = mids[i]
    bt = 0.0
    bf = -1.0
    for i in range(n):
        if ends[i] > bf:
            bf = ends[i]
            bt = ts[i]
    for i in range(n - 1):
        if max(ends[i], mids[i], ends[i + 1]) < 0.99 * best:
            continue
        ta, tb = ts[i], ts[i + 1]
        if tb <= ta:
            continue
        jb = 0
        fb = -1.0
        for j in range(9):
            t = ta + (tb - ta) * j / 8.0
            f = hermite_force(t, ta, tb, xs[i], vs[i], accs[i], xs[i + 1], vs[i + 1], accs[i + 1], p)
            if f > fb:
                fb = f
                jb = j
        lo = ta + (tb - ta) * max(0, jb - 1) / 8.0
        hi = ta + (tb - ta) * min(8, jb + 1) / 8.0
        t, f = golden_max_hermite(ta, tb, lo, hi, xs[i], vs[i], accs[i], xs[i + 1], vs[i + 1], accs[i + 1], p)
        if f > bf:
            bf = f
            bt = t
        if fb > bf:
            bf = fb
            bt = ta + (tb - ta) * jb / 8.0
    return bf, bt
