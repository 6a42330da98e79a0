"""The result of a diagnosis: :class:`Diagnosis`, its JSON (gearcore-diagnosis/2, strict: no NaN
or Infinity, null where nothing could be computed) and its plain-language explanation."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .compare import fitness, spectral_check, strongest_line, whiteness

if TYPE_CHECKING:
    from .fit import Cause, Problem

FORMAT = "gearcore-diagnosis/2"


@dataclass
class StepRecord:
    """The candidates fitted at one selection step: (effect, parameters, held-out gain, fit gain, chi2)."""

    causes_before: int
    candidates: list[tuple[str, dict[str, Any], float | None, float | None, float]]


def clean(v: Any) -> Any:
    """JSON-safe: numpy scalars to Python, NaN/inf to None, recursively."""
    if isinstance(v, dict):
        return {str(k): clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [clean(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(float(v)) else None
    return v


@dataclass
class Diagnosis:
    """What a diagnosis found. ``to_json()`` writes it; ``plot_*`` draw its figures."""

    verdict: str
    causes: list[dict[str, Any]]
    complete: bool
    indistinguishable: list[list[str]]
    separating: dict[str, str]
    speed: dict[str, dict[str, float]]       #: per file its speeds in rev/min (nominal, measured, range); drift dimensionless
    warnings: list[str]
    not_identifiable: dict[str, str]
    residual: dict[str, float | None]        #: band-limited RMS of the DTE residual, rad: nominal, extended, noise floor, held-out
    level: dict[str, float | None]           #: residual RMS over the noise floor (dimensionless, 1 at the floor)
    whiteness: dict[str, float | None]       #: -ln of the Bonferroni p-value of the whiteness tests (dimensionless)
    ranking: list[dict[str, Any]]
    training: list[str]
    heldout: list[str]
    simulations: int                         #: number of simulations run
    points: int                              #: number of operating points (records) diagnosed
    wall_s: float
    simulation_cpu_s: float
    model_name: str
    #: what is wrong in the measurement chain itself (an encoder's scale: the ratio check), each
    #: {"finding", "file", "measured_ratio", "expected_ratio", "encoder", "counts_per_rev",
    #: "counts_per_rev_fix", "scale_fix", "message"}
    measurement_chain: list[dict[str, Any]] = field(default_factory=list)
    #: when what remains is not white: its most significant line (compare.strongest_line)
    remaining_line: dict[str, Any] | None = None
    #: records compared only statistically (their response is not periodic: Problem.find_aperiodic),
    #: each {"file", "why", "nonperiodicity", "simulated_aperiodic": {"nominal", "causes"},
    #: "nominal": check, "causes": check, "agrees"}, a check {"chi2", "bands", "minus_ln_p", "power_ratio"}
    statistical_records: list[dict[str, Any]] = field(default_factory=list)
    #: records far off the others, simulated again from the states the set's other records of the
    #: same load end in (responses.choose_responses), with the nominal model and with the causes: each
    #: {"file", "rpm", "torque_Nm", "level_before", "started_from", "started_from_rpm", "history",
    #: "changed", "level", "stage"}
    responses: list[dict[str, Any]] = field(default_factory=list)
    #: arrays for the figures (not written): records, residuals before and after each cause
    data: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def parameters(self) -> dict[str, Any]:
        return self.causes[0]["parameters"] if self.causes else {}

    @property
    def passes(self) -> float:
        """Simulations per operating point."""
        return self.simulations / self.points if self.points else 0.0

    def to_dict(self) -> dict[str, Any]:
        first = self.causes[0] if self.causes else None
        gain_all = None
        if self.residual.get("nominal") and self.residual.get("extended") is not None and self.causes:
            gain_all = 1.0 - self.residual["extended_heldout"] / self.residual["nominal_heldout"] \
                if self.residual.get("nominal_heldout") else None
        doc = {
            "format": FORMAT, "verdict": self.verdict,
            "parameters": first["parameters"] if first else {},
            "uncertainty": first.get("uncertainty", {}) if first else {},
            "gain": {"fit": first.get("fit_gain") if first else 0.0, "heldout": gain_all if first else 0.0},
            "residual": {"nominal": self.residual.get("nominal"), "extended": self.residual.get("extended"),
                         "noise_floor": self.residual.get("noise_floor")},
            "ranking": self.ranking, "causes": self.causes, "complete": self.complete,
            "indistinguishable": self.indistinguishable, "separating_measurements": self.separating,
            "not_identifiable": self.not_identifiable, "speed": self.speed, "warnings": self.warnings,
            "measurement_chain": self.measurement_chain,
            "details": {"model": self.model_name, "points": self.points, "training": self.training,
                        "heldout": self.heldout, "level_over_noise": self.level, "whiteness": self.whiteness,
                        "simulations": self.simulations, "simulations_per_point": self.passes,
                        "simulation_cpu_s": self.simulation_cpu_s, "wall_s": self.wall_s,
                        "remaining_line": self.remaining_line,
                        "statistical_records": self.statistical_records,
                        "coexisting_responses": self.responses,
                        "residual_heldout": {"nominal": self.residual.get("nominal_heldout"),
                                             "extended": self.residual.get("extended_heldout")}},
        }
        return clean(doc)

    def to_json(self, indent: int | None = 2) -> str:
        """The gearcore-diagnosis/2 document (strict JSON: allow_nan=False);
        ``indent``: the number of spaces per nesting level (None: one line)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def explain(self) -> str:
        """A plain-language paragraph: what the model missed, the causes, what remains."""
        r, lv = self.residual, self.level
        if self.measurement_chain:
            text = ("The measurement chain is inconsistent, so the set was not compared with the model: "
                    + " ".join(f["message"] for f in self.measurement_chain))
            return text
        if self.verdict == "none":
            text = (f"The nominal model explains the measurement: what remains ({_g(r['nominal'])} rad RMS) is "
                    f"{_g(lv['nominal'], 3)} times the noise floor measured from the data ({_g(r['noise_floor'])} rad) "
                    f"and white. No extension is needed.")
        elif self.verdict == "unexplained":
            text = (f"The nominal model misses the measurement ({_g(r['nominal'])} rad RMS, {_g(lv['nominal'], 3)} x the "
                    f"noise floor), and no effect of the catalogue explains it on data the fits did not see.")
        else:
            parts = [f"{c['effect']} ({params_text(c['parameters'])}; held-out gain {_g(c.get('heldout_gain'), 2)})"
                     for c in self.causes]
            text = (f"The nominal model misses the measurement by {_g(r['nominal'])} rad RMS, {_g(lv['nominal'], 3)} x "
                    f"the noise floor of {_g(r['noise_floor'])} rad. Causes found, in order: " + "; ".join(parts) + ". "
                    f"With them {_g(r['extended'])} rad remains, {_g(lv['extended'], 3)} x the noise floor: "
                    + ("that is the noise, the explanation is complete." if self.complete else
                       "well above the noise or not white, so something the catalogue does not hold is still there "
                       "(complete: false)."))
        if self.remaining_line and not self.complete:
            text += " " + _remaining_text(self.remaining_line)
        if self.statistical_records:
            text += " " + _statistical_text(self.statistical_records)
        for pair in self.indistinguishable:
            key = "/".join(pair)
            text += (f" {pair[0]} and {pair[1]} fit these data equally well; to separate them: "
                     f"{self.separating.get(key, 'another operating point')}.")
        for name, why in self.not_identifiable.items():
            text += f" {name}: {why}."
        return text

    @classmethod
    def measurement_chain_error(cls, ms: Any, checks: Sequence[Any], model_name: str, wall_s: float) -> "Diagnosis":
        """The diagnosis of a set whose angle ratio is off z2/z1: ``unexplained``, not complete, the
        ratio checks as ``measurement_chain`` findings and warnings (nothing is simulated: every
        angle of such a set is off by the scale error, far beyond any effect of the catalogue)."""
        found = []
        for c in checks:
            found.append({"finding": "encoder_scale", "file": c.file, "measured_ratio": c.measured_ratio,
                          "expected_ratio": c.expected_ratio, "deviation": c.deviation, "encoder": c.faulty_encoder,
                          "counts_per_rev": list(ms.counts_per_rev) if ms.counts_per_rev else None,
                          "counts_per_rev_fix": list(c.counts_per_rev_fix) if c.counts_per_rev_fix else None,
                          "scale_fix": list(c.scale_fix), "message": c.message})
        warnings = [c.message for c in checks] + [
            "not diagnosed: the measurement chain is inconsistent (see measurement_chain); fix counts_per_rev in the "
            "manifest, or read the set with read_measurement(path, scale=<the check's scale_fix>), and diagnose again"]
        none = {"nominal": None, "extended": None}
        return cls(verdict="unexplained", causes=[], complete=False, indistinguishable=[], separating={},
                   speed={p.file: {"nominal_rpm": p.nominal_rpm, "measured_rpm": p.rpm} for p in ms.points},
                   warnings=warnings, not_identifiable={}, residual={**none, "noise_floor": None},
                   level=dict(none), whiteness=dict(none), ranking=[], training=[], heldout=[], simulations=0,
                   points=len(ms.points), wall_s=wall_s, simulation_cpu_s=0.0, model_name=model_name,
                   measurement_chain=found)

    @classmethod
    def build(cls, problem: "Problem", causes: Sequence["Cause"], run: Any, wall_s: float, level_limit: float,
              white_limit: float) -> "Diagnosis":
        """The diagnosis of ``problem`` with the selected ``causes``: complete when the residual's
        level is below ``level_limit`` (RMS over the noise floor, dimensionless) and its whiteness
        below ``white_limit`` (-ln p, dimensionless), and every statistically compared record agrees;
        ``wall_s``: the diagnosis's wall time."""
        res = _stage_residuals(problem, causes, getattr(run, "stage_residuals", {}))
        fit_all = [fitness(r, problem.blocks) for r in res]
        fit_held = [fitness(r, problem.held_blocks) for r in res]
        teeth = (int(problem.model["gear.teeth"][0]), int(problem.model["gear.teeth"][1]))
        white = [whiteness(r, problem.blocks, problem.recs, teeth) for r in res]
        floor_band = math.sqrt(float(np.mean([problem.recs[b.rec].noise.band_rms(b.freqs, b.stop - b.start) ** 2
                                              for b in problem.blocks])))
        complete = fit_all[-1].level < level_limit and white[-1] < white_limit
        statistical = _statistical_records(problem, causes, res, white_limit)
        warnings = list(run.warnings)
        for s in statistical:
            c = s["causes"]
            if c is None:
                warnings.append(f"{s['file']}: compared statistically: the causes' simulation there failed; the "
                                f"explanation cannot be complete")
            elif not s["agrees"]:
                warnings.append(f"{s['file']}: compared statistically, its spectrum disagrees with the causes' (band "
                                f"chi2 {c['chi2']:.4g} over {c['bands']} bands, -ln p = {c['minus_ln_p']:.3g}, power "
                                f"measured / predicted {c['power_ratio']:.3g}): the explanation is not complete")
        complete = complete and all(s["agrees"] for s in statistical)
        line = None
        if white[-1] >= white_limit:
            line = strongest_line(res[-1], problem.blocks, problem.recs, int(problem.model["gear.teeth"][0]),
                                  int(problem.model["gear.teeth"][1]))
        verdict = causes[0].name if causes else ("none" if complete else "unexplained")
        ranking = []
        if run.steps:
            for name, params, hg, fg, chi in run.steps[0].candidates:
                ranking.append({"effect": name, "heldout_gain": hg, "fit_gain": fg, "bic": chi, "parameters": params})
        return cls(
            verdict=verdict,
            causes=[{"effect": c.name, "parameters": dict(c.params), "uncertainty": dict(c.uncertainty),
                     "heldout_gain": c.heldout_gain, "fit_gain": c.fit_gain} for c in causes],
            complete=bool(complete), indistinguishable=run.indistinguishable, separating=run.separating,
            speed={r.file: _speed(r) for r in problem.recs},
            warnings=warnings, not_identifiable=dict(run.not_identifiable),
            residual={"nominal": fit_all[0].rms, "extended": fit_all[-1].rms, "noise_floor": floor_band,
                      "nominal_heldout": fit_held[0].rms, "extended_heldout": fit_held[-1].rms},
            level={"nominal": fit_all[0].level, "extended": fit_all[-1].level},
            whiteness={"nominal": white[0], "extended": white[-1]},
            ranking=ranking,
            training=[problem.recs[i].file for i in problem.train_idx],
            heldout=[problem.recs[i].file for i in problem.held_idx],
            simulations=problem.ev.calls, points=len(problem.recs), wall_s=wall_s,
            simulation_cpu_s=problem.ev.cpu_s, model_name=problem.model.name,
            remaining_line=line,
            statistical_records=statistical,
            responses=list(getattr(run, "responses", [])),
            data={"records": problem.recs, "blocks": problem.blocks, "residuals": res, "model": problem.model,
                  "causes": list(causes)},
        )

    # figures (gearcore.diagnosis.figures) ---------------------------------------------------
    def plot_residuals(self, path: Any = None) -> Any:
        from . import figures

        return figures.residuals(self, path)

    def plot_contributions(self, path: Any = None) -> Any:
        from . import figures

        return figures.contributions(self, path)

    def plot_speed(self, path: Any = None) -> Any:
        from . import figures

        return figures.speed(self, path)


