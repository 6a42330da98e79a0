"""Static transmission error and backlash from rig records (seed paper, section 2.3).

- :func:`harmonics_from_record`: the six TE harmonics of eq 24 from a slow-roll TE record, by the
  paper's eq 25 (``method="eq25"``) or by a direct least-squares fit (``method="lstsq"``);
- :func:`to_te_table` / :func:`write_model_with_te`: the harmonics as model keys (docs/model.md §13);
- :func:`half_backlash_from_side_to_side` / :func:`backlash_from_extremes`: the backlash estimate
  of section 2.3 from a side-to-side rocking test;

Conventions (docs/model.md §5): e_s(t) = h0 + Σ_{i=1..3} h_i sin(iθ + φ_i) + Σ_{i=1..3} h_{3+i} sin(i z1 θ + φ_{3+i}),
θ = 2π f1 t the pinion angle from the once-per-rev marker (t = 0), f1 = rpm/60; all in rad on the pinion.
Amplitudes h1…h6 come out ≥ 0 with phases in (−π, π]; :meth:`TEHarmonics.signed` folds them to
signed amplitudes with phases in (−π/2, π/2] (Table 1 of the paper has h1 < 0 with φ1 = 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..io_atomic import write_text_atomic
from ..model import PRESETS, Model, load_model, model_from_toml_text
from ..signal.orders import order_phases
from .records import validate_record
from .toml_edit import set_keys

METHODS = ("auto", "eq25", "lstsq")
WINDOWS = ("rect", "hann")


def _wrap(phase: np.ndarray) -> np.ndarray:
    """Phases wrapped to (−π, π]."""
    p = np.mod(np.asarray(phase, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(p == -np.pi, np.pi, p)


@dataclass(eq=False)
class TEHarmonics:
    """Static-TE harmonics of eq 24 (rad on the pinion).

    ``shaft_orders_rad`` = [h0 (mean), h1, h2, h3] at shaft orders 0…3; ``mesh_orders_rad`` =
    [h4, h5, h6] at mesh orders 1…3 (shaft orders z1, 2z1, 3z1); phases φ1…φ3 and φ4…φ6 in rad,
    in the convention h sin(kθ + φ) with θ = 2π f1 t from the marker.
    """

    shaft_orders_rad: np.ndarray
    mesh_orders_rad: np.ndarray
    shaft_phases_rad: np.ndarray
    mesh_phases_rad: np.ndarray
    method: str                 #: "eq25" or "lstsq"
    teeth: int                  #: pinion teeth z1
    rpm: float                  #: pinion speed of the record, rev/min
    revolutions: float          #: revolutions covered by the record (samples × step × f1)
    window: str = "rect"        #: spectral window of eq25 ("rect" or "hann"); "none" for lstsq
    residual_rms_rad: float = math.nan  #: RMS of record − fitted e_s(t), rad
    note: str = ""              #: why ``method="auto"`` chose least squares (empty otherwise)

    @property
    def orders(self) -> np.ndarray:
        """Shaft orders of h1…h6: [1, 2, 3, z1, 2z1, 3z1]."""
        z = self.teeth
        return np.array([1, 2, 3, z, 2 * z, 3 * z], dtype=float)

    @property
    def h(self) -> np.ndarray:
        """[h0, h1, …, h6], rad."""
        return np.concatenate([self.shaft_orders_rad, self.mesh_orders_rad])

    @property
    def amplitudes(self) -> np.ndarray:
        """[h1, …, h6], rad."""
        return self.h[1:]

    @property
    def phases(self) -> np.ndarray:
        """[φ1, …, φ6], rad."""
        return np.concatenate([self.shaft_phases_rad, self.mesh_phases_rad])

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """e_s(t) in rad for times t in s (eq 24 with these harmonics)."""
        theta = 2.0 * np.pi * (self.rpm / 60.0) * np.asarray(t, dtype=float)
        out = np.full(theta.shape, float(self.shaft_orders_rad[0]))
        for k, a, p in zip(self.orders, self.amplitudes, self.phases):
            out += a * np.sin(k * theta + p)
        return out

    def signed(self) -> "TEHarmonics":
        """The same series with signed amplitudes and phases folded into (−π/2, π/2]:
        h sin(x + φ) = (−h) sin(x + φ ∓ π)."""
        amp, ph = self.amplitudes.copy(), self.phases.copy()
        flip = np.abs(ph) > np.pi / 2.0
        amp[flip] = -amp[flip]
        ph[flip] = ph[flip] - np.pi * np.sign(ph[flip])
        return replace(self, shaft_orders_rad=np.concatenate([self.shaft_orders_rad[:1], amp[:3]]),
                       mesh_orders_rad=amp[3:], shaft_phases_rad=ph[:3], mesh_phases_rad=ph[3:])


# --------------------------------------------------------------------------------------------
# eq 25 and least squares
# --------------------------------------------------------------------------------------------


def eq25_amplitudes(signal: ArrayLike, sample_rate_hz: float, frequencies_hz: ArrayLike,
                    bandwidth_bins: int = 5, window: str = "rect") -> np.ndarray:
    """The paper's eq 25: h(f) = sqrt(Σ A_j²) over the spectrum lines f_j with |f_j − f| ≤ bandwidth_bins·Bw.

    A_j is the single-sided amplitude spectrum of the record (mean removed), Bw = fs/N the
    frequency resolution. ``window="rect"`` is the paper's (no window); ``"hann"`` uses a periodic
    Hann window, amplitude-normalised by its coherent gain, and divides the band power by the
    window's equivalent noise bandwidth (ENBW = 1.5 bins), without which eq 25 would read
    sqrt(1.5) = 1.2247 × the amplitude.

    ``signal``: the record, uniformly sampled at ``sample_rate_hz``, in any unit (rad for a TE
    record); the amplitudes are in the same unit. ``bandwidth_bins``: half-width of each band, in
    bins (spectrum lines of Bw).
    """
    x = np.asarray(signal, dtype=float)
    n = x.size
    if window == "rect":
        w = np.ones(n)
    elif window == "hann":
        w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    else:
        raise ValueError(f"window {window!r}: expected one of {', '.join(WINDOWS)}")
    spec = np.fft.rfft((x - x.mean()) * w)
    amp = 2.0 * np.abs(spec) / w.sum()
    amp[0] /= 2.0
    if n % 2 == 0:
        amp[-1] /= 2.0
    enbw = n * float(np.sum(w**2)) / float(np.sum(w)) ** 2
    bw = sample_rate_hz / n
    freqs = np.arange(spec.size) * bw
    out = []
    for f in np.atleast_1d(np.asarray(frequencies_hz, dtype=float)):
        sel = np.abs(freqs - f) <= bandwidth_bins * bw * (1.0 + 1e-9)
        out.append(math.sqrt(float(np.sum(amp[sel] ** 2)) / enbw))
    return np.array(out)


def _lstsq_harmonics(tt: np.ndarray, x: np.ndarray, f1: float,
                     orders: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least squares of a mean and sin/cos at ``orders`` of θ = 2π f1 t: (h0, amplitudes, phases)."""
    theta = 2.0 * np.pi * f1 * tt
    cols = [np.ones(tt.size)]
    for k in orders:
        cols += [np.sin(k * theta), np.cos(k * theta)]
    a = np.column_stack(cols)
    scale = max(float(np.max(np.abs(x))), 1e-300)
    coef, *_ = np.linalg.lstsq(a, x / scale, rcond=None)
    coef *= scale
    s, c = coef[1::2], coef[2::2]
    return float(coef[0]), np.hypot(s, c), _wrap(np.arctan2(c, s))


