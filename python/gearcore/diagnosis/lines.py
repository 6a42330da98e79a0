"""Where what remains has its lines: the strongest line of a residual read as the frequencies and
orders a harmonic cause could make it from (the remaining line's hypotheses, given to the search as
starts), and the line a cause makes at an operating point. Heuristics that propose: nothing here
decides."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..model import Model
from .compare import strongest_line
from .fit import Cause, Problem
from .registry import BREADTH
from .rule import white_limit


def line_hz(c: Cause, model: Model, rpm: float) -> float | None:
    """The frequency (Hz) of a harmonic cause's own line at a pinion speed ``rpm``: fixed in Hz, or
    its order of the pinion's (or the gear's) revolution; None for a cause without one line."""
    if not c.spec.harmonic:
        return None
    if "frequency_hz" in c.params:
        return float(c.params["frequency_hz"])
    if "order" not in c.params:
        return None
    z1, z2 = (int(z) for z in model["gear.teeth"])
    shaft_hz = rpm / 60.0 * (z1 / z2 if c.params.get("shaft", "pinion") == "gear" else 1.0)
    return float(c.params["order"]) * shaft_hz


LINE_SCAN_BINS = 1.5           # a hypothesis is scanned +-this many bins of the record its line was read from ...
LINE_SCAN_STEPS = 16           # ... this many steps a bin: the grid of its spectra, zero-padded as many times


def remaining_lines(problem: Problem, res: dict[int, np.ndarray | None]) -> list[tuple[str, float]]:
    """Where what remains has its strongest line (compare.strongest_line on the training records),
    as the frequencies and orders a harmonic cause could make it from. [("hz"|"order", value)].

    In Hz, a line at f may be a line of its own (a ripple at f) or a sideband k f_mesh +- F that a
    ripple at F modulates onto a mesh harmonic k: F = f + k f_mesh or |f - k f_mesh| for every k
    with F up to the record's Nyquist frequency (a ripple above the compared band shows only so).
    On the record the line was read from, these hypotheses all put lines at the same places; at
    another speed they do not (the sidebands of a ripple fixed in Hz keep their distance in Hz from
    harmonics that move), so each is scored by the noise-weighted power over the noise at every
    line it predicts on every training record at once (refine_line), and the BREADTH best
    are kept, refined, with the distance from the nearest harmonic. As an order o, every o + k z1 predicts the same lines at every speed (the
    sidebands move with the harmonics): the line itself and, beside a mesh harmonic, its distance
    from the nearest one (the smallest order that makes it) are kept. When the strongest line sits
    on a mesh harmonic (the calibrations' and the effects' own starts are there), the strongest one
    off them is read instead (strongest_line_off_mesh): a ripple above the band beside a stiffness
    error leaves its sidebands below the mesh lines that error's fit leaves."""
    z1 = int(problem.model["gear.teeth"][0])
    line = strongest_line(res, problem.train_blocks, problem.recs, z1)
    if line is not None and line["mesh_harmonic"] is not None:
        line = strongest_line_off_mesh(res, problem.train_blocks, problem.recs, z1)
    if line is None or line["minus_ln_p"] < white_limit():
        return []
    rec = next(r for r in problem.recs if r.file == line["file"])
    f, f1 = float(line["frequency_hz"]), rec.rpm / 60.0
    fm = z1 * f1
    spectra = _line_spectra(problem, res)
    if not spectra:
        return []
    bin_hz = f1 / rec.revolutions
    hyps = [f] + [f + k * fm for k in range(1, int((0.5 * rec.fs - f) / fm) + 1)]
    hyps += [abs(f - k * fm) for k in range(1, int((f + 0.5 * rec.fs) / fm) + 1)]
    hyps = [h for h in hyps if h >= 0.5]   # the ripple's range starts at 0.5 Hz
    scored = sorted((refine_line(problem, spectra, h, "hz", None, bin_hz) for h in hyps), key=lambda t: -t[1])
    out: list[tuple[str, float]] = []
    for value, _ in scored:
        if len(out) == BREADTH:
            break
        if all(abs(value - v) > bin_hz for _, v in out):
            out.append(("hz", value))
    k = round(f / fm)
    d = abs(f - k * fm)
    near = k >= 1 and d / f1 > 0.5
    if near:   # the distance from the nearest harmonic too: a ripple so low that its sidebands sit
        # within the Hann lobe of the mesh lines at most speeds scores nothing, and is kept as read
        value = refine_line(problem, spectra, d, "hz", None, bin_hz)[0]
        if all(abs(value - v) > bin_hz for _, v in out):
            out.append(("hz", value))
    out.append(("order", refine_line(problem, spectra, f / f1, "order", (0,), 1.0 / rec.revolutions)[0]))
    if near:
        out.append(("order", refine_line(problem, spectra, d / f1, "order", None, 1.0 / rec.revolutions)[0]))
    return out


LEAK_MARGIN = 10.0   # an off-mesh bin counts as a line where its power exceeds the mesh lines' leakage this many times


