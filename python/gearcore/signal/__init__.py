"""Signal processing of DTE records: order spectra and projections, order tracking on the pinion
angle, synchronous averages, a noise floor per band, sinusoids by least squares. One
implementation of each idea, used by simulate, data and diagnosis."""
from .angle import (NonsynchronousResidual, SynchronousAverage, default_samples_per_rev, nonsynchronous_residual,
                    order_spectrum_of, resample_to_angle, synchronous_average)
from .noise import NoiseFloor, noise_floor
from .orders import fractional_shift, order_amplitudes, order_coefficients, order_phases, order_spectrum
from .sinusoid import fundamental, line_fit, strongest_frequency

__all__ = [
    "NoiseFloor", "NonsynchronousResidual", "SynchronousAverage", "default_samples_per_rev", "fractional_shift",
    "fundamental", "line_fit", "noise_floor", "nonsynchronous_residual", "order_amplitudes", "order_coefficients",
    "order_phases", "order_spectrum", "order_spectrum_of", "resample_to_angle", "strongest_frequency",
    "synchronous_average",
]
