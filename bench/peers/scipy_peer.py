"""Peer (a): scipy.integrate.solve_ivp with a plain-Python RHS and event functions — what a user
writes first. Methods: DOP853, LSODA (any solve_ivp method works).

Events: while out of contact, the two contact entries (x - b rising, x + b falling); in contact
on a flank, its exit and the sign change of its penetration rate (the Hunt–Crossley kink). Every
event is terminal: solve_ivp stops there and is restarted with the new event set, so no step
straddles a non-smooth point. DF: the step ends and step midpoints (dense output) of the record
give the sampled maximum; every step within 1 % of it is scanned and refined by golden-section
search on the dense output.

`max_wall_s` guards slow settings: past it the run stops at the next segment boundary and
reports the fraction of the simulated time it covered, so the caller can extrapolate.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from .model import Params, PyModel, refine_max


def _event(fn, direction):
    def g(t, y):
        return fn(t, y)
    g.terminal = True
    g.direction = direction
    return g


def _next_kink_direction(m: PyModel, flank: int, tau: float, y) -> float:
    """Direction of the next sign change of the penetration rate; when the rate is at zero (the
    static start), from the sign of its derivative (central difference of the rate)."""
    g = m.g_rate_drive if flank == 1 else m.g_rate_back
    r = g(tau, y)
    if abs(r) > 1e-12:
        return -1.0 if r > 0 else 1.0
    dt = 1e-6
    f = m.rhs(tau, y)
    rp = g(tau + dt, [y[0] + dt * f[0], y[1] + dt * f[1]])
    rm = g(tau - dt, [y[0] - dt * f[0], y[1] - dt * f[1]])
    return -1.0 if rp - rm > 0 else 1.0


class _Events:
    """The terminal event functions of the model: contact entries and exits, penetration-rate kinks."""

    def __init__(self, m: PyModel):
        self.entry = [_event(m.g_drive, +1.0), _event(m.g_back, -1.0)]
        self.exit_drive = _event(m.g_drive, -1.0)
        self.exit_back = _event(m.g_back, +1.0)
        self.kink_drive = {d: _event(m.g_rate_drive, d) for d in (-1.0, 1.0)}
        self.kink_back = {d: _event(m.g_rate_back, d) for d in (-1.0, 1.0)}

    def active(self, m: PyModel, flank: int, kink_dir, tau: float, y):
        """The events of the next segment on `flank` (0: free flight); (events, kink direction)."""
        if flank == 0:
            return list(self.entry), kink_dir
        if kink_dir is None:
            kink_dir = _next_kink_direction(m, flank, tau, y)
        if flank == 1:
            return [self.exit_drive, self.kink_drive[kink_dir]], kink_dir
        return [self.exit_back, self.kink_back[kink_dir]], kink_dir


def _record_steps(m: PyModel, sol, candidates: list, best_sampled: float) -> float:
    """Append the record steps of one segment to candidates (sampled |force| at ends and midpoint);
    returns the largest sampled |force| so far."""
    ts = sol.t
    for i in range(ts.size - 1):
        ta, tb = ts[i], ts[i + 1]
        if tb <= ta:
            continue
        ym = sol.sol(0.5 * (ta + tb))
        fs = max(abs(m.force(ta, *sol.y[:, i])), abs(m.force(0.5 * (ta + tb), ym[0], ym[1])),
                 abs(m.force(tb, *sol.y[:, i + 1])))
        best_sampled = max(best_sampled, fs)
        candidates.append((fs, ta, tb, sol.sol))
    return best_sampled


def _after_segment(sol, flank: int, kink_dir, t_end: float):
    """State after a segment and the contact state the event that ended it leads to;
    (tau, y, flank, kink_dir, event hit)."""
    hit = next((i for i, te in enumerate(sol.t_events) if te.size), None)
    if hit is None:
        return t_end, sol.y[:, -1], flank, kink_dir, False
    tau, y = float(sol.t_events[hit][0]), sol.y_events[hit][0].copy()
    if flank == 0:
        flank, kink_dir = (1 if hit == 0 else 2), None
    elif hit == 0:
        flank, kink_dir = 0, None
    else:
        kink_dir = -kink_dir
    return tau, y, flank, kink_dir, True


def _refined_max(m: PyModel, candidates: list, best_sampled: float):
    """Golden-section refinement of every step within 1 % of the sampled maximum; (tau, |force|)."""
    keep = [(ta, tb, s) for fs, ta, tb, s in candidates if fs >= 0.99 * best_sampled]
    by_t = {}
    for ta, tb, s in keep:
        by_t[(ta, tb)] = s
    best_t, best = 0.0, -1.0
    for (ta, tb), s in by_t.items():
        t, f = refine_max(lambda t: abs(m.force(t, *s(t))), [(ta, tb)])
        if f > best:
            best_t, best = t, f
    return best_t, best


def simulate(params: Params, method: str = "DOP853", rtol: float = 1e-9, atol: float | None = None,
             max_wall_s: float | None = None) -> dict:
    atol = rtol * 1e-2 if atol is None else atol
    m = PyModel(params)
    ev = _Events(m)

    t0 = time.perf_counter()
    tau = m.tau0
    y = np.array(m.static_state(tau))
    k, b, db = m.excitation(tau)
    flank = 1 if y[0] - b > 0 else (2 if -y[0] - b > 0 else 0)
    kink_dir = None   # direction of the next kink crossing, when known from the last event
    steps = nev = segments = 0
    candidates = []   # (ta, tb, dense output) of record steps
    best_sampled = 0.0
    done = True
    t_record_end = m.tau_record
    for phase, t_end in ((0, 0.0), (1, t_record_end)):
        while tau < t_end:
            events, kink_dir = ev.active(m, flank, kink_dir, tau, y)
            sol = solve_ivp(m.rhs, (tau, t_end), y, method=method, rtol=rtol, atol=atol, events=events,
                            dense_output=(phase == 1))
            segments += 1
            if sol.status < 0:
                raise RuntimeError(f"solve_ivp {method} failed at tau = {tau}: {sol.message}")
            steps += sol.t.size - 1
            if phase == 1:
                best_sampled = _record_steps(m, sol, candidates, best_sampled)
            tau, y, flank, kink_dir, hit = _after_segment(sol, flank, kink_dir, t_end)
            nev += hit
            if max_wall_s is not None and time.perf_counter() - t0 > max_wall_s:
                done = False
                break
        if not done:
            break
    wall = time.perf_counter() - t0
    # fraction of the simulated time done (the transient counts in proportion)
    total = -m.tau0 + t_record_end
    fraction = 1.0 if done else (tau - m.tau0) / total
    df = best_t = float("nan")
    if done:
        best_t, best = _refined_max(m, candidates, best_sampled)
        df = best / m.F0
        wall = time.perf_counter() - t0
    return dict(df=df, steps=steps, rhs_evals=m.nfev, events=nev, segments=segments, wall_s=wall, done=done,
                fraction=fraction, t_max_s=best_t / params.wn, setting=f"rtol {rtol:.0e}, atol {atol:.0e}")
