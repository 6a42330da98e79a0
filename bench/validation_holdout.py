"""Hold-out validation sets, made apart from the fit: the kinds of the rig cases with other values,
and the kinds the rig cases lack (outside `make test`).

Every set is made by the synthetic rig (gearcore.synth: its own reading of the model keys, its own
sensor chain and time base, nothing from gearcore.diagnosis) with real-rig behaviours: a ripple
fixed in Hz whose phase is the rig clock's in every record, a speed off the manifest and drifting,
records that start after the marker, coloured noise, a band limit, time stamps rounded to the
decimals a DAQ prints, and two encoders' counts. The values are drawn from physical ranges by
``--seed`` (fixed by default), so the sets are other values than ../shared/rig-cases's and than the
own suite's, and a new seed gives new ones. Each folder gets its set; ``truth.json`` in the
rig-cases format (gearcore.synth.judge) lists what a diagnosis must say:

    .venv/bin/python bench/validation_holdout.py                       # write /work/holdout-sets
    .venv/bin/python bench/validation_rig_cases.py --sets /work/holdout-sets \\
        --out bench/validation_holdout_results --title "gearcore diagnose on the hold-out sets"

Kinds (one set each, in this order; ``--count`` takes the first N, more than 13 repeats with new
draws): a tooth fault, ripples in Hz (below and above 1 kHz), a shaft mode, a stiffness scale, a
null set with speed error, drift and red noise, runout with a ripple, a damping ratio from a late
start, two encoders' counts (2^24 a revolution, with an index: a fault rising slowly and ending
abruptly; without an index: a rectangular fault), another gear pair (z1 != z2) with a gear-shaft
runout and a triangular gear-tooth fault, and two causes outside the catalogue (a hysteretic
shaft; a mesh stiffness that grows with the load).
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gearcore.io_atomic import write_text_atomic
from gearcore.model import Model, load_model
from gearcore.synth import (Cause, OperatingPointLaw, SensorChain, hysteretic_shaft_damping, phase_per_record, synth,
                            write_synth, write_synth_angles)

SPEEDS_RPM = tuple(float(v) for v in np.linspace(400.0, 2800.0, 9))
TORQUES_NM = (500.0, 5000.0)
FS_HZ = 25600.0
WHITE_NOISE_RAD = 2e-7
KINDS = ("tooth_fault", "ripple_low", "ripple_high", "shaft", "stiffness", "null", "runout_ripple", "damping_late",
         "counts_index", "counts_no_index", "other_pair", "hysteretic_shaft", "load_stiffness")


@dataclass
class HoldoutSet:
    """One hold-out set: what the synthetic rig makes, and what a diagnosis must say."""

    name: str
    kind: str
    causes: list[Cause]
    sensor: SensorChain
    expected: dict[str, Any]
    verdict: str
    model: Model
    revolutions: int = 2
    angles: dict[str, Any] | None = None     #: {"counts_per_rev": (c1, c2), "reference": ...} for a counts set
    formats: tuple[str, str] | None = None   #: (t, value) printf formats the DAQ writes, None: exact
    point_laws: list[OperatingPointLaw] = field(default_factory=list)
    note: str = ""


def _u(rng: np.random.Generator, lo: float, hi: float, digits: int = 4) -> float:
    return float(round(rng.uniform(lo, hi), digits))


def _rig(rng: np.random.Generator, **kw: Any) -> SensorChain:
    """A rig's chain: speed a little off and drifting, the DAQ's anti-alias filter or none."""
    base = dict(fs_hz=FS_HZ, noise_rad=WHITE_NOISE_RAD, speed_error=_u(rng, -3e-4, 3e-4, 6),
                speed_drift=_u(rng, -2e-4, 2e-4, 6), anti_alias=str(rng.choice(["zero_phase", "none"])))
    base.update(kw)
    return SensorChain(**base)


def draw(kind: str, rng: np.random.Generator, seed: int, nominal: Model) -> HoldoutSet:
    """One set of ``kind`` with values drawn by ``rng`` (physical ranges, away from the nominal model)."""
    z1 = int(nominal["gear.teeth"][0])
    xi0 = float(nominal["mesh.damping_ratio"])
    rounded = ("%.9f", "%.6e")
    if kind == "tooth_fault":
        tooth, depth, width = int(rng.integers(0, z1)), _u(rng, 0.05, 0.12), _u(rng, 0.8, 1.8, 2)
        return HoldoutSet("", kind, [Cause("tooth_fault", {"tooth": tooth, "depth": depth, "width": width})],
                          _rig(rng), {"tooth": tooth}, "tooth_fault", nominal, formats=rounded)
    if kind in ("ripple_low", "ripple_high"):
        f = _u(rng, 40.0, 130.0, 1) if kind == "ripple_low" else _u(rng, 1050.0, 1900.0, 0)
        a = _u(rng, 0.02, 0.04, 3)
        cause = Cause("torque_ripple", {"frequency_hz": f, "amplitude": a},
                      point_keys=phase_per_record("effects.torque_ripple.phase_rad", seed))
        sensor = _rig(rng, start_time_s=_u(rng, 0.0, 0.005, 5)) if kind == "ripple_low" else \
            _rig(rng, coloured_noise_rad=1e-7, coloured_noise_kind="lowpass", coloured_corner_hz=50.0)
        return HoldoutSet("", kind, [cause], sensor, {"frequency_hz": f}, "torque_ripple", nominal,
                          note="the ripple's phase is its own in every record (the rig's clock)")
    if kind == "shaft":
        f, r = _u(rng, 450.0, 1300.0, 1), _u(rng, 0.8, 3.0, 2)
        return HoldoutSet("", kind, [Cause("shaft_compliance", {"frequency_hz": f, "inertia_ratio": r})], _rig(rng),
                          {"frequency_hz": f}, "shaft_compliance", nominal, formats=rounded)
    if kind == "stiffness":
        s = _u(rng, 0.85, 0.94, 3) if rng.uniform() < 0.5 else _u(rng, 1.06, 1.15, 3)
        xi = xi0 / math.sqrt(s)   # the rig keeps its viscous coefficient, as the rig cases' k0_scale does
        return HoldoutSet("", kind, [Cause("mesh_stiffness", {"scale": s}), Cause("damping", {"xi": xi})], _rig(rng),
                          {"scale": s, "optional": {"damping": {"xi": xi}}}, "mesh_stiffness", nominal,
                          note="viscous coefficient kept: xi = xi0 / sqrt(scale), named or not")
    if kind == "null":
        return HoldoutSet("", kind, [], _rig(rng, coloured_noise_rad=_u(rng, 0.8e-7, 1.6e-7, 9),
                                             coloured_noise_kind="lowpass", coloured_corner_hz=200.0,
                                             start_time_s=_u(rng, 0.0, 0.003, 5)), {}, "none", nominal,
                          formats=rounded)
    if kind == "runout_ripple":
        order, amp, f = int(rng.integers(2, 8)), _u(rng, 1e-5, 3e-5, 7), _u(rng, 35.0, 160.0, 1)
        causes = [Cause("runout", {"order": order, "amplitude": amp, "phase": _u(rng, -3, 3, 2)}),
                  Cause("torque_ripple", {"frequency_hz": f, "amplitude": _u(rng, 0.025, 0.04, 3)},
                        point_keys=phase_per_record("effects.torque_ripple.phase_rad", seed + 1))]
        return HoldoutSet("", kind, causes, _rig(rng), {"causes": {"runout": {"order": order},
                                                                   "torque_ripple": {"frequency_hz": f}}},
                          "runout+torque_ripple", nominal)
    if kind == "damping_late":
        xi = _u(rng, 0.045, 0.055, 4) if rng.uniform() < 0.5 else _u(rng, 0.085, 0.11, 4)
        return HoldoutSet("", kind, [Cause("damping", {"xi": xi})], _rig(rng, start_time_s=_u(rng, 0.002, 0.008, 5)),
                          {"xi": xi}, "damping", nominal, formats=rounded)
    if kind in ("counts_index", "counts_no_index"):
        tooth, depth = int(rng.integers(0, z1)), _u(rng, 0.07, 0.13, 3)
        if kind == "counts_index":   # a slow rise and an abrupt end: the model's asymmetric window peaking late
            keys = {"effects.tooth_fault.window": "asymmetric", "effects.tooth_fault.peak_fraction": 0.9}
            width, noise, ref = _u(rng, 1.2, 1.8, 2), 1e-7, "index"
        else:
            keys = {"effects.tooth_fault.window": "rectangular"}
            width, noise, ref = _u(rng, 0.6, 1.2, 2), 0.0, "none"
        cause = Cause("tooth_fault", {"tooth": tooth, "depth": depth, "width": width}, keys=keys)
        sensor = _rig(rng, noise_rad=noise, dc_offset_rad=0.0, anti_alias="none")
        return HoldoutSet("", kind, [cause], sensor, {"tooth": tooth, "complete": False}, "tooth_fault", nominal,
                          angles={"counts_per_rev": (2 ** 24, 2 ** 24), "reference": ref},
                          note=f"two encoders of 2^24 counts, {'an index' if ref == 'index' else 'no index'}, "
                               f"{keys['effects.tooth_fault.window']} window"
                               + (" peaking at 0.9 of its width" if ref == "index" else "")
                               + (", no electrical noise" if noise == 0 else ""))
    if kind == "other_pair":
        z1b = int(rng.choice([29, 31, 37]))
        model = load_model("chen2014", {"gear.teeth": [z1b, 2 * z1b]})
        amp, gear_tooth = _u(rng, 2e-5, 4e-5, 7), int(rng.integers(0, 2 * z1b))
        causes = [Cause("runout", {"order": 1, "amplitude": amp, "phase": _u(rng, -3, 3, 2), "shaft": "gear"}),
                  Cause("tooth_fault", {"tooth": gear_tooth, "depth": _u(rng, 0.08, 0.14, 3),
                                        "width": _u(rng, 1.0, 1.6, 2), "shaft": "gear"},
                        keys={"effects.tooth_fault.window": "triangular"})]
        return HoldoutSet("", kind, causes, _rig(rng),
                          {"causes": {"runout": {"order": 1, "shaft": "gear"},
                                      "tooth_fault": {"tooth": gear_tooth, "shaft": "gear"}}, "complete": False},
                          "runout+tooth_fault", model, revolutions=4,
                          note=f"z {z1b}/{2 * z1b}; gear-shaft runout, a triangular gear-tooth fault; 4 pinion revolutions")
    if kind == "hysteretic_shaft":
        f, r, eta = _u(rng, 500.0, 1100.0, 1), _u(rng, 1.0, 2.5, 2), _u(rng, 0.2, 0.5, 2)
        cause = Cause("shaft_compliance", {"frequency_hz": f, "inertia_ratio": r}, point_keys=hysteretic_shaft_damping(eta))
        return HoldoutSet("", kind, [cause], _rig(rng), {"outside": ["hysteretic_shaft"],
                                                         "may_appear_as": ["shaft_compliance", "damping"]},
                          "outside:hysteretic_shaft", nominal,
                          note=f"a shaft of {f:g} Hz (open), ratio {r:g}, loss factor {eta:g}: its damping ratio "
                               f"differs from record to record")
    if kind == "load_stiffness":
        a = _u(rng, 0.04, 0.08, 3)
        law = OperatingPointLaw("mesh.stiffness_N_per_m", reference_rpm=1600.0, torque_exponent=a,
                                reference_torque_Nm=5000.0)
        return HoldoutSet("", kind, [], _rig(rng), {"outside": ["load_dependent_stiffness"],
                                                    "may_appear_as": ["mesh_stiffness", "contact_exponent", "damping"]},
                          "outside:load_dependent_stiffness", nominal, point_laws=[law],
                          note=f"k0 proportional to torque^{a:g} (10^-{a:g} at 500 N m): a stiffness nonlinear "
                               f"in the load the catalogue has not")
    raise ValueError(f"kind {kind!r}: expected one of {', '.join(KINDS)}")


def _rewrite(folder: Path, formats: tuple[str, ...]) -> None:
    """Write every point file again as a DAQ would, rounded to its printed decimals."""
    for f in sorted(folder.glob("p*.csv")):
        header = f.read_text().split("\n", 1)[0]
        data = np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)
        np.savetxt(f, data, fmt=list(formats), delimiter=",", header=header, comments="")


def make(hs: HoldoutSet, out: Path, seed: int, workers: int | None) -> dict[str, Any]:
    """Synthesize and write one set; its truth.json entry."""
    t0 = time.perf_counter()
    pts, _ = synth(hs.model, SPEEDS_RPM, TORQUES_NM, causes=hs.causes, sensor=hs.sensor, revolutions=hs.revolutions,
                   seed=seed, workers=workers, point_laws=hs.point_laws)
    folder = out / hs.name
    if folder.exists():
        shutil.rmtree(folder)
    if hs.angles:
        write_synth_angles(folder, hs.model, pts, tuple(hs.angles["counts_per_rev"]), hs.angles["reference"],
                           seed=seed, description=f"hold-out {hs.kind}")
        _rewrite(folder, ("%.9f", "%d", "%d"))
    else:
        write_synth(folder, hs.model, pts, description=f"hold-out {hs.kind}")
        if hs.formats:
            _rewrite(folder, hs.formats)
    rig_truth = {"causes": [{"effect": c.effect, "params": dict(c.params), "keys": dict(c.keys),
                             "per_record": c.point_keys is not None} for c in hs.causes],
                 "point_laws": [asdict(p) for p in hs.point_laws], "sensor": asdict(hs.sensor),
                 "gear_teeth": [int(z) for z in hs.model["gear.teeth"]], "revolutions": hs.revolutions,
                 "angles": hs.angles, "formats": hs.formats, "note": hs.note}
    return {"verdict": hs.verdict, "kind": hs.kind, "rig_truth": rig_truth, "expected": hs.expected,
            "synth_s": round(time.perf_counter() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("/work/holdout-sets"), help="folder for the sets (outside the repository)")
    ap.add_argument("--seed", type=int, default=20261224, help="draws the values (default fixed: 20261224)")
    ap.add_argument("--count", type=int, default=len(KINDS), help=f"sets (default {len(KINDS)}, one of each kind)")
    ap.add_argument("--kinds", default=None, help=f"comma-separated kinds (default all: {', '.join(KINDS)})")
    ap.add_argument("--workers", type=int, default=2, help="synthesis threads (default 2)")
    args = ap.parse_args(argv)
    kinds = [k.strip() for k in args.kinds.split(",")] if args.kinds else [KINDS[i % len(KINDS)] for i in range(args.count)]
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        print(f"--kinds: unknown {', '.join(bad)}; expected {', '.join(KINDS)}", file=sys.stderr)
        return 2
    repo = Path(__file__).resolve().parents[1]
    if args.out.resolve().is_relative_to(repo):
        print(f"--out {args.out}: expected a folder outside the repository", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    nominal = load_model("chen2014")
    cases: dict[str, Any] = {}
    for i, kind in enumerate(kinds):
        hs = draw(kind, rng, args.seed + i, nominal)
        hs.name = f"h{i + 1:02d}-{kind}"
        cases[hs.name] = make(hs, args.out, args.seed + i, args.workers)
        print(f"{hs.name}: {cases[hs.name]['verdict']} {json.dumps(cases[hs.name]['expected'])} "
              f"({cases[hs.name]['synth_s']} s)", flush=True)
    truth = {"points": {"rpm": list(SPEEDS_RPM), "torque": list(TORQUES_NM)}, "fs_hz": FS_HZ,
             "white_noise_rad": WHITE_NOISE_RAD, "seed": args.seed, "made_by": "bench/validation_holdout.py",
             "cases": cases}
    write_text_atomic(args.out / "truth.json", json.dumps(truth, indent=1) + "\n")
    print(f"{len(cases)} sets and truth.json in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