def _auto_method(tt: np.ndarray, revs: float, bandwidth_bins: int) -> tuple[str, str]:
    """eq 25 where it applies (uniform step, a whole number of revolutions, more than
    ``bandwidth_bins`` of them), else least squares: (method, note)."""
    dt = np.diff(tt)
    step = float(np.median(dt))
    if np.any(np.abs(dt - step) > 1e-6 * step + 16 * np.finfo(float).eps * abs(tt[-1])):
        return "lstsq", "non-uniform sampling: eq 25 needs a uniform step; least squares instead"
    if revs <= bandwidth_bins:
        return "lstsq", (f"{revs:.4g} revolutions: eq 25 needs more than {bandwidth_bins} (its ±{bandwidth_bins}-line "
                         f"bands would reach the neighbouring shaft orders); least squares instead")
    if abs(revs - round(revs)) > 1e-6 * revs:
        return "lstsq", (f"{revs:.6g} revolutions: eq 25 needs whole revolutions (leakage biases it otherwise); "
                         f"least squares instead")
    return "eq25", ""


def _check_harmonics_arguments(method: str, window: str, rpm: float, teeth: int, bandwidth_bins: int) -> None:
    """ValueError naming the argument of :func:`harmonics_from_record` that is out of range."""
    if method not in METHODS:
        raise ValueError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    if window not in WINDOWS:
        raise ValueError(f"window {window!r}: expected one of {', '.join(WINDOWS)}")
    if not isinstance(rpm, (int, float)) or isinstance(rpm, bool) or not math.isfinite(rpm) or rpm <= 0:
        raise ValueError(f"rpm = {rpm!r}: expected a pinion speed > 0 rev/min")
    if int(teeth) != teeth or teeth < 1:
        raise ValueError(f"teeth = {teeth!r}: expected a positive integer (pinion teeth z1)")
    if int(bandwidth_bins) != bandwidth_bins or bandwidth_bins < 0:
        raise ValueError(f"bandwidth_bins = {bandwidth_bins!r}: expected an integer >= 0")


