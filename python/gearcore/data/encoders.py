"""Shaft encoders: x4 quadrature decoding, counts to angle, and edge timestamps to angle (the
elapsed-time method of transmission-error rigs).

An incremental encoder of ``lines`` lines gives two square waves A and B in quadrature; decoding
every edge of both (x4) gives ``counts_per_rev = 4·lines`` counts per revolution, one angle step
q = 2π/counts_per_rev. Conventions used throughout:

- counting: the count rises by one when A leads B (Gray sequence (A,B) = 00 → 10 → 11 → 01 → 00);
- angle of a count: the edge that makes the counter read c lies at angle c·q (so a latched count c
  means the angle is in [c·q, (c+1)·q) while turning forward). A transition between counts a and b
  = a ± 1 is the edge at max(a, b)·q;
- the elapsed-time method: the angle at every edge is known exactly (k·q); only *when* it was
  reached is measured, by a timer of finite resolution. The angle between edges is interpolated
  linearly in time, so the error is that of the edge times: |error| ≲ ω·δt, ω the shaft speed
  (rad/s) and δt the timestamp error (half the timer resolution when timestamps are taken at the
  middle of the timer tick, see :func:`ticks_to_times`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

#: count change for (previous state, new state), state = 2·A + B; None marks an illegal transition
_STEP = np.zeros((4, 4), dtype=np.int64)
_ILLEGAL = np.zeros((4, 4), dtype=bool)
for _a, _b in ((0, 2), (2, 3), (3, 1), (1, 0)):  # A leads B: forward
    _STEP[_a, _b], _STEP[_b, _a] = 1, -1
for _a, _b in ((0, 3), (3, 0), (1, 2), (2, 1)):  # both channels changed between two samples
    _ILLEGAL[_a, _b] = True


@dataclass(eq=False)
class QuadratureCounts:
    """x4-decoded counts of sampled A/B channels.

    ``counts[i]`` is the count at sample i (0 at the first sample). An *illegal* transition is one
    where both channels changed between two samples: the encoder moved two counts (or more)
    within one sample period, and the direction is unknown, so the decoder cannot count them; each
    such transition loses two counts (``lost_counts``) and the angle after it is off by that much.
    """

    counts: np.ndarray            #: int64 count per sample
    illegal_transitions: int      #: number of both-channels-changed transitions
    illegal_indices: np.ndarray   #: sample indices at which they were seen (the later sample)

    @property
    def lost_counts(self) -> int:
        """Counts the decoder could not count: 2 per illegal transition (at least)."""
        return 2 * self.illegal_transitions


def _levels(x: ArrayLike, name: str, threshold: float | None, where: str | None,
            location: Callable[[int], str]) -> np.ndarray:
    def bad_value(i: int, v: float, expected: str) -> ValueError:
        if where is None:
            return ValueError(f"{name}, sample {i}: value {v!r}; expected {expected}")
        return ValueError(f"{where}{location(i)}: {name} = {v!r}; expected {expected}")

    v = np.asarray(x)
    if v.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D record of channel samples, got shape {v.shape}")
    if threshold is None:
        if v.dtype == bool:
            return v.astype(np.int64)
        f = np.asarray(v, dtype=float)
        bad = np.flatnonzero((f != 0.0) & (f != 1.0))
        if bad.size:
            raise bad_value(int(bad[0]), float(f[bad[0]]), "logic levels 0 or 1 (or give a threshold for analog "
                                                           "samples)")
        return f.astype(np.int64)
    f = np.asarray(v, dtype=float)
    bad = np.flatnonzero(~np.isfinite(f))
    if bad.size:
        raise bad_value(int(bad[0]), float(f[bad[0]]), "a finite number")
    return (f > threshold).astype(np.int64)


def _sample_location(i: int) -> str:
    return f", sample {i}"


def decode_quadrature(a: ArrayLike, b: ArrayLike, threshold: float | None = None, *, where: str | None = None,
                      names: tuple[str, str] = ("A", "B"),
                      location: Callable[[int], str] = _sample_location) -> QuadratureCounts:
    """x4 decoding of sampled quadrature channels A and B (logic levels 0/1, or analog samples
    compared with ``threshold``). Returns counts per sample, starting at 0, forward when A leads
    B, and the illegal transitions (both channels changed between two samples: lost counts).

    ``a``, ``b``: the A and B samples, one per sample instant: logic levels 0/1 (dimensionless)
    or, with ``threshold``, analog samples in the acquisition's own unit (e.g. volts).
    ``threshold``: the logic threshold (a sample above it reads 1), in the unit of ``a`` and
    ``b``: volts for a voltage record, dimensionless for normalised samples; None: they are 0/1.
    Errors name the channel (``names``) and the sample; with ``where`` (a file) they read
    "<where><location(i)>: <name> = <value>; expected ...", ``location`` mapping the index i of
    a sample (0 for the first sample) to that location text."""
    la = _levels(a, names[0], threshold, where, location)
    lb = _levels(b, names[1], threshold, where, location)
    if la.size != lb.size:
        raise ValueError(f"A and B: expected records of equal length, got {la.size} and {lb.size} samples")
    if la.size < 2:
        raise ValueError(f"A/B: {la.size} sample(s); expected at least 2")
    state = 2 * la + lb
    prev, new = state[:-1], state[1:]
    steps = _STEP[prev, new]
    illegal = np.flatnonzero(_ILLEGAL[prev, new]) + 1
    counts = np.concatenate([[0], np.cumsum(steps)])
    return QuadratureCounts(counts=counts, illegal_transitions=int(illegal.size), illegal_indices=illegal)


def counts_to_angle(counts: ArrayLike, counts_per_rev: float) -> np.ndarray:
    """Angle (rad) of counts: 2π·counts/counts_per_rev.

    ``counts``: encoder counts (counts, x4-decoded, as :func:`decode_quadrature` gives them)."""
    if not (isinstance(counts_per_rev, (int, float, np.integer, np.floating)) and math.isfinite(counts_per_rev)
            and counts_per_rev > 0):
        raise ValueError(f"counts_per_rev = {counts_per_rev!r}: expected a number of counts per revolution > 0")
    return 2.0 * np.pi * np.asarray(counts, dtype=float) / float(counts_per_rev)


def ticks_to_times(ticks: ArrayLike, resolution_s: float) -> np.ndarray:
    """Edge timestamps in timer ticks to s, at the middle of each tick: (tick + ½)·resolution.

    A timer that latches its counter at an edge reports the last tick before the edge; the middle
    of the tick halves the worst time error to ±resolution/2."""
    if not (math.isfinite(resolution_s) and resolution_s > 0):
        raise ValueError(f"timer resolution = {resolution_s!r}: expected a tick length > 0 s")
    return (np.asarray(ticks, dtype=float) + 0.5) * resolution_s


@dataclass(eq=False)
class EdgeAngle:
    """An angle interpolated from edges, at the requested times."""

    angle_rad: np.ndarray     #: angle at each requested time, rad
    error_bound_rad: float    #: first-order bound of the error due to the edge-time error, rad
    edges: int                #: number of edges used


def edges_to_angle(edge_times_s: ArrayLike, t: ArrayLike, counts_per_rev: float, levels: ArrayLike | None = None,
                   time_error_s: float = 0.0, monotone: bool = False) -> EdgeAngle:
    """The elapsed-time method: the angle at edge k is levels[k]·q exactly (q = 2π/counts_per_rev;
    ``levels``: the count each edge reaches, in counts, default 1, 2, 3, … for edges of a shaft
    turning forward), the angle at the times ``t`` (s, the clock of ``edge_times_s``) is
    interpolated linearly between the edges (and extrapolated with the speed of the first or last
    edge interval outside them).

    ``time_error_s`` is the largest error of an edge time (half the timer resolution with
    :func:`ticks_to_times`, half the sample period for edges found in sampled signals); the
    returned bound is max over the edge intervals used of q·δt/(Δt − 2δt), the angle error of a
    line through two points each displaced by up to δt in time (the curvature of the true angle
    between two edges adds (Δω·Δt)/8 at most, negligible unless the speed changes within an edge
    interval). ``monotone``: keep only edges that reach a new highest level (a shaft dithering
    back across an edge then adds at most one count of error, and the angle never decreases).
    """
    te = np.asarray(edge_times_s, dtype=float)
    tt = np.asarray(t, dtype=float)
    if te.ndim != 1 or tt.ndim != 1:
        raise ValueError("edge times and t: expected 1-D arrays")
    lv = np.arange(1, te.size + 1, dtype=float) if levels is None else np.asarray(levels, dtype=float)
    if lv.shape != te.shape:
        raise ValueError(f"levels: expected one level per edge ({te.size}), got {lv.size}")
    for name, arr in (("edge time", te), ("level", lv), ("t", tt)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"{name} {int(bad[0])}: {float(arr[bad[0]])!r}; expected a finite number")
    if not (math.isfinite(time_error_s) and time_error_s >= 0):
        raise ValueError(f"time_error_s = {time_error_s!r}: expected a number >= 0 s")
    if monotone and te.size:
        keep = np.concatenate([[True], lv[1:] > np.maximum.accumulate(lv)[:-1]])
        te, lv = te[keep], lv[keep]
    if te.size < 2:
        raise ValueError(f"{te.size} edge(s): expected at least 2 (the encoder must move)")
    bad = np.flatnonzero(np.diff(te) <= 0)
    if bad.size:
        raise ValueError(f"edge {int(bad[0]) + 1}: time {float(te[bad[0] + 1])!r} s is not after the previous edge's "
                         f"{float(te[bad[0]])!r} s; expected increasing edge times")
    q = 2.0 * np.pi / float(counts_per_rev)
    ang = lv * q
    out = np.interp(tt, te, ang)
    lo, hi = tt < te[0], tt > te[-1]
    out[lo] = ang[0] + (tt[lo] - te[0]) * (ang[1] - ang[0]) / (te[1] - te[0])
    out[hi] = ang[-1] + (tt[hi] - te[-1]) * (ang[-1] - ang[-2]) / (te[-1] - te[-2])
    dt = np.diff(te)
    step = np.abs(np.diff(ang))
    span = np.searchsorted(te, [tt.min(), tt.max()]) if tt.size else np.array([1, 1])
    i0, i1 = max(int(span[0]) - 1, 0), min(int(span[1]), dt.size)
    sel = slice(i0, max(i1, i0 + 1))
    denom = dt[sel] - 2.0 * time_error_s
    bound = math.inf if np.any(denom <= 0) else float(np.max(step[sel] * time_error_s / denom))
    return EdgeAngle(angle_rad=out, error_bound_rad=bound, edges=int(te.size))


def edges_from_counts(t: ArrayLike, counts: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Edges of a counter latched at the times ``t`` (s) reading ``counts`` (encoder counts, one
    per latch time; rounded to integers): for every change of the count between two
    samples, the edges it crossed (levels) spread evenly over that interval (one edge: at its
    middle). Returns (edge times s, levels). Each edge time is off by less than the latch period
    (half of it for isolated edges)."""
    tt = np.asarray(t, dtype=float)
    c = np.rint(np.asarray(counts, dtype=float)).astype(np.int64)
    d = np.diff(c)
    idx = np.flatnonzero(d)
    n_edges = np.abs(d[idx])
    total = int(n_edges.sum())
    rep = np.repeat(idx, n_edges)                                      # interval of each edge
    j = np.arange(total) - np.repeat(np.cumsum(n_edges) - n_edges, n_edges)  # edge number within it
    sign = np.sign(d[rep])
    # forward from c: levels c+1 … c+d; backward from c: c, c−1, … (the edge at max(a, b))
    levels = np.where(sign > 0, c[rep] + 1 + j, c[rep] - j)
    frac = (j + 0.5) / np.repeat(n_edges, n_edges)
    times = tt[rep] + frac * (tt[rep + 1] - tt[rep])
    return times, levels.astype(float)


