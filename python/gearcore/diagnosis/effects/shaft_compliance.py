"""A torsionally flexible drive shaft and a motor inertia: a second mode."""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from scipy.optimize import brentq
from scipy.stats import gamma as gamma_law

from ...analysis import linear_modes_hz
from ..compare import Fitness
from ..registry import BREADTH, FREQUENCY, EffectSpec, FitSpace, Parameter, Tolerance
from ..rule import FAMILY_ALPHA, determined_sigmas, passes, threshold

_K = "effects.shaft_compliance."
START_DAMPING = 0.1       # theirs: broad, the fit narrows it (a line is a few % off the mode it marks)
LOW_STEP = 2.0            # low starts a factor 2 apart (the range's lowest ... the lowest mesh frequency),
#                           at the geometric middle of the inertia ratio's range, damping START_DAMPING (the fit frees both)
#: a fitted damping ratio from which the upper coupled mode makes no resonance the band can show
#: (half-power width 2 zeta f at least half its frequency; a rig's shaft or coupling is damped at
#: 0.01-0.15): its frequency is then set by a broad change of the response, not by a peak
UNRESOLVED_DAMPING = 0.25
#: the low band of a record: below this fraction of its mesh frequency (clear of the mesh line's
#: window lobe and of the sidebands about it)
LOW_BAND_MESH_FRACTION = 0.8


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "frequency_hz": p["frequency_hz"], _K + "inertia_ratio": p["inertia_ratio"]}
    if "damping_ratio" in p:
        out[_K + "damping_ratio"] = p["damping_ratio"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """Shaft modes whose loaded coupled modes sit where the measured lines are amplified most over
    the prediction (a resonance the model lacks: a pair of such lines at one load read as the lower
    and the upper coupled mode, or one line as either at inertia ratio 1.5, then 0.5 and 5), at most
    BREADTH of them, their damping broad (START_DAMPING: a lightly damped mode's basin in
    frequency is about its damping ratio wide, a broad one's wide enough to slide into from a line
    a few % off the mode, and narrow from there); then a log grid of open frequencies from 20 Hz to
    the band limit (steps of 1.6x) at ratios 0.7 and 3, the BREADTH nearest where the
    residual's energy concentrates, at the model's default damping (an amplified line may be
    another cause's); then the grid's other frequencies from the lowest mesh frequency up, at the
    middle of the inertia ratio's range with the broad damping, whose basin spans the grid's step:
    a mode that amplifies no training record's line twofold (the speeds whose mesh lines cross it
    held out, or lines changed less: a 619.5 Hz shaft between 400 and 1000 rpm mesh lines) is found
    from the grid frequency nearest it; last, the modes below every mesh line (_low_hz)."""
    hi = sig.band_limit_hz
    lines = _amplified_lines(sig, 8)
    from_lines = [fr for a, b in _pairs(lines) for fr in _open_hz_for_modes(sig.model, a[0], b[0],
                                                                              _loaded_stiffness(sig.model, a[1]))]
    from_lines += [(f, r) for ratios in ((1.5,), (0.5, 5.0)) for f_obs, torque, _ in lines[:2] for r in ratios
                   for f in _open_hz_for_mode(sig.model, f_obs, r, _loaded_stiffness(sig.model, torque))]
    all_grid = [float(f) for f in np.geomspace(20.0, hi, max(2, int(math.log(hi / 20.0) / math.log(1.6)) + 1))]
    peak = sig.resonance_hz(20.0, hi) or math.sqrt(20.0 * hi)
    grid = sorted(all_grid, key=lambda f: abs(math.log(f / peak)))[:BREADTH]
    out = [{"frequency_hz": float(f), "inertia_ratio": float(r), "damping_ratio": START_DAMPING}
           for f, r in _unique(from_lines)[:BREADTH] if 20.0 <= f <= 4.0 * hi]
    grid_damping = default_damping(sig.model)
    out += [{"frequency_hz": float(f), "inertia_ratio": r, "damping_ratio": grid_damping} for f in grid for r in (0.7, 3.0)]
    ratio = math.sqrt(_PARAMS[1].low * _PARAMS[1].high)
    lowest_mesh = _lowest_mesh_hz(sig)
    out += [{"frequency_hz": float(f), "inertia_ratio": ratio, "damping_ratio": START_DAMPING}
            for f in all_grid if f >= lowest_mesh and f not in grid]
    # the low starts last: before the grid they pushed its starts past max_starts (the CI's
    # hysteretic 900 Hz shaft lost its 936 Hz / 3.0 start, the one its fit comes from)
    return out + [{"frequency_hz": f, "inertia_ratio": ratio, "damping_ratio": START_DAMPING} for f in _low_hz(sig)]


def default_damping(model: Any) -> float:
    """The shaft's damping ratio where a model gives none (the core's default, docs/model.md §11.4),
    dimensionless: read from the model with a shaft of any frequency and inertia ratio."""
    shaft = model.with_overrides({_K + "frequency_hz": _PARAMS[0].low, _K + "inertia_ratio": _PARAMS[1].low})
    return float(shaft[_K + "damping_ratio"])


def _low_hz(sig: Any) -> list[float]:
    """Open frequencies (Hz) LOW_STEP apart, one per cell from LOW_LOWEST_HZ up to the lowest mesh
    frequency of the records (each at its cell's geometric middle). A mode below every mesh
    frequency amplifies no line the prediction has (the amplified-line starts never reach it) and
    its energy is not where the residual's peaks (another cause's are): it shows only through what
    the motor's coupling does at the mesh resonance (its damper and inertia, damping-like) and at
    the low shaft orders, so it is sought on a grid, screened once (the start's effect is kept for
    the later steps). None while the residual's low band is noise at the rule's level
    (Signature.low_band_excess, its sum of Hann-windowed bins Gamma-distributed with the window's
    bin correlation): a mode found then could not be named (shows_low_mode)."""
    excess, bins = sig.low_band_excess(LOW_BAND_MESH_FRACTION)
    if bins == 0 or not _low_band_above_noise(excess, bins):
        return []   # the low band at the noise: such a mode could not show itself (shows_low_mode)
    return _low_hz_for(_lowest_mesh_hz(sig), sig.band_limit_hz)


def _lowest_mesh_hz(sig: Any) -> float:
    """The lowest mesh frequency (Hz) of the signature's records."""
    z1 = int(sig.model["gear.teeth"][0])
    return min(r.rpm / 60.0 * z1 for r in sig.recs)


def _hann_variance_factor() -> float:
    """The variance of a sum of Hann periodogram bins over that of as many independent ones
    (dimensionless): the sum over lags of the squared correlation of neighbouring bins."""
    w2 = np.hanning(64) ** 2
    rho = np.abs(np.fft.fft(w2)) / np.sum(w2)
    return float(np.sum(rho ** 2))


_HANN_VARIANCE = _hann_variance_factor()


def _low_band_above_noise(excess: float, bins: int) -> bool:
    """Whether a low band's chi2 excess over the noise (Signature.low_band_excess, over ``bins``
    Hann periodogram bins, 2 a bin from noise) is beyond what noise gives at FAMILY_ALPHA: the sum
    of correlated bins is Gamma with the variance the window's bin correlation gives."""
    f = _HANN_VARIANCE
    return excess + 2.0 * bins > gamma_law.isf(FAMILY_ALPHA, bins / f, scale=2.0 * f)


def _low_hz_for(lowest_mesh_hz: float, band_limit_hz: float) -> list[float]:
    """_low_hz's open frequencies (Hz) for a lowest mesh frequency and a band limit (Hz), from
    the lowest of the shaft's frequency range."""
    top, lowest = min(lowest_mesh_hz, band_limit_hz), _PARAMS[0].low
    cells = int(math.floor(math.log(top / lowest) / math.log(LOW_STEP))) if top > lowest else 0
    return [float(lowest * LOW_STEP ** (k + 0.5)) for k in range(cells)]


def is_low_mode(model: Any, p: Mapping[str, Any], lowest_mesh_hz: float) -> bool:
    """Whether the shaft's lower coupled mode (Hz, at the mean mesh stiffness) is below the
    records' lowest mesh frequency ``lowest_mesh_hz`` (Hz): a mode no mesh line passes through."""
    return _lower_mode_hz(model, float(p["frequency_hz"]), float(p["inertia_ratio"])) < lowest_mesh_hz


def low_band_fitness(problem: Any, res: Mapping[int, Any], blocks: Sequence[Any]) -> Fitness | None:
    """The residuals' fitness (rule.Fitness: chi2, degrees of freedom, whitened bins) on the low
    band of ``blocks`` (below LOW_BAND_MESH_FRACTION of each record's mesh frequency); None if a
    record failed."""
    z1 = int(problem.model["gear.teeth"][0])
    parts = []
    for b in blocks:
        r = res.get(b.rec)
        if r is None:
            return None
        keep = b.freqs < LOW_BAND_MESH_FRACTION * problem.recs[b.rec].rpm / 60.0 * z1
        parts.append(b.whitened(r)[keep])   # whitened as the chi2 is (the speed error and drift projected out)
    z = np.concatenate(parts) if parts else np.zeros(0, complex)
    return Fitness(2.0 * float(np.sum(np.abs(z) ** 2)), 2 * z.size, math.nan, z)


def low_band_gain(problem: Any, causes: Sequence[Any], c: Any,
                  heldout: bool = False) -> tuple[Fitness | None, Fitness | None]:
    """The low band's fitness without ``c`` and with it, beside ``causes``, on the training
    blocks (or the held-out ones); the responses are those the fit and its scoring simulated."""
    idx, blocks = (problem.held_idx, problem.held_blocks) if heldout else (problem.train_idx, problem.train_blocks)
    return (low_band_fitness(problem, problem.residuals(causes, idx), blocks),
            low_band_fitness(problem, problem.residuals(list(causes) + [c], idx), blocks))


def _lowest_mesh_hz(problem: Any) -> float:
    """The records' lowest mesh frequency (Hz)."""
    return min(r.rpm for r in problem.recs) / 60.0 * int(problem.model["gear.teeth"][0])


def low_start(problem: Any, p: Mapping[str, Any]) -> bool:
    """Whether a start (params) is a mode below every mesh line, one shows_low_mode may refuse."""
    return is_low_mode(problem.model, p, _lowest_mesh_hz(problem))


def shows_low_mode(problem: Any, causes: Sequence[Any], c: Any) -> bool:
    """Whether a fitted shaft ``c`` (a fit.Cause, beside ``causes``) shows itself where only a shaft
    can: always for a mode that mesh lines pass through; for a mode below every mesh line (its lower
    coupled mode below the records' lowest mesh frequency) only if its inertia ratio is a drive
    motor's (inside _LOW_MODE_RATIO's physical range), its open frequency is determined (rule.determined_sigmas
    of its 1-sigma from zero) and the rule passes it on the low band alone (below
    LOW_BAND_MESH_FRACTION of each record's mesh frequency, on the training blocks it was fitted on,
    at one test's threshold; the held-out acceptance judges the whole cause): the statistic divides
    by the dispersion there, so that a band another cause's leftover form fills, not noise, whose
    chi2 anything changes, does not pass it. At the mesh lines such a mode acts only through the
    motor's coupling -- a damper and a soft spring on the pinion -- which a mesh damping change, or the form another cause
    leaves there, makes as well; its open frequency and inertia ratio show only where the shaft
    orders and the other lines pass near it, below the mesh lines. (A CI set with an exponent change
    and a 16.67 Hz ripple: a 95 Hz / ratio 0.05 shaft took 705 of the training chi2, 4 of it in a
    low band at the noise; suite case #27's 95 Hz / 2.0 shaft beside a fault window the fit cannot
    shape took 4.1e6, 1.0e4 of it in a low band at 287 x the noise per degree of freedom, 7200
    needed.)"""
    if not low_start(problem, c.params):
        return True
    if float(c.params["inertia_ratio"]) < _LOW_MODE_RATIO.low:
        return False   # a small inertia tuned below the mesh lines: an absorber, not a drive motor on a shaft
    sigma = (getattr(c, "uncertainty", None) or {}).get("frequency_hz")
    if sigma is not None and not determined_sigmas() * abs(float(sigma)) <= float(c.params["frequency_hz"]):
        return False   # its frequency not bounded: the fit explains a change the mode's place does not set
    before, after = low_band_gain(problem, causes, c)
    if before is None or after is None or before.dof == 0:
        return False
    return passes(before, after, threshold(0, 1))


def _unique(starts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for f, r in starts:
        if not any(abs(math.log(f / g)) < 0.03 and abs(math.log(r / q)) < 0.1 for g, q in out):
            out.append((f, r))
    return out


def _amplified_lines(sig: Any, count: int = 3) -> list[tuple[float, float, float]]:
    """(frequency Hz, torque N m, log amplification) of the line each training record measures most
    amplified over its prediction (lines predicted at 100x the noise or more), the ``count`` most
    amplified of different frequencies first."""
    found = []
    for r, res in zip(sig.recs, sig.residuals):
        n = res.size
        w = np.hanning(n)
        f = np.fft.rfftfreq(n, 1.0 / r.fs)
        ok = (f >= max(20.0, r.band_hz[0])) & (f <= r.band_hz[1])
        Y = np.abs(np.fft.rfft(w * r.y)[ok]) ** 2
        P = np.abs(np.fft.rfft(w * (r.y - res))[ok]) ** 2
        floor = (r.noise.at(f[ok]) if r.noise is not None else np.full(ok.sum(), 1e-30)) * float(np.sum(w * w))
        gain = np.log((Y + floor) / (P + floor))
        gain[P < 100.0 * floor] = 0.0   # a resonance amplifies lines the prediction has (a new line is another cause)
        if gain.size and gain.max() > math.log(2.0):
            k = int(np.argmax(gain))
            found.append((float(f[ok][k]), float(r.torque), float(gain[k])))
    found.sort(key=lambda x: -x[2])
    out: list[tuple[float, float, float]] = []
    for x in found:
        if not any(abs(math.log(x[0] / y[0])) < 0.05 and x[1] == y[1] for y in out):
            out.append(x)
    return out[:count]


def _pairs(lines: list[tuple[float, float, float]], count: int = 3) -> list[tuple[tuple, tuple]]:
    """Pairs of amplified lines at one load that may be its lower and upper coupled modes (the
    nominal's mesh mode between them), the most amplified pairs first."""
    pairs = [(a, b) for a in lines for b in lines if a[1] == b[1] and a[0] < b[0]]
    pairs.sort(key=lambda ab: -(ab[0][2] + ab[1][2]))
    return pairs[:count]


def _open_hz_for_modes(model: Any, f_lower_hz: float, f_upper_hz: float, k_mesh: float) -> list[tuple[float, float]]:
    """(open frequency Hz, inertia ratio) whose coupled modes at mesh stiffness ``k_mesh`` are
    ``f_lower_hz`` and ``f_upper_hz`` (none when no shaft gives that pair)."""
    low, high = _PARAMS[1].low, _PARAMS[1].high

    def gap(log_r: float) -> float:
        f = _open_hz_for_mode(model, f_lower_hz, math.exp(log_r), k_mesh, which=(0,))
        return math.log(_modes_hz(model, f[0], math.exp(log_r), k_mesh)[1] / f_upper_hz) if f else math.nan
    grid = np.linspace(math.log(low), math.log(high), 16)
    vals = [gap(x) for x in grid]
    out = []
    for x0, x1, g0, g1 in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if math.isfinite(g0) and math.isfinite(g1) and g0 * g1 < 0:
            r = math.exp(brentq(gap, x0, x1, xtol=1e-4))
            out.append((_open_hz_for_mode(model, f_lower_hz, r, k_mesh, which=(0,))[0], r))
    return out


def _loaded_stiffness(model: Any, torque: float) -> float:
    """The mesh stiffness (N/m) of the nominal linearised at ``torque``: its mesh mode's."""
    f_mesh = linear_modes_hz(model, torque)[0]
    return (2 * math.pi * f_mesh) ** 2 / _mesh_compliance(model)


def _mesh_compliance(model: Any) -> float:
    i1, i2 = (float(v) for v in model["gear.inertia_kgm2"])
    rb1, rb2 = (float(v) for v in model.geometry["base_radius_m"])
    return rb1 ** 2 / i1 + rb2 ** 2 / i2


def _modes_hz(model: Any, f_open_hz: float, ratio: float, k_mesh: float | None = None) -> tuple[float, float]:
    """The two coupled modes (Hz) of motor, pinion and gear on the shaft and a mesh stiffness
    ``k_mesh`` (N/m; default the model's)."""
    i1, i2 = (float(v) for v in model["gear.inertia_kgm2"])
    rb1, rb2 = (float(v) for v in model.geometry["base_radius_m"])
    k0 = float(model["mesh.stiffness_N_per_m"]) if k_mesh is None else k_mesh
    i0 = ratio * i1
    ks = (2 * math.pi * f_open_hz) ** 2 / (1.0 / i0 + 1.0 / i1)
    K = np.array([[ks, -ks, 0.0], [-ks, ks + k0 * rb1 ** 2, -k0 * rb1 * rb2], [0.0, -k0 * rb1 * rb2, k0 * rb2 ** 2]])
    m = 1.0 / np.sqrt([i0, i1, i2])
    w2 = np.sort(np.linalg.eigvalsh(K * np.outer(m, m)))
    return (math.sqrt(max(float(w2[1]), 0.0)) / (2 * math.pi), math.sqrt(max(float(w2[2]), 0.0)) / (2 * math.pi))


def _open_hz_for_mode(model: Any, f_mode_hz: float, ratio: float, k_mesh: float,
                      which: tuple[int, ...] = (0, 1)) -> list[float]:
    """The open frequencies (Hz) at which the lower, or the upper, coupled mode is ``f_mode_hz``
    (each mode rises with the shaft's stiffness; none where the mode cannot reach it)."""
    out = []
    lo, hi = math.log(1.0), math.log(1e7)
    for mode in which:
        def gap(log_f: float) -> float:
            return math.log(_modes_hz(model, math.exp(log_f), ratio, k_mesh)[mode] / f_mode_hz)
        if gap(lo) < 0 < gap(hi):
            out.append(float(math.exp(brentq(gap, lo, hi, xtol=1e-6))))
    return out


def _lower_mode_hz(model: Any, f_open_hz: float, ratio: float) -> float:
    """The lower coupled mode (Hz) of motor, pinion and gear on the shaft and the mean mesh
    stiffness: the mode a record shows, where the open frequency and the ratio trade off."""
    return _modes_hz(model, f_open_hz, ratio)[0]


def undetermined(model: Any, p: Mapping[str, Any], band_limit_hz: float, torques_Nm: Sequence[float]) -> dict[str, str]:
    """The fitted shaft's parameters the data cannot determine, with why: {} when its upper coupled
    mode makes a resonance in the band; else ``frequency_hz`` and ``inertia_ratio``.

    With the upper mode above the band (``band_limit_hz``, at every load of ``torques_Nm``, N m) the
    band shows only the lower mode, and the open frequency enters it only as a small quasi-static
    correction that varies with the load as a change of the mesh law does: the chen2014 pinion with
    a shaft of 8630 Hz and ratio 6.14 has lower modes 1084 / 1580 Hz at 500 / 5000 N m, and so does
    every open frequency from 6000 Hz (ratio 4.68, exponent 1.515) to a rigid shaft (ratio 8.43,
    exponent 1.486) -- the ratio 4.7 ... 8.4, the exponent within 1 % of its nominal. A fitted damping
    of UNRESOLVED_DAMPING or more leaves no resonance either (the frequency and the damping then set
    one broad roll-off, which another form -- a mesh-stiffness wave outside the catalogue -- makes as
    well: suite case #63 fitted 2821 Hz at damping 0.36 for a truth at 8630 Hz)."""
    f, ratio = float(p["frequency_hz"]), float(p["inertia_ratio"])
    zeta = float(p.get("damping_ratio", default_damping(model)))
    lower, upper = zip(*(_modes_hz(model, f, ratio, _loaded_stiffness(model, t)) for t in torques_Nm))
    lows = " / ".join(f"{x:.5g}" for x in lower)
    loads = " / ".join(f"{t:g}" for t in torques_Nm)
    if min(upper) > band_limit_hz:
        why = (f"its upper coupled mode ({min(upper):.0f} Hz) is above the {band_limit_hz:.0f} Hz band: the data show "
               f"only the lower coupled mode ({lows} Hz at {loads} N m), which a stiffer shaft with a larger motor "
               f"inertia gives as well (with a mesh law within 1 %)")
    elif zeta >= UNRESOLVED_DAMPING:
        why = (f"fitted at damping {zeta:.3g}, its upper coupled mode ({min(upper):.0f} Hz) makes no resonance in "
               f"the band: the frequency is that of a broad change of the response (another form, outside the "
               f"catalogue, can make it); the lower coupled mode is {lows} Hz at {loads} N m")
    else:
        return {}
    return {"frequency_hz": why, "inertia_ratio": why}


def _to_fit(model: Any, p: Mapping[str, Any]) -> dict[str, float]:
    return {"coupled_hz": _lower_mode_hz(model, float(p["frequency_hz"]), float(p["inertia_ratio"]))}


def _from_fit(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    """The open frequency whose lower coupled mode is ``coupled_hz`` at this ratio (the lower mode
    rises with the shaft's stiffness; above what a rigid shaft gives it is the highest open frequency)."""
    q = {k: v for k, v in p.items() if k != "coupled_hz"}
    target, ratio = float(p["coupled_hz"]), float(p["inertia_ratio"])
    hi_hz = _PARAMS[0].high

    def gap(log_f: float) -> float:
        return math.log(_lower_mode_hz(model, math.exp(log_f), ratio) / target)
    lo, hi = math.log(max(target, _PARAMS[0].low)), math.log(max(target, _PARAMS[0].low))
    while gap(hi) < 0 and hi < math.log(hi_hz):
        hi = min(hi + math.log(2.0), math.log(hi_hz))
    if gap(hi) < 0:
        q["frequency_hz"] = hi_hz
        return q
    q["frequency_hz"] = float(math.exp(brentq(gap, lo, hi, xtol=1e-12))) if gap(lo) < 0 else float(math.exp(lo))
    return q


_PARAMS = (
    Parameter("frequency_hz", "Hz", 20.0, 1e5, "motor-pinion mode with the mesh open, sqrt(ks (1/I0 + 1/I1)) / 2 pi",
              tolerance=FREQUENCY, step=2e-3),
    Parameter("inertia_ratio", "", 0.05, 50.0, "motor inertia / pinion inertia", tolerance=Tolerance("rel", 0.1),
              step=1e-2),
    # fitted: a rig's shaft (couplings, bearings) is rarely damped as the model's default, and a
    # fixed wrong damping pulls the mode frequency off to fit the resonance's width
    Parameter("damping_ratio", "", 0.0, 10.0, "damping ratio of the shaft mode (the model's default when absent)",
              optional=True, step=1e-2),
)

#: the physical range of the inertia ratio behind a mode below every mesh line: a drive motor is not
#: much lighter than its pinion (a rig's 0.3 ... 10); an inertia a fifth of the pinion's or less on a
#: soft shaft below the mesh lines is a tuned absorber, whose narrow resonance takes up whatever
#: another cause leaves near it (low starts named 95 Hz / 0.05 beside an exponent and a ripple, and
#: 297 Hz / 0.14 for a half-backlash change, both with their frequency bounded)
_LOW_MODE_RATIO = Parameter("inertia_ratio", "", 0.2, _PARAMS[1].high, "motor inertia / pinion inertia behind a low mode")

#: fitted as (lower coupled mode, ratio): along the valley of (open frequency, ratio) the lower mode
#: the data show stays put, so the two coordinates are nearly independent
_SPACE = FitSpace(
    parameters=(Parameter("coupled_hz", "Hz", 5.0, 1e5, "lower coupled mode with the mean mesh stiffness",
                          tolerance=FREQUENCY, step=2e-3),),
    replaces=("frequency_hz",), to_fit=_to_fit, from_fit=_from_fit)


SPEC = EffectSpec(
    name="shaft_compliance",
    description="a torsionally flexible drive shaft and motor inertia: a second mode",
    parameters=_PARAMS,
    model_keys=(_K + "frequency_hz", _K + "inertia_ratio", _K + "damping_ratio"),
    overrides=_overrides,
    starts=_starts,
    rank=40,
    max_starts=None,   # every start: the in-band grid's length follows the band and the speeds
    fit_space=_SPACE,
    # a start read from one amplified line has a guessed inertia ratio (1.5): the fit then walks the
    # valley of (open frequency, ratio) the line leaves, which takes more than 8 steps (suite case #61,
    # shaft 4773 Hz / 0.84 from a start at 5142 Hz / 1.5: 4836 Hz after 8 iterations, 4771 Hz after 16)
    fit_iterations=16,
    # the inertia ratio sets how strongly the mode couples to the pinion: a fit that cannot bound it
    # is no shaft (from a 57 Hz start — the low starts, since withdrawn — a shaft beside a 16.67 Hz
    # ripple and an exponent change ended at 91.7 Hz, ratio 0.065 +- 0.069, and passed the held-out
    # test as a third cause)
    determined=("inertia_ratio",),
    shows=shows_low_mode,
    # a low start that screens among the best two takes a slot a mode in the band needs (the CI's
    # hysteretic 900 Hz shaft: its low fit refused, the in-band start unfitted, 'unexplained')
    gated_start=low_start,
    undetermined=undetermined,
    # the best two screened starts fitted: the screening's best is often a start at the right
    # frequency and the wrong ratio (suite case #16, shaft 775 Hz / 2.28: from 936 Hz / 0.7 the fit
    # ends at 730 Hz / 0.87, training chi2 1.4e8; from 936 Hz / 3.0 at 776 Hz / 2.32, chi2 6.1e7)
    fit_starts=2,
    lookalikes={"mesh_stiffness": "a speed that puts a mesh harmonic on the second mode"},
)
