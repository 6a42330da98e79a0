"""Measured data: measurement sets (manifest and CSV records, DTE or encoder angles), the encoder
toolbox (quadrature decoding, edge timestamps to angle), static TE from slow-roll records."""
from .measurement import (AngleRecord, MeasurementPoint, MeasurementSet, read_measurement, write_angle_set,
                          write_measurement)

__all__ = ["AngleRecord", "MeasurementPoint", "MeasurementSet", "read_measurement", "write_angle_set",
           "write_measurement"]