#: above this many counts per latch period (median) the counts are taken as they are, at the middle
#: of each count, instead of interpolating between edges (dimensionless)
MAX_INTERPOLATED_COUNTS_PER_SAMPLE = 4.0


def angle_from_counts(t: ArrayLike, counts: ArrayLike, counts_per_rev: float, monotone: bool = False) -> EdgeAngle:
    """Angle (rad) at the times ``t`` of a counter latched at those times (or of decoded A/B
    samples): the count changes give the edges (:func:`edges_from_counts`), the elapsed-time
    method interpolates between them (:func:`edges_to_angle`, time error half a latch period for
    isolated edges). Much closer to the true angle than the staircase counts·q when the shaft
    moves less than a few counts per sample; above MAX_INTERPOLATED_COUNTS_PER_SAMPLE counts per
    sample the angle is the middle of each count, (count + 1/2)·q (q = 2π/``counts_per_rev``), within
    half a count of the truncated angle."""
    tt = np.asarray(t, dtype=float)
    c = np.asarray(counts, dtype=float)
    moved = np.abs(np.diff(c))
    if moved.size and float(np.median(moved)) > MAX_INTERPOLATED_COUNTS_PER_SAMPLE:
        # many edges in every latch period: spreading them over it is a linear interpolation that
        # knows no more than the count (within one count either way), and a fine encoder has
        # millions of them a revolution (2^24 counts); the truncated count's middle is as good
        q = 2.0 * np.pi / float(counts_per_rev)
        level = np.maximum.accumulate(c) if monotone else c
        return EdgeAngle(angle_rad=(level + 0.5) * q, error_bound_rad=0.5 * q, edges=int(moved.sum()))
    times, levels = edges_from_counts(tt, c)
    step = float(np.median(np.diff(tt))) if tt.size > 1 else 0.0
    return edges_to_angle(times, tt, counts_per_rev, levels=levels, time_error_s=0.5 * step, monotone=monotone)


__all__ = ["EdgeAngle", "QuadratureCounts", "angle_from_counts", "counts_to_angle", "decode_quadrature",
           "edges_from_counts", "edges_to_angle", "ticks_to_times"]