def _eq25_harmonics(tt: np.ndarray, x: np.ndarray, f1: float, orders: np.ndarray, revs: float, bandwidth_bins: int,
                    window: str, where: str) -> tuple[float, np.ndarray, np.ndarray]:
    """Seed eq 25 on a uniformly sampled record (t in s, x in rad, f1 the shaft frequency in Hz):
    (h0 over the whole revolutions, band amplitudes at ``orders``, phases referred to the marker)."""
    if revs <= bandwidth_bins:
        raise ValueError(f"{where}: the record covers {revs:.4g} revolutions; eq 25 sums ±{bandwidth_bins} lines "
                         f"of 1/{revs:.4g} order, which reaches the neighbouring shaft orders: expected more "
                         f"than {bandwidth_bins} revolutions (or method='lstsq')")
    step = float(np.median(np.diff(tt)))
    n = tt.size
    amps = eq25_amplitudes(x, 1.0 / step, orders * f1, bandwidth_bins, window)
    whole = math.floor(revs + 1e-9)
    n_seg = min(n, int(round(whole / (step * f1))))
    seg = x[:n_seg]
    h0 = float(seg.mean())
    theta0 = 2.0 * np.pi * f1 * tt[0]
    phases = _wrap(order_phases(seg, n_seg * step * f1, orders) - orders * theta0)
    return h0, amps, phases


