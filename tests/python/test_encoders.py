"""The encoder toolbox (gearcore.data.encoders): x4 decoding, illegal transitions, the
elapsed-time method and its timer-resolution bound, against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from gearcore.data import encoders as enc

CPR = 4000
Q = 2 * math.pi / CPR
GRAY = np.array([0b00, 0b10, 0b11, 0b01])  # (A, B) for count mod 4, A leading B = forward


def trajectory(t, w=8.8, a=0.02, big_w=3.0):
    """θ(t) = w t + a sin(W t): monotone (a W < w), speed varies by ±a W / w = ±0.7 %."""
    return w * t + a * np.sin(big_w * t)


def channels(counts):
    s = GRAY[np.mod(counts, 4)]
    return s >> 1, s & 1


def test_decode_recovers_the_angle_to_one_count():
    fs = 50_000.0
    t = np.arange(int(2.0 * fs)) / fs
    theta = trajectory(t)
    true_counts = np.floor(theta / Q).astype(np.int64)
    a, b = channels(true_counts)
    dec = enc.decode_quadrature(a, b)
    assert dec.illegal_transitions == 0 and dec.lost_counts == 0
    np.testing.assert_array_equal(dec.counts, true_counts - true_counts[0])      # exact, every sample
    offset = true_counts[0] * Q
    stair = enc.counts_to_angle(dec.counts, CPR) + offset
    interp = enc.angle_from_counts(t, dec.counts, CPR).angle_rad + offset
    err_stair, err_interp = stair - theta, interp - theta
    assert np.max(np.abs(err_interp)) <= Q                 # the angle back to ±1 count
    assert -Q < err_stair.min() and err_stair.max() <= 0   # the staircase: floor, within one count
    # the elapsed-time interpolation is far closer than the staircase (bias q/2, rms q/sqrt(12) about it)
    assert np.sqrt(np.mean(err_interp**2)) < 0.1 * np.sqrt(np.mean(err_stair**2))


def test_decode_backward_and_analog_levels():
    counts = -np.arange(40)                       # turning backward, one count per sample
    a, b = channels(counts)
    assert enc.decode_quadrature(a, b).counts[-1] == -39
    rng = np.random.default_rng(3)
    counts = np.arange(0, 60)
    a, b = channels(counts)
    va = 5.0 * a + rng.normal(0, 0.3, a.size)     # analog samples of 0/5 V channels
    vb = 5.0 * b + rng.normal(0, 0.3, b.size)
    np.testing.assert_array_equal(enc.decode_quadrature(va, vb, threshold=2.5).counts, counts)


def test_illegal_transitions_are_counted_as_lost_counts():
    n = 400
    counts = np.arange(n)                         # one count per sample
    drop = np.array([50, 120, 121 + 3, 300, 377])  # a sample lost: both channels change at once
    kept = np.delete(counts, drop)
    a, b = channels(kept)
    dec = enc.decode_quadrature(a, b)
    assert dec.illegal_transitions == drop.size
    assert dec.lost_counts == 2 * drop.size
    assert dec.counts[-1] == (n - 1) - 2 * drop.size
    np.testing.assert_array_equal(dec.illegal_indices, drop - np.arange(drop.size))


def test_bad_channels_are_named():
    with pytest.raises(ValueError, match=r"A, sample 2: value 2\.0; expected logic levels 0 or 1"):
        enc.decode_quadrature([0, 1, 2], [0, 0, 1])
    with pytest.raises(ValueError, match=r"equal length, got 3 and 2"):
        enc.decode_quadrature([0, 1, 1], [0, 0])
    with pytest.raises(ValueError, match=r"B, sample 1: value nan"):
        enc.decode_quadrature([0.0, 1.0], [0.0, math.nan], threshold=0.5)
    with pytest.raises(ValueError, match=r"counts_per_rev = 0"):
        enc.counts_to_angle([1, 2], 0)
    with pytest.raises(ValueError, match=r"edge 2: time .* not after"):
        enc.edges_to_angle([0.0, 0.2, 0.1], [0.05], CPR)


def _edge_times(levels, lo, hi):
    return np.array([brentq(lambda s: trajectory(s) - k * Q, lo, hi, xtol=1e-15) for k in levels])


def test_elapsed_time_method_meets_its_timer_resolution_bound():
    levels = np.arange(1, 1400)                   # edges at angles k q: about 2.2 rad, 0.25 s
    exact = _edge_times(levels, 0.0, 1.0)
    t = np.linspace(exact[0], exact[-1], 3001)
    theta = trajectory(t)
    # exact edge times: only the curvature error remains, |θ''| Δt² / 8 at most (closed form)
    res0 = enc.edges_to_angle(exact, t, CPR, levels=levels)
    curv = 0.02 * 3.0**2 * np.max(np.diff(exact)) ** 2 / 8.0
    assert np.max(np.abs(res0.angle_rad - theta)) <= curv * 1.001
    for resolution in (1e-6, 4e-6):
        ticks = np.floor(exact / resolution)      # a timer latching its counter at each edge
        times = enc.ticks_to_times(ticks, resolution)
        out = enc.edges_to_angle(times, t, CPR, levels=levels, time_error_s=resolution / 2)
        err = np.max(np.abs(out.angle_rad - theta))
        w_max = 8.8 + 0.02 * 3.0
        dt_min = np.min(np.diff(exact))
        assert out.error_bound_rad == pytest.approx(Q * (resolution / 2) / (dt_min - resolution), rel=0.05)
        assert out.error_bound_rad == pytest.approx(w_max * resolution / 2, rel=0.3)
        assert err <= out.error_bound_rad + curv   # the bound holds ...
        assert err >= 0.3 * out.error_bound_rad    # ... and is not loose


def test_edges_from_counts_spread_edges_and_monotone_tracking():
    t = np.arange(6) * 1e-3
    times, levels = enc.edges_from_counts(t, [0, 1, 0, 1, 4, 4])
    np.testing.assert_allclose(times * 1e3, [0.5, 1.5, 2.5, 3 + 1 / 6, 3.5, 3 + 5 / 6], atol=1e-12)
    np.testing.assert_array_equal(levels, [1, 1, 1, 2, 3, 4])   # up to 1, back across 1, up across 1..4
    both = enc.edges_to_angle(times, t, CPR, levels=levels)
    mono = enc.edges_to_angle(times, t, CPR, levels=levels, monotone=True)
    assert mono.edges == 4 and both.edges == 6
    assert np.all(np.diff(mono.angle_rad) >= 0)
