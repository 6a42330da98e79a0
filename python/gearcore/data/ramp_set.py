"""Measured run-ups and coast-downs (docs/runup.md, "Ramp sets"): a folder with the manifest
``measurement.toml`` of format ``gearcore-ramp/1`` and one CSV record per ramp, of either quantity:

- ``"angles"``: the two encoder angles ``t,pinion,gear`` (counts or rad, either sign, any start),
  exactly as in an angles measurement set; the DTE, the pinion angle to track on and the speed
  (from the pinion angle) are derived as there (:mod:`gearcore.data.angle_set`);
- ``"dte"``: ``t,dte,rpm``: the DTE (rad or m) and the pinion speed of a tachometer (rev/min),
  t = 0 at the pinion's marker; the pinion angle is the speed's integral.

Each ``[[ramp]]`` gives its file, the torque (N·m) and the speed range the controller was asked
for (``rpm_start``, ``rpm_end``); a measured range that misses it is reported. Every problem is a
ValueError naming the file (and line) and what was expected; a set loads whole or not at all.
The CSV and encoder parsing is the measurement sets' own (:mod:`gearcore.data.records`,
:mod:`gearcore.data.angle_set`).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import tomli_w
from scipy.integrate import cumulative_trapezoid

from ..io_atomic import atomic_path
from ..model import PRESETS, Model, load_model
from ..signal.order_tracking import speed_from_angle
from .angle_set import RatioCheck, check_ratio, dte_from_angles, shaft_angles
from .manifest_keys import check_keys
from .records import check_time, csv_line, csv_text, is_number, read_columns_csv

FORMAT = "gearcore-ramp/1"
MANIFEST = "measurement.toml"
_TOP_KEYS = ("format", "model", "description", "signal", "ramp")
_SIGNAL = {"dte": {"unit": ("rad", "m"), "reference": ("once-per-rev",)},
           "angles": {"unit": ("counts", "rad"), "reference": ("index", "none")}}
_RAMP_KEYS = ("file", "torque", "rpm_start", "rpm_end")
#: a measured speed range off the manifest's by more than this fraction of its span is reported
RANGE_TOLERANCE = 0.05
#: window of the speed estimate from a measured angle, in revolutions at the ramp's mean speed
SPEED_WINDOW_REVS = 0.5


@dataclass(eq=False)
class RampRecord:
    """One measured ramp: DTE (rad on the pinion, mean removed), the pinion angle to track on (rad,
    increasing), the measured speed (rev/min) at every sample, and the manifest's range."""

    file: str
    torque: float               #: pinion torque, N·m
    rpm_start: float            #: the range asked for, rev/min
    rpm_end: float
    t: np.ndarray               #: time, s
    dte: np.ndarray             #: rad on the pinion
    pinion_angle_rad: np.ndarray
    speed_rpm: np.ndarray       #: measured pinion speed, rev/min
    ratio: RatioCheck | None = None

    @property
    def direction(self) -> str:
        """"run-up" or "coast-down"."""
        return "run-up" if self.rpm_end > self.rpm_start else "coast-down"

    def speed_table(self, knots: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """(time from the record's start in s, speed in rev/min) at ``knots`` (a count) evenly spaced
        times: the measured speed as a profile for :class:`gearcore.runup.SpeedRamp`."""
        tk = np.linspace(self.t[0], self.t[-1], int(knots))
        return tk - self.t[0], np.interp(tk, self.t, self.speed_rpm)


@dataclass(eq=False)
class RampSet:
    """A ramp set as read by :func:`read_ramp_set`."""

    path: Path
    model: str
    description: str
    quantity: str
    unit: str
    reference: str
    ramps: list[RampRecord]
    teeth: tuple[int, int]
    counts_per_rev: tuple[float, float] | None = None
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.ramps)

    def load_model(self) -> Model:
        """The nominal model of the set (a preset, or a model file relative to the set folder)."""
        return load_model(self.model if self.model in PRESETS else str(self.path / self.model))