def harmonics_from_record(t: ArrayLike, te_rad: ArrayLike, rpm: float, teeth: int, method: str = "auto",
                          bandwidth_bins: int = 5, window: str = "rect", where: str = "record") -> TEHarmonics:
    """Static-TE harmonics h0…h6 and phases from a slow-roll TE record (rad on the pinion, t in s,
    t = 0 at the once-per-rev marker, uniformly sampled, at least one revolution at ``rpm``).

    ``method="eq25"`` (seed eq 25): each amplitude is sqrt(Σ A_j²) of the single-sided amplitude
    spectrum of the whole record (mean removed) over the lines within ±``bandwidth_bins``
    resolution steps Bw = fs/N of the order's frequency — the "root-mean-square of the frequency
    component". h0 is the mean over the whole revolutions of the record. Phases (which eq 25
    does not give) are the projections on exp(−ikθ) over the whole revolutions
    (:func:`gearcore.spectrum.order_phases`), referred to the marker.

    Bias of eq 25 (measured in tests/python/test_te.py):

    - integer number of revolutions, rectangular window: exact (each order sits on one line; the
      other lines in the band are empty), provided the record is longer than ``bandwidth_bins``
      revolutions so the bands of neighbouring shaft orders do not overlap (else ``ValueError``);
    - non-integer number of revolutions, rectangular window: leakage spreads each line over the
      whole spectrum as 1/distance. The ±5-line band recovers most of its own energy (at the worst
      offset, half a line, 95.9 % of it: amplitude −2.0 %), but it also collects the leakage of the
      strong neighbours. With Table 1's values on a 12.5-revolution record: h1 −1.8 %, h2 +146 %,
      h3 +58 % (both ~30× smaller than h1, buried in its leakage), h4 and h6 −2.0 % (half a line
      off), h5 within 1e-5 (on a line); on 12.25 revolutions h2 +146 %, h3 +117 %, mesh orders +2.3…+4.7 %.
      Use whole revolutions, or the Hann window;
    - Hann window (normalised as in :func:`eq25_amplitudes`): sidelobes fall as 1/distance³; on
      the same records every Table 1 amplitude is within 0.05 % (exact on whole revolutions);
    - noise: the band sums the noise power of 2·bandwidth_bins + 1 lines, so E[h²] = h² +
      (2·bandwidth_bins + 1)·4σ²/N for white noise of variance σ² over N samples (either window,
      after the ENBW division): a positive bias that matters for the small orders.

    ``method="lstsq"``: least-squares fit of the mean and sin/cos at the six orders over the whole
    record; exact for noiseless data of that form, whatever the record length (≥ 1 revolution);
    with white noise its sin/cos coefficients are unbiased (the amplitudes, their hypot, only by
    the usual second-order Rice bias).

    ``method="auto"`` (default): eq 25 where it applies (uniform step, whole revolutions, more than
    ``bandwidth_bins`` of them), else least squares, with the reason in :attr:`TEHarmonics.note`.

    ``rpm``: the pinion speed, rev/min (f1 = rpm/60 Hz); ``teeth``: the number of pinion teeth z1
    (the mesh orders are z1, 2·z1, 3·z1); ``bandwidth_bins``: eq 25's band half-width, in bins.
    """
    _check_harmonics_arguments(method, window, rpm, teeth, bandwidth_bins)
    teeth = int(teeth)
    tt, x = validate_record(t, te_rad, float(rpm), where, value_name="te", uniform=(method == "eq25"))
    f1 = rpm / 60.0
    step = float(np.median(np.diff(tt)))
    fs = 1.0 / step
    n = tt.size
    revs = n * step * f1
    note = ""
    if method == "auto":
        method, note = _auto_method(tt, revs, int(bandwidth_bins))
    orders = np.array([1, 2, 3, teeth, 2 * teeth, 3 * teeth], dtype=float)
    if 3 * teeth * f1 >= fs / 2.0:
        raise ValueError(f"{where}: sample rate {fs:.6g} Hz is too low for mesh order 3 ({3 * teeth * f1:.6g} Hz at "
                         f"{rpm:g} rpm, z1 = {teeth}); expected more than {6 * teeth * f1:.6g} Hz")
    if method == "eq25":
        h0, amps, phases = _eq25_harmonics(tt, x, f1, orders, revs, bandwidth_bins, window, where)
    else:
        window = "none"
        h0, amps, phases = _lstsq_harmonics(tt, x, f1, orders)
    out = TEHarmonics(shaft_orders_rad=np.concatenate([[h0], amps[:3]]), mesh_orders_rad=amps[3:].copy(),
                      shaft_phases_rad=phases[:3].copy(), mesh_phases_rad=phases[3:].copy(), method=method,
                      teeth=teeth, rpm=float(rpm), revolutions=float(revs), window=window, note=note)
    out.residual_rms_rad = float(np.sqrt(np.mean((x - out.evaluate(tt)) ** 2)))
    return out


