"""The paper's readings, tested: the study run under each alternative reading of the seed, and which
reading reproduces which of the paper's statements (``gearcore reproduce --readings``).

A *reading* is a set of model overrides (and keys removed) on the chen2014 preset: each choice that
docs/model.md marks as a reading of the paper, with its alternative. Every reading runs the same
lighter study (n = 1.5 and 1.0, 500 and 5000 N m, a coarser speed grid) and is checked against the
paper's statements by :func:`gearcore.study.paper.compare_with_paper`.
"""
from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import xarray as xr

from .. import _core
from ..io_atomic import write_text_atomic
from ..model import Model, load_model
from ..plotting import save_png, subplots
from ..sweep import sweep
from .paper import EXP, STUDY_RTOL, Comparison, compare_with_paper

#: transition width of the smoothed mesh-stiffness wave, in mesh periods (a tip-relief-like ramp)
SMOOTHED_TRANSITION_MESH_PERIODS = 0.1


@dataclass(frozen=True)
class Reading:
    """One reading of the paper: overrides of the chen2014 preset (dotted keys) and keys removed."""

    name: str
    description: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    remove: Sequence[str] = ()

    def model(self, base: Model) -> Model:
        return base.with_overrides(dict(self.overrides), remove=list(self.remove))


def _has_key(key: str) -> bool:
    return any(k["key"] == key for k in _core.config_keys())


def default_readings() -> list[Reading]:
    """The preset, each single alternative, and the combinations that the single runs suggest."""
    smooth = {"mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": SMOOTHED_TRANSITION_MESH_PERIODS}
    rows = [Reading("preset", "the chen2014 preset: Nh = 10, gap, continuous, viscous always, me quoted")]
    rows += [Reading(f"Nh={n}", f"{n} harmonics of the mesh-stiffness wave", {"mesh.stiffness_harmonics": n})
             for n in (1, 3, 5, 20)]
    rows += [
        Reading("shift", "static TE shifts both flanks (te.combine = shift) instead of widening the gap",
                {"te.combine": "shift"}),
        Reading("impact", "damping velocity held from the impact instant (contact.damping_velocity = impact)",
                {"contact.damping_velocity": "impact"}),
        Reading("mesh_only", "viscous damping only while in contact (mesh.viscous = mesh_only)",
                {"mesh.viscous": "mesh_only"}),
        Reading("me_derived", "equivalent mass derived from the inertias (4.1130 kg) instead of quoted",
                remove=("mesh.equivalent_mass_kg",)),
    ]
    if _has_key("mesh.stiffness_wave"):
        rows.append(Reading("smoothed", "mesh-stiffness wave with smoothed transitions "
                            f"({SMOOTHED_TRANSITION_MESH_PERIODS} mesh periods)", smooth))
    rows += [
        Reading("shift+Nh=1", "flanks shifted and only the fundamental of the stiffness wave",
                {"te.combine": "shift", "mesh.stiffness_harmonics": 1}),
        Reading("shift+Nh=3", "flanks shifted, 3 stiffness harmonics",
                {"te.combine": "shift", "mesh.stiffness_harmonics": 3}),
        Reading("shift+impact+mesh_only", "flanks shifted, impact damping velocity, viscous only in contact",
                {"te.combine": "shift", "contact.damping_velocity": "impact", "mesh.viscous": "mesh_only"}),
    ]
    if _has_key("mesh.stiffness_wave"):
        rows.append(Reading("shift+smoothed", "flanks shifted and a smoothed stiffness wave",
                            {"te.combine": "shift", **smooth}))
    return rows


@dataclass
class ReadingResult:
    reading: Reading
    rows: list[Comparison]
    dataset: xr.Dataset
    seconds: float

    @property
    def agree(self) -> int:
        return sum(r.agrees for r in self.rows)


def run_readings(readings: Sequence[Reading] | None = None, points: int = 120, workers: int | None = None,
                 progress: bool | None = None,
                 on_reading: Callable[[ReadingResult], None] | None = None) -> list[ReadingResult]:
    """Run the lighter study (``points`` speeds over 50-3000 rpm; n = 1.5 and 1.0; 500 and 5000 N m)
    for each reading and check it against the paper's statements."""
    base = load_model("chen2014")
    rpm = np.linspace(50.0, 3000.0, points)
    out: list[ReadingResult] = []
    for reading in readings or default_readings():
        model = reading.model(base)
        t0 = time.perf_counter()
        ds = sweep(model, rpm, [500.0, 5000.0], {EXP: [1.5, 1.0]}, workers=workers, progress=progress,
                   rtol=STUDY_RTOL, atol=STUDY_RTOL * 1e-2)
        res = ReadingResult(reading, compare_with_paper(ds, model), ds, time.perf_counter() - t0)
        out.append(res)
        if on_reading:
            on_reading(res)
    return out


