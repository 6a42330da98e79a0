"""Order spectra over an integer number of revolutions (the same functions serve simulated and
measured records)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def order_amplitudes(signal: ArrayLike, revolutions: float, orders: ArrayLike) -> np.ndarray:
    """Single-sided amplitudes of ``signal`` at shaft ``orders``.

    ``signal`` is uniformly sampled over exactly ``revolutions`` pinion revolutions (endpoint
    excluded). Each amplitude is the projection on exp(-i 2 pi k theta): exact for integer
    multiples of 1/revolutions, the DFT bins; order 0 gives the mean. ``orders``: the k, in
    pinion orders (cycles per revolution of the shaft ``revolutions`` counts).
    """
    x = np.asarray(signal, dtype=float)
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    n = x.size
    if n == 0:
        raise ValueError("signal: expected at least one sample")
    bins = k * revolutions
    if np.all(bins == np.round(bins)) and np.all(np.abs(bins) <= n // 2):
        # every order a DFT bin: the same projection by one FFT (the sweep asks ~200 orders per point)
        proj = np.fft.rfft(x)[np.abs(bins).astype(np.intp)] / n
    else:
        theta = 2.0 * np.pi * revolutions * np.arange(n) / n  # pinion angle of each sample
        proj = np.exp(-1j * np.outer(k, theta)) @ x / n
    amp = 2.0 * np.abs(proj)
    amp[k == 0] = np.abs(proj[k == 0])
    return amp


def order_phases(signal: ArrayLike, revolutions: float, orders: ArrayLike) -> np.ndarray:
    """Phases (rad) of the sine components: signal ~ A sin(k theta + phase) at each order.

    ``signal`` is uniformly sampled over exactly ``revolutions`` pinion revolutions (endpoint
    excluded); ``orders``: the k, in pinion orders (cycles per revolution).
    """
    x = np.asarray(signal, dtype=float)
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    n = x.size
    theta = 2.0 * np.pi * revolutions * np.arange(n) / n
    proj = np.exp(-1j * np.outer(k, theta)) @ x / n
    # A sin(k th + p) = (A/2i)(e^{i(k th+p)} - ...): the positive-frequency coefficient is (A/2) e^{i(p - pi/2)}
    return np.angle(proj) + np.pi / 2.0


def order_spectrum(signal: ArrayLike, revolutions: int, max_order: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(orders, single-sided amplitudes) on the FFT grid of resolution 1/revolutions orders.

    ``signal``: samples uniform in angle over exactly ``revolutions`` whole revolutions (endpoint
    excluded), in any unit (rad for a DTE; the amplitudes come out in it); ``max_order``: the
    highest line kept, in orders of that shaft (None: all).
    """
    x = np.asarray(signal, dtype=float)
    n = x.size
    spec = np.fft.rfft(x) / n
    amp = 2.0 * np.abs(spec)
    amp[0] = np.abs(spec[0])
    if n % 2 == 0:
        amp[-1] = np.abs(spec[-1])
    orders = np.arange(spec.size) / revolutions
    if max_order is not None:
        keep = orders <= max_order
        orders, amp = orders[keep], amp[keep]
    return orders, amp


def order_coefficients(signal: ArrayLike, angle_rad: ArrayLike, orders: ArrayLike) -> np.ndarray:
    """Complex amplitudes c_k with signal ≈ Re(c_k e^{i k θ}) at (any, also fractional) orders,
    by projection on the samples' own pinion angles θ: exact for whole revolutions, a leakage-
    affected estimate otherwise. The one order projection of the package."""
    x = np.asarray(signal, dtype=float)
    th = np.asarray(angle_rad, dtype=float)
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    return 2.0 * (np.exp(-1j * np.outer(k, th)) @ x) / x.size


def fractional_shift(x: ArrayLike, delay_samples: float, taps: int = 64) -> tuple[np.ndarray, slice]:
    """x(n + delay) by a Kaiser-windowed sinc interpolator (exact to ~1e-6 below 0.4 of the sample
    rate). ``delay_samples``: the delay, in samples (fractional allowed); ``taps``: the number of
    filter coefficients. Returns the shifted samples and the slice of n where the filter had full support (the
    other samples are zero)."""
    x = np.asarray(x, dtype=float)
    whole = int(np.floor(delay_samples))
    frac = float(delay_samples - whole)
    half = taps // 2
    j = np.arange(-half + 1, half + 1)
    h = np.sinc(j - frac) * np.kaiser(taps, 9.0)
    h /= h.sum()
    # y[n] = sum_j h[j] x[n + whole + j]
    full = np.correlate(x, h, mode="valid")  # full[m] = sum_i h[i] x[m + i], i = 0..taps-1 <-> j = i - half + 1
    out = np.zeros_like(x)
    start = max(0, half - 1 - whole)
    stop = min(x.size, x.size - whole - half)
    if stop > start:
        out[start:stop] = full[start + whole - half + 1: stop + whole - half + 1]
    return out, slice(start, max(start, stop))
