"""report.md of a diagnosis, with its figures (matplotlib, PNG)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..io_atomic import write_text_atomic
from ..simulate import simulate
from ..plotting import save_png, subplots
from .diagnose import SIM_ATOL, SIM_RTOL, _bandlimit, explain, order_coefficients, residual_map
from .effects import effect_overrides


def write_report(doc: dict[str, Any], out: Path) -> Path:
    """report.md with figures (residual maps, spectra and synchronous averages, DF over speed) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    internal = doc["_internal"]
    recs, nominal, model, chosen = internal["records"], internal["nominal"], internal["model"], internal["chosen"]
    ext_model = model.with_overrides(effect_overrides(model, chosen.effect, chosen.params)) if chosen else None
    z1 = int(model["gear.teeth"][0])
    max_order = internal["map"].shape[1]
    labels = [f"{r.rpm:g} rpm {r.torque:g} Nm" for r in recs]

    sims_nom, sims_ext, res_ext = [], [], []
    for rec, rn in zip(recs, nominal):
        sn = rec.y - rn  # in-band nominal simulation
        sims_nom.append(sn)
        if ext_model is not None:
            r = simulate(ext_model, rec.rpm, rec.torque, revolutions=rec.revolutions, sample_interval_s=1 / rec.fs,
                         rtol=SIM_RTOL, atol=SIM_ATOL)
            y = r.dte[: rec.y.size]
            re = _bandlimit(rec.y - (y - y.mean()), rec.band)
            res_ext.append(re)
            sims_ext.append(rec.y - re)
    figs = []
    # residual maps before / after
    maps = [("nominal", internal["map"])]
    if res_ext:
        maps.append(("extended", residual_map(res_ext, recs, max_order)[0]))
    fig, axes = subplots(1, len(maps), figsize=(7 * len(maps), 0.35 * len(recs) + 2), squeeze=False)
    vmax = np.log10(max(internal["map"].max(), 10))
    for ax, (name, m) in zip(axes[0], maps):
        im = ax.imshow(np.log10(np.maximum(m, 1e-3)), aspect="auto", cmap="magma", vmin=0, vmax=vmax,
                       extent=(0.5, max_order + 0.5, len(recs) - 0.5, -0.5))
        ax.set_yticks(range(len(recs)), labels, fontsize=7)
        ax.set_xlabel("shaft order (-)")
        ax.set_title(f"residual / noise, {name} model (log10)")
        for k in (1, 2, 3):
            if k * z1 <= max_order:
                ax.axvline(k * z1, color="c", lw=0.5)
        fig.colorbar(im, ax=ax)
    figs.append(save_png(fig, out / "residual_map.png"))
    # telling point: the largest nominal residual
    i = int(np.argmax([np.mean(r ** 2) / rec.noise ** 2 for r, rec in zip(nominal, recs)]))
    rec = recs[i]
    fig, axes = subplots(1, 2, figsize=(13, 4))

    orders = np.arange(1, max_order + 1, dtype=float)
    for name, sig, style in (("measured", rec.y, "k-"), ("nominal", sims_nom[i], "b--")) + \
            ((("extended", sims_ext[i], "r:"),) if sims_ext else ()):
        c = np.abs(order_coefficients(_bandlimit(sig, rec.band), rec, orders))
        axes[0].semilogy(orders, c, style, lw=1, label=name)
        theta = (2 * np.pi * rec.rpm / 60.0 * rec.t) % (2 * np.pi)
        nb = 4 * z1
        b = np.minimum((theta / (2 * np.pi) * nb).astype(int), nb - 1)
        tsa = np.bincount(b, weights=sig, minlength=nb) / np.maximum(np.bincount(b, minlength=nb), 1)
        axes[1].plot(np.arange(nb) / nb * 360.0, tsa * 1e6, style, lw=1, label=name)
    axes[0].set_xlabel("shaft order (-)")
    axes[0].set_ylabel("DTE amplitude (rad)")
    axes[0].set_title(f"order spectrum, {labels[i]}")
    axes[1].set_xlabel("pinion angle (deg)")
    axes[1].set_ylabel("synchronous average DTE (urad)")
    axes[1].set_title("synchronous average")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    figs.append(save_png(fig, out / "spectra_and_tsa.png"))
    # DF against speed, nominal vs extended
    fig, ax = subplots(figsize=(7, 4.5))
    for tq in sorted(set(r.torque for r in recs)):
        sp = sorted(r.rpm for r in recs if r.torque == tq)
        dn = [simulate(model, s, tq).df for s in sp]
        ax.plot(sp, dn, "o-", label=f"nominal, {tq:g} N m")
        if ext_model is not None:
            de = [simulate(ext_model, s, tq).df for s in sp]
            ax.plot(sp, de, "s--", label=f"with {chosen.effect}, {tq:g} N m")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("dynamic factor DF (-)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    figs.append(save_png(fig, out / "df_nominal_extended.png"))
    d = doc["details"]
    rows = "\n".join(f"| {r['effect']} | {r['heldout_gain']:.3f} | {r['fit_gain']:.3f} | {r['bic']:.4g} | "
                     f"{', '.join(f'{k}={v:.4g}' if isinstance(v, float) else f'{k}={v}' for k, v in r['parameters'].items())} |"
                     for r in doc["ranking"])
    text = f"""# gearcore diagnosis

**Verdict: {doc['verdict']}** {doc['parameters'] if doc['parameters'] else ''}

{explain(doc)}

| residual | rad RMS |
|---|---|
| nominal | {doc['residual']['nominal']:.4g} |
| extended | {doc['residual']['extended']:.4g} |
| noise floor (from the data) | {doc['residual']['noise_floor']:.4g} |

Training points: {', '.join(d['training_points'])}; held-out: {', '.join(d['heldout_points'])}.

## Ranking of the catalogue

| effect | held-out gain | fit gain | BIC | parameters |
|---|---|---|---|---|
{rows}

## Figures

![residual map](residual_map.png)

![spectra and synchronous average](spectra_and_tsa.png)

![DF over speed](df_nominal_extended.png)

{d['simulations']} simulations, {d['simulation_cpu_s']:.1f} s of simulation CPU, {d['wall_s']:.1f} s wall.
"""
    write_text_atomic(out / "report.md", text)
    return out / "report.md"