def to_te_table(harmonics: TEHarmonics, signed: bool = False, zero_phases: bool = False) -> dict[str, list[float]]:
    """The harmonics as dotted model keys for :meth:`gearcore.Model.with_overrides`:
    ``te.shaft_orders_rad`` [h0…h3], ``te.mesh_orders_rad`` [h4…h6], ``te.shaft_phases_rad``
    [φ1…φ3], ``te.mesh_phases_rad`` [φ4…φ6] (rad).

    ``signed``: signed amplitudes with phases in (−π/2, π/2] (:meth:`TEHarmonics.signed`).
    ``zero_phases``: the paper's choice φ_i = 0 (section 2.3), keeping the signed amplitudes
    (implies ``signed``); the phase information is dropped.
    """
    h = harmonics.signed() if (signed or zero_phases) else harmonics
    shaft_ph = [0.0] * 3 if zero_phases else [float(v) for v in h.shaft_phases_rad]
    mesh_ph = [0.0] * 3 if zero_phases else [float(v) for v in h.mesh_phases_rad]
    return {
        "te.shaft_orders_rad": [float(v) for v in h.shaft_orders_rad],
        "te.mesh_orders_rad": [float(v) for v in h.mesh_orders_rad],
        "te.shaft_phases_rad": shaft_ph,
        "te.mesh_phases_rad": mesh_ph,
    }


def _source_text(model: Model) -> str | None:
    """The TOML text the model was loaded from (its preset or file), or None."""
    if model.source in PRESETS:
        return resources.files("gearcore").joinpath("presets", f"{model.source}.toml").read_text()
    try:
        return Path(model.source).read_text()
    except (OSError, ValueError):
        return None


def write_te_model_file(model: Model | str | Path, harmonics: TEHarmonics, out_path: str | Path,
                        signed: bool = False, zero_phases: bool = False,
                        source_overrides: Mapping[str, Any] | None = None) -> tuple[Model, bool]:
    """Write ``model`` with its static TE replaced by ``harmonics`` to ``out_path``, whole or not
    at all, keeping the comments of the file (or preset) the model was loaded from: its TOML text
    with the [te] keys (and ``source_overrides``, the overrides that were applied on top of that
    file to make ``model``) edited in place (:func:`gearcore.data.toml_edit.set_keys`), provided
    the edited text loads as exactly the new model. Where it cannot (no source text, or it would
    not load the same), the model is written fresh by :meth:`Model.to_toml`.

    Returns (the new model, whether the source's comments were kept). The model's pinion teeth
    must match the harmonics'."""
    m = model if isinstance(model, Model) else load_model(model)
    z1 = int(m["gear.teeth"][0])
    if z1 != harmonics.teeth:
        raise ValueError(f"model {m.name!r} has z1 = {z1} pinion teeth but the harmonics were computed for "
                         f"z1 = {harmonics.teeth}; expected the same number of teeth")
    table = to_te_table(harmonics, signed=signed, zero_phases=zero_phases)
    new = m.with_overrides(table)
    source = _source_text(m)
    text = None
    if source is not None:
        try:
            text = set_keys(source, {**(source_overrides or {}), **table})
            if model_from_toml_text(text, str(out_path)) != new:
                text = None
        except ValueError:
            text = None
    if text is None:
        new.to_toml(out_path)
        return new, False
    write_text_atomic(Path(out_path), text)
    return new, True


def write_model_with_te(model: Model | str | Path, harmonics: TEHarmonics, out_path: str | Path,
                        signed: bool = False, zero_phases: bool = False) -> Model:
    """Write ``model`` with its static TE replaced by ``harmonics`` to ``out_path`` (TOML, whole or
    not at all, comments of its source kept where possible: :func:`write_te_model_file`) and return
    the new model. The model's pinion teeth must match the harmonics'."""
    return write_te_model_file(model, harmonics, out_path, signed=signed, zero_phases=zero_phases)[0]


# --------------------------------------------------------------------------------------------
# backlash (section 2.3, Fig. 3)
# --------------------------------------------------------------------------------------------