def is_ramp_set(path: str | Path) -> bool:
    """True when ``path`` (a folder or its manifest) holds a manifest of format gearcore-ramp/1."""
    p = Path(path)
    manifest = p / MANIFEST if p.is_dir() else p
    try:
        return tomllib.loads(manifest.read_text(encoding="utf-8")).get("format") == FORMAT
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def _number(value: Any, where: str, what: str, positive: bool = True) -> float:
    if not is_number(value) or not math.isfinite(value) or (value <= 0 if positive else value < 0):
        raise ValueError(f"{where}: {value!r}; expected {what}")
    return float(value)


def _read_angles(path: Path, unit: str, cpr: tuple[float, float] | None, teeth: tuple[int, int]):
    _, data = read_columns_csv(path, [("t", "pinion", "gear")])
    t, _ = check_time(data[:, 0], str(path), csv_line)
    angles = shaft_angles(t, data[:, 1], data[:, 2], unit, cpr, str(path))
    ratio = check_ratio(path.name, t, angles, teeth, cpr, where=str(path))
    if not ratio.consistent:
        raise ValueError(ratio.message)
    theta = angles.tracking_rad
    mean_rpm = (theta[-1] - theta[0]) / (t[-1] - t[0]) * 60.0 / (2.0 * np.pi)
    speed = speed_from_angle(t, theta, SPEED_WINDOW_REVS * 60.0 / mean_rpm)
    return t, dte_from_angles(angles.pinion_rad, angles.gear_rad, teeth), theta, speed, ratio


def _read_dte(path: Path, unit: str, rb1: float):
    _, data = read_columns_csv(path, [("t", "dte", "rpm")])
    t, _ = check_time(data[:, 0], str(path), csv_line)
    rpm = data[:, 2]
    bad = np.flatnonzero(~(rpm > 0))
    if bad.size:
        raise ValueError(f"{path}{csv_line(int(bad[0]))}: rpm = {rpm[bad[0]]!r}; expected a pinion speed > 0 rev/min")
    dte = data[:, 1] / rb1 if unit == "m" else data[:, 1].copy()
    omega = 2.0 * np.pi * rpm / 60.0
    theta = cumulative_trapezoid(omega, t, initial=0.0) + omega[0] * t[0]  # t = 0 is the marker
    return t, dte - dte.mean(), theta, rpm.astype(float), None


