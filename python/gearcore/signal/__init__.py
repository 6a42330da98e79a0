"""Signal processing of DTE records: order spectra, order tracking on the pinion angle (nominal,
a speed profile, or the measured angle of an encoder set), synchronous averages. One
implementation of each idea, used by simulate, data and diagnosis."""
from .angle import (NonsynchronousResidual, OrderSpectrum, SynchronousAverage, default_samples_per_rev,
                    dte_order_spectrum, gear_orders, nonsynchronous_residual, order_spectrum_of, pair_revolutions,
                    resample_to_angle, synchronous_average)
from .orders import order_amplitudes, order_phases, order_spectrum

__all__ = [
    "NonsynchronousResidual", "OrderSpectrum", "SynchronousAverage", "default_samples_per_rev",
    "dte_order_spectrum", "gear_orders", "nonsynchronous_residual", "order_amplitudes", "order_phases",
    "order_spectrum", "order_spectrum_of", "pair_revolutions", "resample_to_angle", "synchronous_average",
]
