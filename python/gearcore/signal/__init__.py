"""Signal processing of DTE records: order spectra and projections, order tracking on the pinion
angle (nominal, a speed profile, or the measured angle of an encoder set), synchronous averages, a
noise floor per band, sinusoids by least squares. One implementation of each idea, used by
simulate, data and diagnosis."""
from .angle import (NonsynchronousResidual, OrderSpectrum, SynchronousAverage, default_samples_per_rev,
                    dte_order_spectrum, gear_orders, nonsynchronous_residual, order_spectrum_of, pair_revolutions,
                    resample_to_angle, synchronous_average)
from .noise import NoiseFloor, noise_floor
from .orders import fractional_shift, order_amplitudes, order_coefficients, order_phases, order_spectrum
from .sinusoid import fundamental, line_fit, strongest_frequency

__all__ = [
    "NoiseFloor", "NonsynchronousResidual", "OrderSpectrum", "SynchronousAverage", "default_samples_per_rev",
    "dte_order_spectrum", "fractional_shift", "fundamental", "gear_orders", "line_fit", "noise_floor",
    "nonsynchronous_residual", "order_amplitudes", "order_coefficients", "order_phases", "order_spectrum",
    "order_spectrum_of", "pair_revolutions", "resample_to_angle", "strongest_frequency", "synchronous_average",
]