def read_ramp_set(path: str | Path) -> RampSet:
    """Read and validate a ramp set (a folder, or its ``measurement.toml``); see the module docstring."""
    p = Path(path)
    folder, manifest = (p, p / MANIFEST) if p.is_dir() else (p.parent, p)
    try:
        table = tomllib.loads(manifest.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{manifest}: file not found; expected the manifest of a ramp set") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{manifest}: cannot read the manifest: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{manifest}: not valid TOML: {e}") from None
    check_keys(table, _TOP_KEYS, ("format", "model", "signal", "ramp"), lambda key: str(manifest),
               expected_required="format, model, [signal] and [[ramp]] tables")
    if table["format"] != FORMAT:
        raise ValueError(f"{manifest}: format = {table['format']!r}; expected {FORMAT!r}")
    model_ref = table["model"]
    if not isinstance(model_ref, str) or not model_ref:
        raise ValueError(f"{manifest}: model = {model_ref!r}; expected a preset name or a model file path")
    try:
        model = load_model(model_ref if model_ref in PRESETS else str(folder / model_ref))
    except ValueError as e:
        raise ValueError(f"{manifest}: model {model_ref!r}: {e}") from None
    teeth = (int(model["gear.teeth"][0]), int(model["gear.teeth"][1]))
    rb1 = float(model.geometry["base_radius_m"][0])
    sig = table["signal"]
    if not isinstance(sig, dict):
        raise ValueError(f"{manifest}: signal must be a table [signal]")
    quantity = sig.get("quantity")
    if quantity not in _SIGNAL:
        raise ValueError(f"{manifest}: signal.quantity = {quantity!r}; expected 'angles' or 'dte'")
    allowed = {"quantity", "unit", "reference"} | ({"counts_per_rev"} if quantity == "angles" else set())
    check_keys(sig, sorted(allowed), (), lambda key: str(manifest), prefix="signal.")
    for key, choices in _SIGNAL[quantity].items():
        if sig.get(key) not in choices:
            raise ValueError(f"{manifest}: signal.{key} = {sig.get(key)!r}; expected {' or '.join(map(repr, choices))}")
    unit, reference = sig["unit"], sig["reference"]
    cpr = None
    if quantity == "angles" and unit == "counts":
        c = sig.get("counts_per_rev")
        if not (isinstance(c, list) and len(c) == 2 and all(is_number(v) and math.isfinite(v) and v > 0 for v in c)):
            raise ValueError(f"{manifest}: signal.counts_per_rev = {c!r}; expected [pinion, gear] counts per "
                             f"revolution (required with unit = 'counts')")
        cpr = (float(c[0]), float(c[1]))
    ramps_raw = table["ramp"]
    if not isinstance(ramps_raw, list) or not ramps_raw or not all(isinstance(r, dict) for r in ramps_raw):
        raise ValueError(f"{manifest}: expected one or more [[ramp]] tables")
    ramps, warnings, seen = [], [], set()
    for i, r in enumerate(ramps_raw):
        name = f"{manifest}: ramp {i + 1}"
        check_keys(r, _RAMP_KEYS, _RAMP_KEYS, lambda key: str(manifest), name=f"ramp {i + 1}")
        file = r["file"]
        if not isinstance(file, str) or not file or file in seen:
            raise ValueError(f"{name}: file = {file!r}; expected a CSV file name, each listed once")
        seen.add(file)
        torque = _number(r["torque"], f"{name} ({file}): torque", "a pinion torque >= 0 N*m", positive=False)
        lo = _number(r["rpm_start"], f"{name} ({file}): rpm_start", "a pinion speed > 0 rev/min")
        hi = _number(r["rpm_end"], f"{name} ({file}): rpm_end", "a pinion speed > 0 rev/min")
        if lo == hi:
            raise ValueError(f"{name} ({file}): rpm_start = rpm_end = {lo:g}; expected a ramp (two different speeds)")
        path_csv = folder / file
        t, dte, theta, speed, ratio = (_read_angles(path_csv, unit, cpr, teeth) if quantity == "angles"
                                       else _read_dte(path_csv, unit, rb1))
        revs = (theta[-1] - theta[0]) / (2.0 * np.pi)
        if revs < 1.0:
            raise ValueError(f"{path_csv}: covers {revs:.3g} pinion revolutions; expected at least one")
        span = abs(hi - lo)
        m0, m1 = float(np.median(speed[: max(1, speed.size // 50)])), float(np.median(speed[-max(1, speed.size // 50):]))
        if abs(m0 - lo) > RANGE_TOLERANCE * span or abs(m1 - hi) > RANGE_TOLERANCE * span:
            warnings.append(f"{path_csv}: measured speed runs {m0:.5g} -> {m1:.5g} rpm, the manifest says {lo:g} -> "
                            f"{hi:g} rpm; the measured speed is used")
        ramps.append(RampRecord(file=file, torque=torque, rpm_start=lo, rpm_end=hi, t=t, dte=dte,
                                pinion_angle_rad=theta, speed_rpm=speed, ratio=ratio))
    return RampSet(path=folder, model=model_ref, description=str(table.get("description", "")), quantity=quantity,
                   unit=unit, reference=reference, ramps=ramps, teeth=teeth, counts_per_rev=cpr, warnings=warnings)


@dataclass(eq=False)
class RampAngles:
    """One ramp of an angles ramp set to write: encoder angles as recorded."""

    t: np.ndarray          #: time, s
    pinion: np.ndarray     #: counts or rad
    gear: np.ndarray
    torque: float          #: N·m
    rpm_start: float       #: rev/min
    rpm_end: float


def write_ramp_angle_set(path: str | Path, ramps: Sequence[RampAngles], model: str = "chen2014",
                         unit: str = "counts", counts_per_rev: Sequence[int] | None = (4096, 4096),
                         reference: str = "none", description: str = "") -> Path:
    """Write an angles ramp set (manifest and ``r000.csv``, ...) into the folder ``path`` (created;
    each file whole or not at all), then read it back (every check of :func:`read_ramp_set`).
    ``unit``: "counts" or "rad"; ``counts_per_rev``: (pinion, gear) counts per revolution."""
    if model not in PRESETS:
        raise ValueError(f"model {model!r}: expected a preset name ({', '.join(PRESETS)})")
    if unit not in _SIGNAL["angles"]["unit"] or reference not in _SIGNAL["angles"]["reference"]:
        raise ValueError(f"unit = {unit!r}, reference = {reference!r}: expected unit 'counts' or 'rad' and "
                         f"reference 'index' or 'none'")
    if not ramps:
        raise ValueError("ramps: expected at least one ramp")
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    q = lambda v: tomli_w.dumps({"k": v}).split("=", 1)[1].strip()  # noqa: E731  a TOML string
    lines = [f"format = {q(FORMAT)}", f"model = {q(model)}"]
    if description:
        lines.append(f"description = {q(description)}")
    lines += ["", "[signal]", 'quantity = "angles"', f'unit = "{unit}"']
    if unit == "counts":
        if counts_per_rev is None or len(counts_per_rev) != 2:
            raise ValueError("counts_per_rev: expected [pinion, gear] with unit 'counts'")
        lines.append(f"counts_per_rev = [{int(counts_per_rev[0])}, {int(counts_per_rev[1])}]")
    lines.append(f'reference = "{reference}"')
    for i, r in enumerate(ramps):
        name = f"r{i:03d}.csv"
        with atomic_path(folder / name) as tmp:
            tmp.write_text(csv_text([np.asarray(r.t), np.asarray(r.pinion), np.asarray(r.gear)], "t,pinion,gear"))
        lines += ["", "[[ramp]]", f'file = "{name}"', f"torque = {float(r.torque)!r}",
                  f"rpm_start = {float(r.rpm_start)!r}", f"rpm_end = {float(r.rpm_end)!r}"]
    with atomic_path(folder / MANIFEST) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    read_ramp_set(folder)
    return folder


def measured_style_angles(run: Any, counts_per_rev: tuple[int, int] = (4096, 4096), sample_rate_hz: float | None = None,
                          seed: int = 0, random_zero: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, pinion counts, gear counts) that two incremental encoders would latch on a simulated
    ramp ``run`` (:class:`gearcore.runup.Runup`): the pinion's angle is the profile's plus its share
    of the mesh vibration (the train's rigid motion follows the drive; the relative motion S splits
    by the inertias: θ1 = θ_profile + I2 Rb1² / (J Rb2²) · DTE, J = I1 + I2 (Rb1/Rb2)²), the gear's
    θ2 = (z1/z2)(θ1 − DTE); each encoder has a random zero (``random_zero``; else count 0 at each
    shaft's marker, as read with reference "index") and floors to whole counts. The speed
    drift of a measured ramp is the run's own profile (simulate it on a drifting table).
    ``counts_per_rev``: (pinion, gear) counts per revolution; ``sample_rate_hz``: the DAQ's rate in
    Hz (default: the run's own samples); ``seed``: of the encoders' random zeros (dimensionless)."""
    m = run.model
    z1, z2 = (int(v) for v in m["gear.teeth"])
    i1, i2 = (float(v) for v in m["gear.inertia_kgm2"])
    rb1, rb2 = (float(v) for v in m.geometry["base_radius_m"])
    share = i2 * rb1**2 / ((i1 + i2 * (rb1 / rb2) ** 2) * rb2**2)
    t = np.asarray(run.t, float)
    dte = np.asarray(run.dte, float)
    # the vibration's share only: the constant part of S (the backlash taken up, the static deflection)
    # is where the profile's angle, the mesh phase's reference, already stands
    th1 = np.asarray(run.pinion_angle, float) + share * (dte - dte.mean())
    th2 = (z1 / z2) * (th1 - dte)
    if sample_rate_hz is not None:
        tn = np.arange(0.0, t[-1], 1.0 / sample_rate_hz)
        th1, th2, t = np.interp(tn, t, th1), np.interp(tn, t, th2), tn
    rng = np.random.default_rng(seed)
    p0, g0 = rng.uniform(0, 2 * np.pi, 2) if random_zero else (0.0, 0.0)
    pc = np.floor((th1 + p0) * counts_per_rev[0] / (2 * np.pi))
    gc = np.floor((th2 + g0) * counts_per_rev[1] / (2 * np.pi))
    return t, pc, gc


__all__ = ["FORMAT", "RampAngles", "RampRecord", "RampSet", "is_ramp_set", "measured_style_angles",
           "read_ramp_set", "write_ramp_angle_set"]
