"""Peer (c): LSODA (numbalsoda, the C++ port of ODEPACK's LSODA) with a numba-compiled RHS.

numbalsoda has no rootfinding and no dense output beyond its output times, so this peer lets
LSODA's error control resolve the non-smooth points (contact entry/exit, the damping kink) and
asks for the state on a fixed output grid of `samples_per_period` points per natural period
(64: at 16 the sharp impact peaks at 1000 and 2500 rpm fell between samples and were missed by up
to 1.6e-5). DF: every output interval within 2 % of the largest sampled force is scanned (one short LSODA
run from the left sample with 9 output times), then refined by golden-section search whose
function evaluations are short LSODA runs from the left sample to the trial time. The whole
driver is one numba function calling lsoda directly (no Python in the loop).
"""
from __future__ import annotations

import math
import time

import numba as nb
import numpy as np
from numbalsoda import lsoda, lsoda_sig

from .model import P_F0, P_SIZE, P_TAU0, P_TAUREC, Params
from .numba_kernels import NJIT, accel, excitation, force_at, static_state

P_COUNT = P_SIZE  # the RHS counts its calls in this extra slot of the data vector


@nb.cfunc(lsoda_sig, cache=True)
def _rhs(t, u, du, data):
    y = nb.carray(u, (2,))
    d = nb.carray(du, (2,))
    p = nb.carray(data, (P_SIZE + 1,))
    k, b, db = excitation(t, p)
    d[0] = y[1]
    d[1] = accel(y[0], y[1], k, b, db, p)
    p[P_COUNT] += 1.0


RHS_ADDRESS = _rhs.address


@nb.njit(**NJIT)
def _force_after(funcptr, y0, ta, t, p, rtol, atol):
    if t <= ta:
        return abs(force_at(ta, y0[0], y0[1], p))
    te = np.empty(2)
    te[0] = ta
    te[1] = t
    u, ok = lsoda(funcptr, y0, te, p, rtol, atol, 1000000)
    return abs(force_at(t, u[1, 0], u[1, 1], p))


@nb.njit(**NJIT)
def run_lsoda(funcptr, p, rtol, atol, samples_per_period):
    """Transient from static equilibrium, then one revolution; returns (DF, ok)."""
    tau0 = p[P_TAU0]
    xs, vs = static_state(tau0, p)
    y0 = np.empty(2)
    y0[0] = xs
    y0[1] = vs
    te = np.empty(2)
    te[0] = tau0
    te[1] = 0.0
    u, ok = lsoda(funcptr, y0, te, p, rtol, atol, 100000000)
    if not ok:
        return -1.0, False
    y = np.empty(2)
    y[0] = u[1, 0]
    y[1] = u[1, 1]
    n = int(math.ceil(p[P_TAUREC] / (2.0 * math.pi / samples_per_period))) + 1
    t_eval = np.linspace(0.0, p[P_TAUREC], n)
    u, ok = lsoda(funcptr, y, t_eval, p, rtol, atol, 100000000)
    if not ok:
        return -1.0, False
    f = np.empty(n)
    best = 0.0
    for i in range(n):
        f[i] = abs(force_at(t_eval[i], u[i, 0], u[i, 1], p))
        best = max(best, f[i])
    bf = best
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    scan = np.empty(9)
    for i in range(n):
        if f[i] < 0.98 * best:
            continue
        i0 = max(0, i - 1)
        i1 = min(n - 1, i + 1)
        ta = t_eval[i0]
        ya = np.empty(2)
        ya[0] = u[i0, 0]
        ya[1] = u[i0, 1]
        ts = np.linspace(ta, t_eval[i1], 9)
        us, ok = lsoda(funcptr, ya, ts, p, rtol, atol, 1000000)
        jb = 0
        for j in range(9):
            scan[j] = abs(force_at(ts[j], us[j, 0], us[j, 1], p))
            if scan[j] > scan[jb]:
                jb = j
        bf = max(bf, scan[jb])
        a = ts[max(0, jb - 1)]
        b = ts[min(8, jb + 1)]
        c = b - gr * (b - a)
        d = a + gr * (b - a)
        fc = _force_after(funcptr, ya, ta, c, p, rtol, atol)
        fd = _force_after(funcptr, ya, ta, d, p, rtol, atol)
        for _ in range(80):
            if b - a <= 1e-12 * max(1.0, abs(a)):
                break
            if fc > fd:
                b = d
                d = c
                fd = fc
                c = b - gr * (b - a)
                fc = _force_after(funcptr, ya, ta, c, p, rtol, atol)
            else:
                a = c
                c = d
                fc = fd
                d = a + gr * (b - a)
                fd = _force_after(funcptr, ya, ta, d, p, rtol, atol)
        bf = max(bf, fc, fd)
    return bf / p[P_F0], True


def simulate(params: Params, rtol: float, atol: float | None = None, samples_per_period: float = 64.0) -> dict:
    atol = rtol * 1e-2 if atol is None else atol
    data = np.concatenate((params.array, [0.0]))
    t = time.perf_counter()
    df, ok = run_lsoda(RHS_ADDRESS, data, float(rtol), float(atol), float(samples_per_period))
    wall = time.perf_counter() - t
    return dict(df=float(df) if ok else float("nan"), ok=bool(ok), rhs_evals=int(data[P_COUNT]), wall_s=wall,
                setting=f"rtol {rtol:.0e}, atol {atol:.0e}")


def warm_up() -> None:
    from .model import make_params
    simulate(make_params(3000.0, 5000.0), 1e-4)