@dataclass(eq=False)
class BacklashEstimate:
    """Backlash from a side-to-side rocking test.

    ``b_i_rad`` are the paper's B_i: the differences of the relative angle (pinion rad) between
    successive reversal extremes, each one full backlash (flank to flank). Their mean times Rb1 is
    the full backlash along the line of action; the model's B (``mesh.half_backlash_m``) is half of it.
    """

    half_backlash_m: float     #: B = mean(B_i) · Rb1 / 2, m along the line of action
    full_backlash_m: float     #: 2B, m
    full_backlash_rad: float   #: mean(B_i), rad on the pinion
    b_i_rad: np.ndarray        #: individual flank-to-flank readings, rad on the pinion
    std_rad: float             #: standard deviation of the B_i (ddof = 1; NaN for one reading)
    extremes_rad: np.ndarray   #: relative angle at the reversal extremes, rad on the pinion
    turning_indices: np.ndarray  #: sample indices of the extremes (empty if not known)
    base_radius_m: float       #: Rb1 used, m


def backlash_from_extremes(extremes_rad: ArrayLike, base_radius_m: float,
                           turning_indices: ArrayLike | None = None) -> BacklashEstimate:
    """Backlash from the relative angle (pinion rad) at successive reversal extremes of a rocking test.

    The extremes must alternate (flank, other flank, flank, …): B_i = |extreme_{i+1} − extreme_i|
    (the paper's B_i = Angle|t_{i+1} − Angle|t_i), full backlash = mean(B_i) (rad on the pinion;
    the paper's 0.0064 rad), half backlash B = mean(B_i)·Rb1/2 in m (the paper's 0.7337e-3/2 m).
    ``turning_indices``: where the extremes lie in the record, as sample indices (samples), kept
    on the result (default: none known).
    """
    e = np.asarray(extremes_rad, dtype=float).ravel()
    if e.size < 2:
        raise ValueError(f"extremes: {e.size} reversal extreme(s); expected at least 2 (one flank-to-flank swing)")
    if not np.all(np.isfinite(e)):
        raise ValueError("extremes: expected finite angles")
    if not (isinstance(base_radius_m, (int, float)) and math.isfinite(base_radius_m) and base_radius_m > 0):
        raise ValueError(f"base_radius_m = {base_radius_m!r}: expected a base radius > 0 m")
    d = np.diff(e)
    if np.any(d == 0) or np.any(np.sign(d[1:]) == np.sign(d[:-1])):
        i = int(np.flatnonzero((d[1:] * d[:-1]) >= 0)[0]) + 1 if d.size > 1 and np.any(d[1:] * d[:-1] >= 0) else 0
        raise ValueError(f"extremes: extreme {i + 1} does not reverse the motion; expected alternating "
                         f"maxima and minima of the relative angle")
    b_i = np.abs(d)
    full = float(b_i.mean())
    idx = np.asarray(turning_indices if turning_indices is not None else [], dtype=int)
    return BacklashEstimate(half_backlash_m=full * base_radius_m / 2.0, full_backlash_m=full * base_radius_m,
                            full_backlash_rad=full, b_i_rad=b_i,
                            std_rad=float(b_i.std(ddof=1)) if b_i.size > 1 else math.nan,
                            extremes_rad=e, turning_indices=idx, base_radius_m=float(base_radius_m))


