"""Order spectra over an integer number of revolutions (the same functions serve simulated and
measured records)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def order_amplitudes(signal: ArrayLike, revolutions: float, orders: ArrayLike) -> np.ndarray:
    """Single-sided amplitudes of ``signal`` at shaft ``orders``.

    ``signal`` is uniformly sampled over exactly ``revolutions`` pinion revolutions (endpoint
    excluded). Each amplitude is the projection on exp(-i 2 pi k theta): exact for integer
    multiples of 1/revolutions, the DFT bins; order 0 gives the mean.
    """
    x = np.asarray(signal, dtype=float)
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    n = x.size
    if n == 0:
        raise ValueError("signal: expected at least one sample")
    theta = 2.0 * np.pi * revolutions * np.arange(n) / n  # pinion angle of each sample
    proj = np.exp(-1j * np.outer(k, theta)) @ x / n
    amp = 2.0 * np.abs(proj)
    amp[k == 0] = np.abs(proj[k == 0])
    return amp


def order_phases(signal: ArrayLike, revolutions: float, orders: ArrayLike) -> np.ndarray:
    """Phases (rad) of the sine components: signal ~ A sin(k theta + phase) at each order."""
    x = np.asarray(signal, dtype=float)
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    n = x.size
    theta = 2.0 * np.pi * revolutions * np.arange(n) / n
    proj = np.exp(-1j * np.outer(k, theta)) @ x / n
    # A sin(k th + p) = (A/2i)(e^{i(k th+p)} - ...): the positive-frequency coefficient is (A/2) e^{i(p - pi/2)}
    return np.angle(proj) + np.pi / 2.0


def order_spectrum(signal: ArrayLike, revolutions: int, max_order: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(orders, single-sided amplitudes) on the FFT grid of resolution 1/revolutions orders."""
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
