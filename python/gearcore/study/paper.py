"""The seed paper's statements (sections 4.1-4.3) and their check against a computed study."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import xarray as xr
from scipy.signal import find_peaks
from scipy.stats import spearmanr

from .. import analysis
from ..model import Model

PAPER_REGION_BOUNDS_RPM = (2068.2, 2798.2)
PAPER_FPT_UM = 17.9
PAPER_CLASS = 8
PAPER_PEAKS_N1_RPM = (490.0, 790.0, 1110.0)
HYSTERESIS_XI = 0.03
STUDY_RTOL = 1e-8  # DF within 1e-6 of converged over the 32-point accuracy grid (bench --grid: worst 6.9e-7)
EXP = "mesh.exponent"


@dataclass
class Comparison:
    statement: str
    paper: str
    gearcore: str
    agrees: bool
    note: str = ""

    def __post_init__(self) -> None:
        self.agrees = bool(self.agrees)  # numpy comparisons give numpy.bool_


def _peaks(rpm: np.ndarray, df: np.ndarray) -> np.ndarray:
    ok = np.isfinite(df)
    rpm, df = rpm[ok], df[ok]
    if df.size < 5:
        return np.array([])
    idx, _ = find_peaks(df, prominence=0.05 * (np.nanmax(df) - np.nanmin(df)))
    return rpm[idx]


def compare_with_paper(ds: xr.Dataset, model: Model) -> list[Comparison]:
    """Each claim of the seed's sections 4.1-4.3 checked against the computed study ``ds`` (a sweep
    over rpm x torque x mesh.exponent)."""
    lo_t, hi_t = float(ds["torque"].min()), float(ds["torque"].max())
    rows = _geometry_checks(model)
    exps = set(ds[EXP].values.tolist())
    if 1.5 in exps:
        rows += _df_checks(ds, model, hi_t, lo_t)
    if {1.0, 1.5} <= exps:
        rows += _exponent_checks(ds, model, hi_t, lo_t)
    labels = list(ds["order_label"].values)
    if "shaft 1" in labels and "mesh 1" in labels:
        rows += _order_checks(ds, hi_t, lo_t)
    return rows


def _curve(ds: xr.Dataset, var: str, torque: float, n: float) -> np.ndarray:
    return ds[var].sel(torque=torque, **{EXP: n}).values


def _geometry_checks(model: Model) -> list[Comparison]:
    b = analysis.region_bounds_rpm(model)
    acc = analysis.accuracy_class(model["gear.teeth"][0], model["gear.module_mm"], PAPER_FPT_UM)
    return [Comparison("Speed-region bounds N = 0.85 and 1.15 (eq 35)",
                       f"{PAPER_REGION_BOUNDS_RPM[0]} / {PAPER_REGION_BOUNDS_RPM[1]} rpm",
                       f"{b[0]:.1f} / {b[1]:.1f} rpm",
                       abs(b[0] - PAPER_REGION_BOUNDS_RPM[0]) < 0.15 and abs(b[1] - PAPER_REGION_BOUNDS_RPM[1]) < 0.15),
            Comparison("Accuracy class from f_pt = 17.9 um (eq 31)", f"class {PAPER_CLASS}",
                       f"C = {acc.C:.3f}, class {acc.grade}", acc.grade == PAPER_CLASS)]


def _df_checks(ds: xr.Dataset, model: Model, hi_t: float, lo_t: float) -> list[Comparison]:
    """DF trend with speed and load, its maximum, and the ISO curve (n = 1.5, Figs 6-7)."""
    rows: list[Comparison] = []
    rpm = ds["rpm"].values
    b = analysis.region_bounds_rpm(model)
    acc = analysis.accuracy_class(model["gear.teeth"][0], model["gear.module_mm"], PAPER_FPT_UM)
    rho = [spearmanr(rpm, _curve(ds, "df", t, 1.5), nan_policy="omit").statistic for t in (hi_t, lo_t)]
    rows.append(Comparison("n = 1.5: DF increases with speed at both loads (Figs 6-7)", "increasing trend",
                           f"Spearman rho = {rho[0]:.2f} ({hi_t:g} N m), {rho[1]:.2f} ({lo_t:g} N m)",
                           all(r > 0.3 for r in rho),
                           "rank correlation of DF with speed over 50-3000 rpm"))
    same = spearmanr(_curve(ds, "df", hi_t, 1.5), _curve(ds, "df", lo_t, 1.5), nan_policy="omit").statistic
    rows.append(Comparison("n = 1.5: the same DF tendency with speed at both loads", "same tendency",
                           f"rho(DF at {hi_t:g}, DF at {lo_t:g}) = {same:.2f}", same > 0.5))
    for t in (hi_t, lo_t):
        df = _curve(ds, "df", t, 1.5)
        at = rpm[int(np.nanargmax(df))]
        rows.append(Comparison(f"n = 1.5, {t:g} N m: maximum DF in the resonance region",
                               f"{PAPER_REGION_BOUNDS_RPM[0]}-{PAPER_REGION_BOUNDS_RPM[1]} rpm",
                               f"max DF {np.nanmax(df):.3f} at {at:.0f} rpm", b[0] <= at <= b[1],
                               "" if b[0] <= at <= b[1] else
                               "sub-critical superharmonic resonances (r fm = fn) of the rectangular-wave "
                               "stiffness with Nh = 10 harmonics dominate; the paper's Nh is not stated"))
    v = analysis.pitch_line_velocity(model, rpm)
    kv, valid, _ = analysis.iso_kv(v, acc.C)
    above = float(np.mean(_curve(ds, "df", hi_t, 1.5)[valid] > kv[valid]))
    rows.append(Comparison(f"n = 1.5, {hi_t:g} N m: DF of the real gear above the ISO class curve (Fig 6)",
                           "DF > Kv", f"DF > Kv at {100 * above:.0f} % of speeds (C = {acc.C:.3f})", above > 0.9))
    return rows


def _exponent_checks(ds: xr.Dataset, model: Model, hi_t: float, lo_t: float) -> list[Comparison]:
    """The exponent's effect, the n = 1.0 peaks and contact loss (Figs 11-12)."""
    rows: list[Comparison] = []
    rpm = ds["rpm"].values
    b = analysis.region_bounds_rpm(model)
    res = (rpm > b[0]) & (rpm <= b[1])
    ratio_all = [np.nanmean(_curve(ds, "df", t, 1.0) / _curve(ds, "df", t, 1.5)) for t in (hi_t, lo_t)]
    ratio_res = [np.nanmean((_curve(ds, "df", t, 1.0) / _curve(ds, "df", t, 1.5))[res]) if res.any() else np.nan
                 for t in (hi_t, lo_t)]
    rows.append(Comparison("Smaller n gives larger DF, especially in the resonance region",
                           "DF(n=1.0) > DF(n=1.5)",
                           f"mean DF ratio n=1.0/n=1.5: {ratio_all[0]:.3f} / {ratio_all[1]:.3f} overall, "
                           f"{ratio_res[0]:.3f} / {ratio_res[1]:.3f} in the resonance region ({hi_t:g} / {lo_t:g} N m)",
                           all(r > 1 for r in ratio_all) and all(r > 1 for r in ratio_res if np.isfinite(r))))
    for t in (hi_t, lo_t):
        pk = _peaks(rpm, _curve(ds, "df", t, 1.0))
        found = []
        ok = True
        for p in PAPER_PEAKS_N1_RPM:
            if pk.size == 0:
                ok = False
                found.append("none")
                continue
            near = pk[np.argmin(abs(pk - p))]
            ok = ok and abs(near - p) <= 0.06 * p
            found.append(f"{near:.0f}")
        rows.append(Comparison(f"n = 1.0, {t:g} N m: resonance peaks near 490, 790, 1110 rpm (Figs 11-12)",
                               "490 / 790 / 1110 rpm", "nearest DF peaks " + " / ".join(found) + " rpm",
                               ok, "agreement within 6 %; superharmonic resonances r fm = fn at "
                               f"{60 * ds.attrs['natural_frequency_hz'] / (5 * model['gear.teeth'][0]):.0f} / "
                               f"{60 * ds.attrs['natural_frequency_hz'] / (3 * model['gear.teeth'][0]):.0f} / "
                               f"{60 * ds.attrs['natural_frequency_hz'] / (2 * model['gear.teeth'][0]):.0f} rpm (r = 5, 3, 2)"))
    for n, want in ((1.0, True), (1.5, False)):
        counts = {t: int((ds["contact_class"].sel(torque=t, **{EXP: n}) > 0).sum()) for t in (hi_t, lo_t)}
        has = any(c > 0 for c in counts.values())
        rows.append(Comparison(f"n = {n:g}: loss of contact {'exists' if want else 'does not occur'}",
                               "contact loss" if want else "no contact loss",
                               f"contact loss at {counts[hi_t]} ({hi_t:g} N m) and {counts[lo_t]} ({lo_t:g} N m) "
                               f"of {rpm.size} speeds", has == want,
                               "" if has == want else "the seed's TE gap reading with h1 = 8.5e-4 rad modulates "
                               "the backlash by +/-26 % per revolution; superharmonic resonances then separate the teeth"))
    return rows