def readings_csv(results: Sequence[ReadingResult]) -> str:
    """reading x statement: verdict and the figure measured."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["reading", "statement_index", "statement", "paper", "gearcore", "verdict", "failed_points"])
    for res in results:
        failed = int((res.dataset["status"] == 1).sum())
        for i, row in enumerate(res.rows, 1):
            w.writerow([res.reading.name, i, row.statement, row.paper, row.gearcore,
                        "agrees" if row.agrees else "differs", failed])
    return buf.getvalue()


def _statements(results: Sequence[ReadingResult]) -> list[str]:
    seen: list[str] = []
    for res in results:
        seen += [r.statement for r in res.rows if r.statement not in seen]
    return seen


def readings_markdown(results: Sequence[ReadingResult], figure: str | None = None) -> str:
    """The table (statements x readings), the best reading, and the statements no reading reproduces."""
    statements = _statements(results)
    by = [{r.statement: r for r in res.rows} for res in results]
    names = [res.reading.name for res in results]
    lines = ["# The paper's readings, tested", "",
             f"{len(results)} readings of the seed, each the study on {results[0].dataset['rpm'].size} speeds "
             "(50-3000 rpm), n = 1.5 and 1.0, 500 and 5000 N m, checked against the paper's statements.", "",
             "| reading | what changes | agrees | points failed | run s |", "|---|---|---|---|---|"]
    for res in results:
        lines.append(f"| {res.reading.name} | {res.reading.description} | {res.agree} of {len(res.rows)} | "
                     f"{int((res.dataset['status'] == 1).sum())} | {res.seconds:.1f} |")
    lines += ["", "| # | statement | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for i, s in enumerate(statements, 1):
        marks = ["yes" if s in b and b[s].agrees else ("**no**" if s in b else "-") for b in by]
        lines.append(f"| {i} | {s} | " + " | ".join(marks) + " |")
    best = max(results, key=lambda r: r.agree)
    lines += ["", f"**Best reading: {best.reading.name}** ({best.reading.description}), "
              f"{best.agree} of {len(best.rows)} statements.", ""]
    never = [s for s in statements if not any(s in b and b[s].agrees for b in by)]
    lines += ["## Statements that no reading reproduces", ""]
    if not never:
        lines.append("None: every statement is reproduced by at least one reading.")
    for s in never:
        lines.append(f"- **{s}** (paper: {next(b[s].paper for b in by if s in b)}). Measured: " +
                     "; ".join(f"{n}: {b[s].gearcore}" for n, b in zip(names, by) if s in b) + ".")
        note = next((b[s].note for b in by if s in b and b[s].note), "")
        if note:
            lines.append(f"  The study's note on the preset: {note}")
    if figure:
        lines += ["", f"![DF against speed for each reading]({figure})", ""]
    return "\n".join(lines) + "\n"


def readings_figure(results: Sequence[ReadingResult], path: Path) -> Path:
    """DF against speed for each reading, one panel per reading, the four curves of the study in each."""
    cols = 4
    rows = -(-len(results) // cols)
    fig, axes = subplots(rows, cols, figsize=(4.0 * cols, 2.8 * rows), sharex=True, sharey=True, squeeze=False)
    for ax, res in zip(axes.ravel(), results):
        ds = res.dataset
        for n, style in ((1.5, "-"), (1.0, "--")):
            for t, colour in ((5000.0, "C0"), (500.0, "C3")):
                ax.plot(ds["rpm"], ds["df"].sel(torque=t, **{EXP: n}), style, color=colour, lw=0.9,
                        label=f"n = {n:g}, {t:g} N m")
        ax.set_title(f"{res.reading.name}: {res.agree}/{len(res.rows)}", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(results):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("pinion speed, rpm")
    for ax in axes[:, 0]:
        ax.set_ylabel("DF")
    axes[0, 0].legend(fontsize=7)
    return save_png(fig, path)


def write_readings(out: Path, results: Sequence[ReadingResult]) -> list[Path]:
    """readings.csv, readings.md and readings_df.png in ``out``, each written whole."""
    out.mkdir(parents=True, exist_ok=True)
    fig = readings_figure(results, out / "readings_df.png")
    paths = [fig, out / "readings.csv", out / "readings.md"]
    write_text_atomic(paths[1], readings_csv(results))
    write_text_atomic(paths[2], readings_markdown(results, fig.name))
    return paths


def readings(out: Path, points: int = 120, workers: int | None = None, progress: bool | None = None,
             which: Sequence[Reading] | None = None) -> dict[str, Any]:
    """Run every reading (default: :func:`default_readings`) and write readings.csv, readings.md and
    readings_df.png into ``out``; returns a summary. ``points``: the number of speeds of each
    reading's study, evenly spaced over 50-3000 rpm."""
    t0 = time.perf_counter()
    results = run_readings(which, points=points, workers=workers, progress=progress)
    write_readings(out, results)
    best = max(results, key=lambda r: r.agree)
    return {"readings": len(results), "statements": len(_statements(results)), "best": best.reading.name,
            "best_agree": best.agree, "wall_s": time.perf_counter() - t0}


__all__ = ["Reading", "ReadingResult", "default_readings", "readings", "readings_csv", "readings_markdown",
           "run_readings", "write_readings"]
