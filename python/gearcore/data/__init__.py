"""Measured data: measurement sets (manifest and CSV records), static TE from slow-roll records."""
from .measurement import MeasurementPoint, MeasurementSet, read_measurement, write_measurement

__all__ = ["MeasurementPoint", "MeasurementSet", "read_measurement", "write_measurement"]