def _order_checks(ds: xr.Dataset, hi_t: float, lo_t: float) -> list[Comparison]:
    """Shaft- and mesh-order trends with speed and load (Figs 8-10, 13-15)."""
    rows: list[Comparison] = []
    rpm = ds["rpm"].values
    labels = list(ds["order_label"].values)
    i_s, i_m = labels.index("shaft 1"), labels.index("mesh 1")

    def amp(t, n, i):
        return ds["order_amplitude"].sel(torque=t, **{EXP: n}).isel(order=i).values

    a1 = amp(hi_t, 1.5, i_s)
    cv = float(np.nanstd(a1) / np.nanmean(a1))
    rows.append(Comparison(f"n = 1.5, {hi_t:g} N m: shaft-order amplitude varies slightly with speed (Fig 8)",
                           "slight variation", f"coefficient of variation of shaft order 1: {cv:.3f}", cv < 0.2))
    k = max(1, rpm.size // 10)
    m1 = amp(hi_t, 1.5, i_m)
    low, high = np.nanmean(m1[:k]), np.nanmean(m1[-k:])
    peak_rpm = rpm[int(np.nanargmax(m1))]
    rows.append(Comparison(f"n = 1.5, {hi_t:g} N m: mesh-order amplitudes large at low speed, decreasing with speed",
                           "decrease with speed", f"mesh order 1: {low:.2e} rad (lowest 10 % of speeds) vs "
                           f"{high:.2e} rad (highest 10 %); largest at {peak_rpm:.0f} rpm", low > high))
    s_hi = float(np.nanmean(a1[-k:] / m1[-k:]))
    rows.append(Comparison("At high speed the DTE is dominated by the shaft order", "shaft order dominates",
                           f"shaft 1 / mesh 1 amplitude = {s_hi:.1f} at the highest 10 % of speeds", s_hi > 1))
    r_mesh = np.nanmedian(analysis.harmonic_ratio(m1, amp(lo_t, 1.5, i_m)))
    r_shaft = np.nanmedian(analysis.harmonic_ratio(a1, amp(lo_t, 1.5, i_s)))
    rows.append(Comparison(f"Lower load ({lo_t:g} N m): mesh-order amplitudes decrease obviously (Fig 9)",
                           "mesh orders smaller at low load",
                           f"median mesh-1 amplitude ratio {hi_t:g}/{lo_t:g} N m = {r_mesh:.2f}", r_mesh > 1.5))
    rows.append(Comparison("Shaft order slightly affected by load, mesh orders notably (Fig 10)",
                           "shaft ratio ~ 1, mesh ratio >> 1",
                           f"median ratios {hi_t:g}/{lo_t:g} N m: shaft 1 {r_shaft:.3f}, mesh 1 {r_mesh:.2f}",
                           abs(r_shaft - 1) < 0.2 and r_mesh > 2 * r_shaft))
    load_ratio = hi_t / lo_t
    mesh_ratios = [np.nanmedian(analysis.harmonic_ratio(amp(hi_t, 1.5, labels.index(f"mesh {r}")),
                                                       amp(lo_t, 1.5, labels.index(f"mesh {r}"))))
                   for r in (1, 2, 3) if f"mesh {r}" in labels]
    rows.append(Comparison("n = 1.5: mesh-harmonic ratios approximate the linear increase of load (Fig 10)",
                           f"~ {load_ratio:g}", "median ratios " + " / ".join(f"{x:.2f}" for x in mesh_ratios),
                           all(load_ratio / 2 <= x <= load_ratio * 2 for x in mesh_ratios),
                           "for n = 1.5 the Hertzian deflection grows as F^(2/3), so amplitudes driven by the "
                           "stiffness variation scale less than linearly with load"))
    if 1.0 in ds[EXP].values:
        loss = (ds["contact_class"].sel(torque=hi_t, **{EXP: 1.0}).values > 0) | \
               (ds["contact_class"].sel(torque=lo_t, **{EXP: 1.0}).values > 0)
        if loss.any():
            r1 = np.nanmedian(analysis.harmonic_ratio(amp(hi_t, 1.0, i_s), amp(lo_t, 1.0, i_s))[loss])
            rows.append(Comparison("n = 1.0: in the contact-loss area the shaft-order amplitudes at both loads "
                                   "are almost equal (Fig 15)", "ratio ~ 1",
                                   f"median shaft-1 ratio {r1:.3f} over {int(loss.sum())} speeds with contact loss",
                                   abs(r1 - 1) < 0.2))
    return rows


def comparison_table(rows: Sequence[Comparison]) -> str:
    lines = ["| # | what the paper states | paper | gearcore | verdict | note |", "|---|---|---|---|---|---|"]
    for i, r in enumerate(rows, 1):
        lines.append(f"| {i} | {r.statement} | {r.paper} | {r.gearcore} | {'agrees' if r.agrees else '**differs**'} "
                     f"| {r.note} |")
    return "\n".join(lines)
