"""Signal processing of DTE records: order spectra, order tracking on the pinion angle,
synchronous averages. One implementation of each idea, used by simulate, data and diagnosis."""
from .angle import (NonsynchronousResidual, SynchronousAverage, default_samples_per_rev, nonsynchronous_residual,
                    order_spectrum_of, resample_to_angle, synchronous_average)
from .orders import order_amplitudes, order_phases, order_spectrum

__all__ = [
    "NonsynchronousResidual", "SynchronousAverage", "default_samples_per_rev", "nonsynchronous_residual",
    "order_amplitudes", "order_phases", "order_spectrum", "order_spectrum_of", "resample_to_angle",
    "synchronous_average",
]