def strongest_line_off_mesh(residuals: dict[int, np.ndarray | None], blocks: Sequence, recs: Sequence,
                            z1: int) -> dict[str, Any] | None:
    """compare.strongest_line among the bins off the mesh harmonics (farther than 1 % of z1 and
    1.5 of the block's bins from every one) whose power is more than LEAK_MARGIN times what the
    mesh lines leak there: the strongest line a sideband, or a line of its own, makes where a
    mesh-periodic mismatch is stronger. The leakage of the block's taper (a Tukey, rectangular but
    for its ends) falls as 1 / (pi k)^2 at k bins from a line: a mismatch of 1e8 over the noise at
    a mesh line puts 2e6 two bins away. None where no block has such a bin."""
    masked = []
    for b in blocks:
        r = residuals.get(b.rec)
        if r is None or not b.bins.size:
            continue
        rec = recs[b.rec]
        order = b.freqs / (rec.rpm / 60.0)
        block_revs = (b.stop - b.start) / rec.fs * rec.rpm / 60.0
        h = np.round(order / z1)
        on = (h >= 1) & (np.abs(order - h * z1) <= max(0.01 * z1, 1.5 / block_revs))
        if not (~on).any():
            continue
        p = np.abs(b.whitened(r)) ** 2
        leak = np.zeros(p.size)
        for j in np.flatnonzero(on):   # every mesh-line bin leaks into the others
            k = np.abs(np.arange(p.size) - j).astype(float)
            k[k == 0] = np.inf
            leak += p[j] / (np.pi * k) ** 2
        keep = ~on & (p > LEAK_MARGIN * leak)
        if keep.any():
            masked.append(_MaskedBlock(b, keep))
    return strongest_line(residuals, masked, recs, z1) if masked else None


class _MaskedBlock:
    """A block read only at some of its bins (strongest_line_off_mesh): the bins it keeps, and
    the rest of the block's interface."""

    def __init__(self, block: Any, keep: np.ndarray):
        self.b, self.keep = block, keep
        self.rec, self.freqs, self.bins = block.rec, block.freqs[keep], block.bins[keep]
        self.start, self.stop = block.start, block.stop
        self.floor_ln_var = block.floor_ln_var[keep] if block.floor_ln_var is not None else None

    def whitened(self, r: np.ndarray) -> np.ndarray:
        return self.b.whitened(r)[self.keep]


@dataclass
class _LineSpectrum:
    """A training record's residual periodogram over the noise (Hann window, zero-padded LINE_SCAN_STEPS times,
    read by interpolation): 1 on average where the residual is noise."""

    axis_hz: np.ndarray
    power: np.ndarray
    f1: float            #: the pinion's revolution frequency, Hz
    band_hz: tuple[float, float]
    lobe_hz: float       #: the Hann main lobe's half width (2 bins), Hz


def _line_spectra(problem: Problem, res: dict[int, np.ndarray | None]) -> list[_LineSpectrum]:
    out = []
    for i in problem.train_idx:
        if res.get(i) is None:
            continue
        r, x = problem.recs[i], res[i]
        n = x.size
        w = np.hanning(n)
        pad = int(2 ** math.ceil(math.log2(LINE_SCAN_STEPS * n)))   # (the scan reads the padded grid)
        axis = np.fft.rfftfreq(pad, 1.0 / r.fs)
        p = np.abs(np.fft.rfft((x - np.mean(x)) * w, n=pad)) ** 2
        level = r.noise.at(np.maximum(axis, 1e-3)) if r.noise is not None else np.full(axis.size, float(np.var(x)))
        out.append(_LineSpectrum(axis, p / (level * float(np.sum(w * w))), r.rpm / 60.0, r.band_hz, 2.0 * r.fs / n))
    return out


def refine_line(problem: Problem, spectra: Sequence[_LineSpectrum], centre: float, unit: str,
                mesh_harmonics: Sequence[int] | None, bin_width: float) -> tuple[float, float]:
    """(value, score) of the line near ``centre`` (Hz, or pinion order when ``unit`` is "order")
    that holds most of the training residuals' power over the noise (``spectra``, _line_spectra),
    summed over every record at the line itself (k = 0) and at its sidebands |k f_mesh +- it| for
    the mesh harmonics k (``mesh_harmonics``; None: every k that puts one in a record's band), each
    in the band and off the Hann main lobe of every mesh harmonic (there it is the harmonic's
    leakage, not a sideband): a scan of +-LINE_SCAN_BINS bins (``bin_width``, in the unit: of the
    record the line was read from), 1/LINE_SCAN_STEPS bin apart. The score is the power over the
    noise less the noise's own share (1 a line and record): a hypothesis that predicts more lines
    gains nothing from the noise they hold."""
    z1 = int(problem.model["gear.teeth"][0])
    half = int(LINE_SCAN_BINS * LINE_SCAN_STEPS)
    grid = centre + bin_width * np.arange(-half, half + 1) / LINE_SCAN_STEPS
    grid = grid[grid > 0]
    if not grid.size or not spectra:
        return centre, 0.0
    excess = np.zeros(grid.size)
    for s in spectra:
        g = grid * (1.0 if unit == "hz" else s.f1)
        fm = z1 * s.f1
        ks = mesh_harmonics if mesh_harmonics is not None else range(int((s.band_hz[1] + g[-1]) / fm) + 1)
        for k in ks:
            for sign in ((1.0,) if k == 0 else (1.0, -1.0)):
                f = np.abs(k * fm + sign * g)
                ok = (f > s.band_hz[0]) & (f < s.band_hz[1]) & (np.abs(f - np.round(f / fm) * fm) > s.lobe_hz)
                if ok.any():
                    excess[ok] += np.interp(f[ok], s.axis_hz, s.power) - 1.0
    j = int(np.argmax(excess))
    return float(grid[j]), float(excess[j])
