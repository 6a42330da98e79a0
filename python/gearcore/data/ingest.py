"""Raw encoder files to angle records (what ``gearcore ingest`` writes as an angles set).

Two kinds of raw file (CSV with a header row):

- sampled quadrature channels, header ``t,pinion_a,pinion_b,gear_a,gear_b``: time in s (uniform
  step), logic levels 0/1 (or analog samples with a threshold). Both encoders are x4-decoded
  (:func:`gearcore.data.encoders.decode_quadrature`; illegal transitions are counted), the angle
  is interpolated between the count changes (the elapsed-time method with the sample period as
  the timer) and resampled to the output grid;
- edge timestamps, one file per encoder, header ``t`` or ``tick`` (timer ticks, with the timer
  resolution), optionally with a ``direction`` column (+1/−1 per edge): the elapsed-time method
  itself (:func:`gearcore.data.encoders.edges_to_angle`), on a uniform output grid.

Angles are returned in counts (fractional: interpolated), the set's unit with ``counts_per_rev``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .encoders import angle_from_counts, decode_quadrature, edges_to_angle, ticks_to_times
from .records import check_time, csv_line, read_columns_csv

AB_HEADER = ("t", "pinion_a", "pinion_b", "gear_a", "gear_b")
EDGE_HEADERS = (("t",), ("t", "direction"), ("tick",), ("tick", "direction"))


@dataclass(eq=False)
class IngestedRecord:
    """Angles of both shafts on a uniform grid, in counts, with what decoding them found."""

    t: np.ndarray              #: s
    pinion_counts: np.ndarray  #: interpolated counts (fractional)
    gear_counts: np.ndarray
    illegal_transitions: tuple[int, int]   #: (pinion, gear): lost counts are twice these
    error_bound_counts: tuple[float, float]  #: first-order bound of the interpolation error, counts
    source: str

    def summary(self) -> str:
        """One line for the user."""
        lost = ", ".join(f"{name} {n} illegal transition(s) ({2 * n} counts lost)"
                         for name, n in zip(("pinion", "gear"), self.illegal_transitions))
        bound = ", ".join(f"{b:.3g}" for b in self.error_bound_counts)
        return (f"{self.source}: {self.t.size} samples at {1.0 / float(self.t[1] - self.t[0]):.6g} Hz, {lost}; "
                f"angle error bound (pinion, gear) {bound} counts")


def _grid(t0: float, t1: float, fs_hz: float, where: str) -> np.ndarray:
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"fs = {fs_hz!r}: expected an output sample rate > 0 Hz")
    n = int(math.floor((t1 - t0) * fs_hz + 1e-9)) + 1
    if n < 2:
        raise ValueError(f"{where}: the edges span {t1 - t0:.6g} s, less than one output step at {fs_hz:g} Hz")
    return t0 + np.arange(n) / fs_hz


def read_ab_samples(path: str | Path, counts_per_rev: tuple[float, float], fs_hz: float | None = None,
                    threshold: float | None = None) -> IngestedRecord:
    """Decode a file of sampled A/B channels of both encoders (see the module docstring); the
    output grid is the file's own samples, or a uniform grid at ``fs_hz`` over the same span."""
    path = Path(path)
    _, data = read_columns_csv(path, [AB_HEADER])
    t, step = check_time(data[:, 0], str(path), csv_line)
    out_t = t if fs_hz is None else _grid(float(t[0]), float(t[-1]), fs_hz, str(path))
    counts, illegal, bounds = [], [], []
    for k, (name, cpr) in enumerate(zip(("pinion", "gear"), counts_per_rev)):
        a, b = data[:, 1 + 2 * k], data[:, 2 + 2 * k]
        dec = decode_quadrature(a, b, threshold, where=str(path), names=(f"{name}_a", f"{name}_b"), location=csv_line)
        moving = angle_from_counts(t, dec.counts, cpr)
        counts.append(np.interp(out_t, t, moving.angle_rad) * cpr / (2.0 * np.pi))
        illegal.append(dec.illegal_transitions)
        bounds.append(moving.error_bound_rad * cpr / (2.0 * np.pi))
    return IngestedRecord(out_t, counts[0], counts[1], (illegal[0], illegal[1]), (bounds[0], bounds[1]), str(path))


def _read_edges(path: Path, timer_resolution_s: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(edge times s, levels) of an edge-timestamp file."""
    header, data = read_columns_csv(path, EDGE_HEADERS)
    if header[0] == "tick":
        if timer_resolution_s is None:
            raise ValueError(f"{path}, line 1: timestamps in timer ticks; expected the timer resolution "
                             f"(--timer-resolution) to turn them into seconds")
        times = ticks_to_times(data[:, 0], timer_resolution_s)
    else:
        times = data[:, 0]
    bad = np.flatnonzero(np.diff(times) <= 0)
    if bad.size:
        r = int(bad[0]) + 1
        raise ValueError(f"{path}{csv_line(r)}: {header[0]} = {float(data[r, 0])!r} is not after the previous edge's "
                         f"{float(data[r - 1, 0])!r}; expected increasing edge times")
    if len(header) == 2:
        d = data[:, 1]
        bad = np.flatnonzero((d != 1.0) & (d != -1.0))
        if bad.size:
            r = int(bad[0])
            raise ValueError(f"{path}{csv_line(r)}: direction = {float(d[r])!r}; expected +1 or -1")
        counts = np.cumsum(d)
        levels = np.maximum(counts, np.concatenate([[0.0], counts[:-1]]))  # the edge at max(before, after)
    else:
        levels = np.arange(1, times.size + 1, dtype=float)
    return times, levels


def read_edge_files(pinion_path: str | Path, gear_path: str | Path, counts_per_rev: tuple[float, float],
                    fs_hz: float, timer_resolution_s: float | None = None) -> IngestedRecord:
    """The elapsed-time method on two edge-timestamp files (see the module docstring): both angles
    on a uniform grid at ``fs_hz`` over the span both files cover."""
    edges = [_read_edges(Path(p), timer_resolution_s) for p in (pinion_path, gear_path)]
    t0 = max(float(e[0][0]) for e in edges)
    t1 = min(float(e[0][-1]) for e in edges)
    where = f"{pinion_path} and {gear_path}"
    if not t1 > t0:
        raise ValueError(f"{where}: the two files' edges do not overlap in time; expected records of the same run")
    grid = _grid(t0, t1, fs_hz, where)
    err = 0.0 if timer_resolution_s is None else 0.5 * timer_resolution_s
    counts, bounds = [], []
    for (times, levels), cpr in zip(edges, counts_per_rev):
        res = edges_to_angle(times, grid, cpr, levels=levels, time_error_s=err)
        counts.append(res.angle_rad * cpr / (2.0 * np.pi))
        bounds.append(res.error_bound_rad * cpr / (2.0 * np.pi))
    return IngestedRecord(grid, counts[0], counts[1], (0, 0), (bounds[0], bounds[1]), where)


__all__ = ["AB_HEADER", "EDGE_HEADERS", "IngestedRecord", "read_ab_samples", "read_edge_files"]
