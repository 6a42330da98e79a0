"""report.md of a :class:`~gearcore.diagnosis.result.Diagnosis`, with its figures. It renders what
the diagnosis holds and simulates nothing again."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from ..io_atomic import write_text_atomic
from . import figures


def _params(p: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v:.5g}" if isinstance(v, float) else f"{k} = {v}" for k, v in p.items())


def _num(v: Any) -> str:
    return "n/a" if v is None else f"{v:.4g}"


def write_report(d: Any, out: Path) -> Path:
    """report.md and its figures (PNG) in folder ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures.residuals(d, out / "residuals.png")
    figures.contributions(d, out / "contributions.png")
    figures.speed(d, out / "speed.png")
    causes = "\n".join(f"| {k + 1} | {c['effect']} | {_params(c['parameters'])} | {_num(c.get('heldout_gain'))} | "
                       f"{_params(c.get('uncertainty', {}))} |" for k, c in enumerate(d.causes)) or "| - | none | | | |"
    ranking = "\n".join(f"| {r['effect']} | {_num(r['heldout_gain'])} | {_num(r['fit_gain'])} | {_params(r['parameters'])} |"
                        for r in d.ranking)
    warnings = "\n".join(f"- {w}" for w in d.warnings) or "- none"
    text = f"""# gearcore diagnosis

**Verdict: {d.verdict}** — complete: {'yes' if d.complete else 'no'}

{d.explain()}

## Causes, in the order they were added

| # | effect | parameters | held-out gain | 1-sigma |
|---|---|---|---|---|
{causes}

| residual | rad RMS | / noise floor |
|---|---|---|
| nominal | {_num(d.residual['nominal'])} | {_num(d.level['nominal'])} |
| with the causes | {_num(d.residual['extended'])} | {_num(d.level['extended'])} |
| noise floor (from the data, per band) | {_num(d.residual['noise_floor'])} | 1 |

Whiteness of what remains (-ln of the Bonferroni p-value of its strongest bin or 16-bin group; white below 14): nominal {_num(d.whiteness['nominal'])}, with the causes {_num(d.whiteness['extended'])}.

## Candidates of the first step

| effect | held-out gain | fit gain | parameters |
|---|---|---|---|
{ranking}

## Warnings

{warnings}

## Figures

![residual before and after each cause](residuals.png)

![each cause's contribution per point](contributions.png)

![measured speed per point](speed.png)

Training points: {', '.join(d.training)}; held out: {', '.join(d.heldout)}.
{d.simulations} simulations ({d.passes:.1f} per point), {d.simulation_cpu_s:.1f} s of simulation CPU, {d.wall_s:.1f} s wall.
"""
    write_text_atomic(out / "report.md", text)
    return out / "report.md"