def _stage_residuals(problem: "Problem", causes: Sequence["Cause"], kept: dict[int, Any]) -> list[Any]:
    """The residual on every record with the first k causes, k = 0 .. len(causes): those the
    selection kept (the first k causes as they stood when the next was sought; the last, all
    causes at their final values), the others simulated (one batch)."""
    missing = [k for k in range(len(causes) + 1) if k not in kept]
    made = problem.residuals_many([list(causes[:k]) for k in missing], problem.all_idx) if missing else []
    got = dict(zip(missing, made))
    return [kept[k] if k in kept else got[k] for k in range(len(causes) + 1)]


def _statistical_records(problem: "Problem", causes: Sequence["Cause"], res: list[Any],
                         white_limit: float) -> list[dict[str, Any]]:
    """The records compared only statistically (Problem.statistical), each with its spectrum
    compared (compare.spectral_check) with the nominal model's and with the causes'; it agrees when
    the causes' check is below ``white_limit`` in -ln p, Bonferroni over these records."""
    out = []
    n = len(problem.statistical)
    models = {"causes": problem.model_of(causes)}
    for i, why in sorted(problem.statistical.items()):
        r = problem.recs[i]
        checks: dict[str, Any] = {}
        for k, stage in (("nominal", res[0]), ("causes", res[-1])):
            left = stage.get(i)
            c = None if left is None else spectral_check(r, r.y, r.y - left)
            checks[k] = None if c is None else {"chi2": c.chi2, "bands": c.bands, "minus_ln_p": c.minus_ln_p,
                                                 "power_ratio": c.power_ratio}
        flags: dict[str, bool | None] = {"nominal": bool(why["nominal_aperiodic"])}   # as found before any fit
        info = problem.ev.info(models["causes"], i) if models["causes"] is not None else None
        flags["causes"] = None if info is None else bool(info.get("aperiodic"))
        c = checks["causes"]
        agrees = c is not None and c["minus_ln_p"] - math.log(max(n, 1)) < white_limit
        reason = ("the measurement does not repeat from one revolution to the next" if why["nonperiodicity"] is not None
                  else "the nominal simulation is not periodic (the record is too short to test)")
        out.append({"file": r.file, "why": reason, "nonperiodicity": why["nonperiodicity"],
                    "simulated_aperiodic": flags, "nominal": checks["nominal"], "causes": c, "agrees": bool(agrees)})
    return out