def turning_points(signal: ArrayLike, hysteresis: float | None = None, drop_partial: bool = True) -> np.ndarray:
    """Indices (samples) of the reversal extremes of a rocking signal (alternating maxima and minima).

    ``signal``: the record in any unit (rad for the relative angle of a side-to-side test);
    ``hysteresis`` is in the same unit (rad for that angle). Samples above mid + hysteresis/2
    belong to an upper excursion, below mid − hysteresis/2 to a lower one (mid = midpoint of the
    1st and 99th percentiles; default hysteresis: half of that range), samples in between to the
    excursion they continue. Each excursion gives its extreme. ``drop_partial`` drops a first/last excursion whose extreme is the record's first/last
    sample (the record started or ended mid-swing, before reaching a flank).
    """
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or x.size < 3 or not np.all(np.isfinite(x)):
        raise ValueError("signal: expected a finite 1-D record of at least 3 samples")
    lo, hi = np.percentile(x, [1.0, 99.0])
    mid = 0.5 * (lo + hi)
    h = 0.5 * (hi - lo) if hysteresis is None else float(hysteresis)
    if not h > 0:
        raise ValueError("signal: no rocking motion (the relative angle does not move); expected a side-to-side record")
    state = np.where(x > mid + h / 2.0, 1, np.where(x < mid - h / 2.0, -1, 0))
    nz = np.flatnonzero(state)
    if nz.size == 0:
        return np.array([], dtype=int)
    # forward-fill (leading zeros take the first state)
    fill = np.maximum.accumulate(np.where(state != 0, np.arange(x.size), 0))
    fill[: nz[0]] = nz[0]
    st = state[fill]
    edges = np.flatnonzero(np.diff(st)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [x.size]])
    idx = []
    for s, e in zip(starts, ends):
        seg = x[s:e]
        idx.append(s + int(np.argmax(seg) if st[s] > 0 else np.argmin(seg)))
    if drop_partial and idx and idx[0] == 0:
        idx = idx[1:]
    if drop_partial and idx and idx[-1] == x.size - 1:
        idx = idx[:-1]
    return np.array(idx, dtype=int)


def half_backlash_from_side_to_side(angle_pinion_rad: ArrayLike, angle_gear_rad: ArrayLike,
                                    base_radius_m: float | tuple[float, float], *, hysteresis: float | None = None,
                                    smooth: int = 1) -> BacklashEstimate:
    """The seed's backlash estimate (section 2.3, Fig. 3) from a side-to-side rocking test.

    One shaft is held and the other gear is rocked flank to flank inside the backlash while both
    encoders record absolute angles (rad). The relative angle on the pinion,
    Δ = θ1 − (Rb2/Rb1)·θ2 = S/Rb1 (S = Rb1θ1 − Rb2θ2 of the model; angles in the model's sign
    convention — negate a gear encoder that counts the other way), removes the common wobble of
    the held shaft. At each reversal the teeth sit on one flank; the difference of Δ between
    successive reversal extremes is one full backlash B_i (the paper's 13 readings, mean 0.0064
    rad). The result is B = mean(B_i)·Rb1/2 in m along the line of action (the model's half
    backlash), with the individual B_i.

    ``base_radius_m``: Rb1, or (Rb1, Rb2). ``hysteresis`` (rad) separates reversals from wobble
    (see :func:`turning_points`); ``smooth``: moving-average length in samples applied to Δ before
    the extremes are read (1 = none), to keep noise from biasing the peaks.
    """
    a1 = np.asarray(angle_pinion_rad, dtype=float)
    a2 = np.asarray(angle_gear_rad, dtype=float)
    if a1.shape != a2.shape or a1.ndim != 1:
        raise ValueError(f"angles: expected two 1-D records of equal length (got {a1.shape} and {a2.shape})")
    if isinstance(base_radius_m, (tuple, list, np.ndarray)):
        rb1, rb2 = (float(v) for v in base_radius_m)
    else:
        rb1 = rb2 = float(base_radius_m)
    if not (rb1 > 0 and rb2 > 0):
        raise ValueError("base_radius_m: expected base radii > 0 m")
    rel = a1 - (rb2 / rb1) * a2
    if int(smooth) != smooth or smooth < 1:
        raise ValueError(f"smooth = {smooth!r}: expected an integer >= 1")
    if smooth > 1:
        kernel = np.ones(int(smooth)) / smooth
        pad = int(smooth) // 2
        rel = np.convolve(np.pad(rel, (pad, int(smooth) - 1 - pad), mode="edge"), kernel, mode="valid")
    idx = turning_points(rel, hysteresis)
    if idx.size < 2:
        raise ValueError(f"angles: {idx.size} reversal(s) found; expected a record rocking flank to flank at "
                         f"least once")
    return backlash_from_extremes(rel[idx], rb1, idx)


__all__ = [
    "BacklashEstimate", "TEHarmonics", "backlash_from_extremes", "eq25_amplitudes",
    "half_backlash_from_side_to_side", "harmonics_from_record", "to_te_table",
    "turning_points", "write_model_with_te", "write_te_model_file",
]