def _statistical_text(records: list[dict[str, Any]]) -> str:
    """The records compared by their spectra, in words."""
    files = ", ".join(s["file"] for s in records)
    agree = [s["file"] for s in records if s["agrees"]]
    text = (f"{files}: not periodic (the response there depends on the transient's details), compared by the band "
            f"powers of their spectra, not sample by sample, and left out of the held-out scoring")
    if len(agree) == len(records):
        return text + "; their spectra agree with the causes'."
    return text + f"; {'the spectra of ' + ', '.join(agree) + ' agree' if agree else 'no spectrum agrees'} with the causes'."


def _speed(r: Any) -> dict[str, Any]:
    """A record's speeds: nominal, measured, and (angles sets) the range within the record and its
    drift, (highest − lowest) / 2 / measured."""
    out: dict[str, Any] = {"nominal_rpm": r.rpm_nominal, "measured_rpm": r.rpm}
    if r.speed_range_rpm is not None:
        lo, hi = r.speed_range_rpm
        out.update({"min_rpm": lo, "max_rpm": hi, "drift": 0.5 * (hi - lo) / r.rpm, "source": "pinion encoder"})
    elif getattr(r, "drift", 0.0):
        out["speed_drift"] = r.drift  # relative change from the first sample to the last, measured
    return out


def _remaining_text(line: dict[str, Any]) -> str:
    """What makes the remainder not white, in words."""
    where = (f"mesh harmonic {line['mesh_harmonic']}" if line.get("mesh_harmonic") else
             f"pinion order {_g(line['pinion_order'], 4)}")
    sync = line.get("synchronous")
    kind = (f"synchronous with the {sync}" if sync else "not synchronous with either shaft") \
        if "synchronous" in line else ""
    return (f"Its strongest line is at {_g(line['frequency_hz'], 5)} Hz in {line['file']} ({where}"
            f"{'; ' + kind if kind else ''}), {_g(line['power_over_noise'], 3)} x the noise power there "
            f"(-ln p = {_g(line['minus_ln_p'], 3)}): the causes named do not account for it.")


def _g(v: Any, digits: int = 3) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def params_text(p: dict[str, Any]) -> str:
    """Parameters as 'name = value, ...' (floats to 4 digits)."""
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in p.items())
