"""Measurement sets (docs/data-format.md): the manifest ``measurement.toml`` and one CSV record per
operating point, of either quantity:

- ``"dte"``: the dynamic transmission error, header ``t,dte`` (``t`` in s, t = 0 at the pinion's
  once-per-rev marker; ``dte`` in rad on the pinion or m along the line of action);
- ``"angles"``: the two encoder angles, header ``t,pinion,gear`` (counts or rad, either sign, any
  start); gearcore derives the DTE, the tracking angle, the measured speed and checks the ratio
  (:mod:`gearcore.data.angle_set`).

:func:`read_measurement` validates the whole set before it returns (nothing is half-read) and every
problem is a :class:`ValueError` naming the file, the line where there is one, and what was
expected. :func:`write_measurement` and :func:`write_angle_set` write a set whole or not at all.
CSV records: :mod:`gearcore.data.records`. Order tracking: :mod:`gearcore.signal`.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np
import tomli_w
from numpy.typing import ArrayLike

from ..model import PRESETS, Model, load_model
from .angle_set import (RatioCheck, ShaftAngles, check_ratio, dte_from_angles, mean_speed_rpm, shaft_angles,
                        speed_profile_rpm)
from .manifest_keys import check_keys
from .records import (UNIFORM_RTOL, check_revolution, check_time, csv_line, csv_text, is_number, read_columns_csv,
                      read_columns_resolved, read_record_csv, read_record_resolved, uniform_time, validate_record)

FORMAT = "gearcore-measurement/1"
MANIFEST = "measurement.toml"
UNITS = ("rad", "m")                    #: units of a DTE set
ANGLE_UNITS = ("counts", "rad")         #: units of an angles set
QUANTITIES = ("dte", "angles")
REFERENCES = ("once-per-rev",)          #: reference of a DTE set
ANGLE_REFERENCES = ("index", "none")    #: reference of an angles set
RATIO_MODES = ("error", "report")

_TOP_KEYS = ("format", "model", "description", "signal", "point")
_SIGNAL_KEYS = ("quantity", "unit", "reference", "counts_per_rev")
_POINT_KEYS = ("file", "rpm", "torque", "gear_angle_rad")
_is_number = is_number  # older name, kept for importers


def _csv_text(t: np.ndarray, v: np.ndarray, header: str) -> str:
    """CSV text of a two-column record (see :func:`gearcore.data.records.csv_text`)."""
    return csv_text([t, v], header)


# --------------------------------------------------------------------------------------------
# data classes
# --------------------------------------------------------------------------------------------


@dataclass(eq=False)
class MeasurementPoint:
    """One operating point of a measurement set.

    ``dte`` is always in rad on the pinion (converted from the set's unit, or derived from the
    angles); its mean level is arbitrary. ``t`` is in s, uniformly sampled, as recorded: in a DTE
    set t = 0 is the marker (a record whose first sample is at t = 0.0123 s started 0.0123 s after
    it); in an angles set the marker is where ``pinion_angle_rad`` is 0 (mod 2π).

    Angle sets also carry the measured angles (``pinion_angle_rad``: the tracking angle, never
    decreasing; ``gear_shaft_angle_rad``), ``rpm`` is the measured mean speed and ``nominal_rpm``
    the manifest's (None when absent), and ``ratio`` the ratio check of the record.
    """

    file: str          #: CSV file name, relative to the set folder
    rpm: float         #: pinion speed, rev/min (nominal for DTE sets, measured mean for angles sets)
    torque: float      #: pinion torque, N·m
    t: np.ndarray      #: time, s
    dte: np.ndarray    #: dynamic transmission error, rad on the pinion
    gear_angle_rad: float | None = None        #: gear angle at the pinion's marker, rad (if known)
    nominal_rpm: float | None = None           #: the manifest's rpm (None when it gives none)
    pinion_angle_rad: np.ndarray | None = field(default=None, repr=False)      #: measured, rad
    gear_shaft_angle_rad: np.ndarray | None = field(default=None, repr=False)  #: measured, rad
    ratio: RatioCheck | None = None            #: ratio check (angles sets)
    #: what the record can resolve, as read (None: not known, e.g. a point made in memory):
    #: the time stamps' printed resolution, s (median over the record)
    time_resolution_s: float | None = None
    #: the DTE column's printed resolution, rad on the pinion (DTE sets; median over the record)
    dte_resolution_rad: float | None = None
    #: the step of each encoder's angle, rad of its own shaft, (pinion, gear) (angles sets):
    #: 2π / counts_per_rev in counts (one count, or the printed resolution where coarser), the printed
    #: resolution in rad
    angle_resolution_rad: tuple[float, float] | None = None

    @property
    def quantisation_noise_rad(self) -> float | None:
        """The RMS the record's quantisation adds to the DTE, rad on the pinion: a step q rounds or
        truncates by a uniform error of RMS q/√12, so q_dte/√12 for a DTE record and
        √(q1² + (z2/z1·q2)²)/√12 for the DTE θ1 − (z2/z1)θ2 of two encoders. A noise floor cannot be
        below it. None where the resolution is not known."""
        if self.angle_resolution_rad is not None and self.ratio is not None:
            q1, q2 = self.angle_resolution_rad
            return math.hypot(q1, float(self.ratio.expected_ratio) * q2) / math.sqrt(12.0)
        if self.dte_resolution_rad is not None:
            return self.dte_resolution_rad / math.sqrt(12.0)
        return None

    @property
    def step_s(self) -> float:
        """Sampling step, s (median of the time differences)."""
        return float(np.median(np.diff(self.t)))

    @property
    def sample_rate_hz(self) -> float:
        """Sample rate, Hz (1/step)."""
        return 1.0 / self.step_s

    @property
    def duration_s(self) -> float:
        """Duration covered by the record, s: samples × step."""
        return self.t.size * self.step_s

    @property
    def shaft_frequency_hz(self) -> float:
        """Pinion shaft frequency f1 = rpm/60, Hz."""
        return self.rpm / 60.0

    @property
    def revolutions(self) -> float:
        """Pinion revolutions covered by the record (not necessarily an integer)."""
        return self.duration_s * self.shaft_frequency_hz

    @property
    def samples_per_rev(self) -> float:
        """Samples per pinion revolution at the mean speed (not necessarily an integer)."""
        return self.sample_rate_hz / self.shaft_frequency_hz

    def mesh_frequency_hz(self, teeth: int) -> float:
        """Mesh frequency z1·rpm/60, Hz, with ``teeth`` the number of pinion teeth z1."""
        return teeth * self.shaft_frequency_hz

    @property
    def measured_rpm(self) -> float | None:
        """Mean pinion speed measured from the pinion angle, rev/min (None for DTE sets)."""
        if self.pinion_angle_rad is None:
            return None
        return mean_speed_rpm(np.asarray(self.t, float), self.pinion_angle_rad)

    def pinion_angle(self) -> np.ndarray:
        """Pinion angle at the samples, rad from the marker: the measured one where the set has
        it, else 2π·(rpm/60)·t (t as recorded: its start counts)."""
        if self.pinion_angle_rad is not None:
            return self.pinion_angle_rad
        return 2.0 * np.pi * (self.rpm / 60.0) * np.asarray(self.t, float)

    def speed_rpm(self, window_revs: float = 0.1) -> np.ndarray:
        """Pinion speed at each sample, rev/min: the slope of :meth:`pinion_angle` over a centred
        window of ``window_revs`` revolutions (constant ``rpm`` for DTE sets)."""
        if self.pinion_angle_rad is None:
            return np.full(np.asarray(self.t).size, float(self.rpm))
        return speed_profile_rpm(np.asarray(self.t, float), self.pinion_angle_rad, window_revs * 60.0 / self.rpm)


@dataclass(eq=False)
class MeasurementSet:
    """A measurement set as read by :func:`read_measurement`.

    ``unit`` is the unit of the files on disk; the points hold ``dte`` in rad whatever it was.
    ``model`` is as written in the manifest (a preset name or a path relative to ``path``).
    """

    path: Path
    model: str
    description: str
    quantity: str
    unit: str
    reference: str
    points: list[MeasurementPoint]
    base_radius_m: float = math.nan  #: pinion base radius Rb1 of the model, m
    counts_per_rev: tuple[float, float] | None = None  #: (pinion, gear) of an angles set in counts
    teeth: tuple[int, int] | None = None               #: (z1, z2) of the model: pinion and gear teeth
    warnings: list[str] = field(default_factory=list)  #: what is odd but not an error

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self) -> Iterator[MeasurementPoint]:
        return iter(self.points)

    def __getitem__(self, i: int) -> MeasurementPoint:
        return self.points[i]

    @property
    def model_source(self) -> str:
        """The model as :func:`gearcore.load_model` takes it: a preset name or a resolved path."""
        return _resolve_model_source(self.model, Path(self.path))

    def load_model(self) -> Model:
        """The nominal model of the set."""
        return load_model(self.model_source)

    @property
    def operating_points(self) -> list[tuple[float, float]]:
        """[(rpm, torque N·m), ...] in the order of the manifest."""
        return [(p.rpm, p.torque) for p in self.points]

    @property
    def sample_rates_hz(self) -> list[float]:
        """Sample rate of each point, Hz."""
        return [p.sample_rate_hz for p in self.points]

    @property
    def ratio_checks(self) -> list[RatioCheck]:
        """The ratio check of every point (angles sets; empty for DTE sets)."""
        return [p.ratio for p in self.points if p.ratio is not None]

    @property
    def consistent(self) -> bool:
        """False when a point's mean angle ratio is off z2/z1 (only with ``ratio="report"``)."""
        return all(r.consistent for r in self.ratio_checks)

    @property
    def speeds(self) -> dict[str, dict[str, float | None]]:
        """{file: {"nominal_rpm": ..., "measured_rpm": ...}} (measured: None for DTE sets)."""
        return {p.file: {"nominal_rpm": p.nominal_rpm, "measured_rpm": p.measured_rpm} for p in self.points}

    def to_rad(self, values: ArrayLike) -> np.ndarray:
        """Convert values in the set's unit to rad on the pinion (m / Rb1 for unit "m")."""
        return to_rad(values, self.unit, self.base_radius_m)

    def from_rad(self, values_rad: ArrayLike) -> np.ndarray:
        """Convert rad on the pinion to the set's unit (rad · Rb1 for unit "m")."""
        return from_rad(values_rad, self.unit, self.base_radius_m)


def to_rad(values: ArrayLike, unit: str, base_radius_m: float) -> np.ndarray:
    """DTE in ``unit`` ("rad" on the pinion, "m" along the line of action) to rad: rad = m / Rb1."""
    v = np.asarray(values, dtype=float)
    if unit == "rad":
        return v.copy()
    if unit == "m":
        return v / float(base_radius_m)
    raise ValueError(f"unit {unit!r}: expected 'rad' (on the pinion) or 'm' (along the line of action)")


def from_rad(values_rad: ArrayLike, unit: str, base_radius_m: float) -> np.ndarray:
    """DTE in rad on the pinion to ``unit``: m = rad · Rb1."""
    v = np.asarray(values_rad, dtype=float)
    if unit == "rad":
        return v.copy()
    if unit == "m":
        return v * float(base_radius_m)
    raise ValueError(f"unit {unit!r}: expected 'rad' (on the pinion) or 'm' (along the line of action)")


def base_radius_of(model: str | Path | Model) -> float:
    """Pinion base radius Rb1 (m) of a model, preset name or model file."""
    m = model if isinstance(model, Model) else load_model(model)
    return float(m.geometry["base_radius_m"][0])



# --------------------------------------------------------------------------------------------
# manifest
# --------------------------------------------------------------------------------------------


def _key_lines(text: str) -> dict[tuple[Any, str], int]:
    """Line numbers of ``key = value`` lines: {(section, key): line}; section is None (top level),
    ("signal", None) or ("point", index). A light scan, only for error messages."""
    out: dict[tuple[Any, str], int] = {}
    section: Any = None
    counts: dict[str, int] = {}
    for no, line in enumerate(text.splitlines(), 1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        m = re.match(r"\[\[\s*([A-Za-z0-9_.-]+)\s*\]\]$", s)
        if m:
            counts[m[1]] = counts.get(m[1], 0) + 1
            section = (m[1], counts[m[1]] - 1)
            out.setdefault((section, ""), no)
            continue
        m = re.match(r"\[\s*([A-Za-z0-9_.-]+)\s*\]$", s)
        if m:
            section = (m[1], None)
            out.setdefault((section, ""), no)
            continue
        m = re.match(r"""["']?([A-Za-z0-9_-]+)["']?\s*=""", s)
        if m:
            out.setdefault((section, m[1]), no)
    return out


def _resolve_model_source(model: str, folder: Path) -> str:
    if model in PRESETS:
        return model
    p = Path(model)
    return str(p if p.is_absolute() else folder / p)



def _locate(path: str | Path, lines: dict[tuple[Any, str], int], section: Any, key: str) -> str:
    no = lines.get((section, key)) or lines.get((section, ""))
    return f"{path}, line {no}" if no else f"{path}"



def _open_manifest(path: str | Path) -> tuple[Path, Path, str, dict[str, Any]]:
    """(set folder, manifest path, manifest text, parsed table)."""
    p = Path(path)
    if p.is_dir():
        folder, manifest = p, p / MANIFEST
    elif p.suffix == ".toml" and p.is_file():
        folder, manifest = p.parent, p
    elif not p.exists():
        raise ValueError(f"{p}: no such measurement set; expected a folder holding {MANIFEST}")
    else:
        raise ValueError(f"{p}: not a measurement set; expected a folder holding {MANIFEST}")
    try:
        text = manifest.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ValueError(f"{manifest}: file not found; expected the manifest of a measurement set") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{manifest}: cannot read the manifest: {e}") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{manifest}: not valid TOML: {e}") from None
    return folder, manifest, text, table


def _check_top(table: Mapping[str, Any], manifest: Path, loc: Any) -> str:
    """Top-level keys and format; returns the description."""
    check_keys(table, _TOP_KEYS, ("format", "model", "signal", "point"),
               lambda key: loc(None, key) if key else str(manifest),
               expected_required=f"{', '.join(_TOP_KEYS)} (description optional)")
    fmt = table["format"]
    if fmt != FORMAT:
        raise ValueError(f"{loc(None, 'format')}: format = {fmt!r}; expected {FORMAT!r}")
    description = table.get("description", "")
    if not isinstance(description, str):
        raise ValueError(f"{loc(None, 'description')}: description must be a string")
    return description


def _check_model(model: Any, folder: Path, loc: Any) -> Model:
    """The manifest's model: a preset or a model file relative to the set folder, loaded."""
    if not isinstance(model, str) or not model:
        raise ValueError(f"{loc(None, 'model')}: model = {model!r}; expected a preset name "
                         f"({', '.join(PRESETS)}) or the path of a model TOML file")
    source = _resolve_model_source(model, folder)
    try:
        is_file = Path(source).is_file()
    except (OSError, ValueError):
        is_file = False
    if model not in PRESETS and not is_file:
        raise ValueError(f"{loc(None, 'model')}: model {model!r} is not a preset ({', '.join(PRESETS)}) "
                         f"and there is no model file {source}; expected a preset name or a path "
                         f"relative to the set folder")
    try:
        return load_model(source)
    except ValueError as e:
        raise ValueError(f"{loc(None, 'model')}: model {model!r}: {e}") from None


def _choice(signal: Mapping[str, Any], key: str, allowed: Sequence[str], what: str, loc: Any) -> str:
    sec = ("signal", None)
    if key not in signal:
        raise ValueError(f"{loc(sec, '')}: missing key signal.{key}; expected "
                         f"{' or '.join(repr(a) for a in allowed)} ({what})")
    if signal[key] not in allowed:
        raise ValueError(f"{loc(sec, key)}: signal.{key} = {signal[key]!r}; expected "
                         f"{' or '.join(repr(a) for a in allowed)} ({what})")
    return str(signal[key])


def _check_signal(signal: Any, loc: Any) -> tuple[str, str, str, tuple[float, float] | None]:
    """(quantity, unit, reference, counts_per_rev) of the [signal] table."""
    sec = ("signal", None)
    if not isinstance(signal, dict):
        raise ValueError(f"{loc(None, 'signal')}: signal must be a table [signal]")
    check_keys(signal, _SIGNAL_KEYS, (), lambda key: loc(sec, key), prefix="signal.")
    quantity = _choice(signal, "quantity", QUANTITIES, "dynamic transmission error on the pinion, or the two "
                       "encoder angles", loc)
    if quantity == "dte":
        unit = _choice(signal, "unit", UNITS, "rad on the pinion or m along the line of action", loc)
        ref = _choice(signal, "reference", REFERENCES, "t = 0 at the pinion's once-per-revolution marker", loc)
    else:
        unit = _choice(signal, "unit", ANGLE_UNITS, "encoder counts, or rad", loc)
        ref = _choice(signal, "reference", ANGLE_REFERENCES, "angle 0 at each shaft's index mark, or arbitrary "
                      "zeros", loc)
    cpr = signal.get("counts_per_rev")
    if quantity == "angles" and unit == "counts":
        if cpr is None:
            raise ValueError(f"{loc(sec, '')}: missing key signal.counts_per_rev; expected [pinion, gear] counts "
                             f"per revolution (required with unit = 'counts')")
        if (not isinstance(cpr, list) or len(cpr) != 2
                or not all(is_number(c) and math.isfinite(c) and c > 0 for c in cpr)):
            raise ValueError(f"{loc(sec, 'counts_per_rev')}: signal.counts_per_rev = {cpr!r}; expected two "
                             f"numbers > 0, [pinion, gear] counts per revolution")
        return quantity, unit, ref, (float(cpr[0]), float(cpr[1]))
    if cpr is not None:
        raise ValueError(f"{loc(sec, 'counts_per_rev')}: signal.counts_per_rev is used only with quantity = "
                         f"'angles' and unit = 'counts'; expected no counts_per_rev here")
    return quantity, unit, ref, None


@dataclass(frozen=True)
class _PointSpec:
    file: str
    rpm: float | None
    torque: float
    gear_angle_rad: float | None


def _check_point(q: Mapping[str, Any], i: int, quantity: str, seen: set[str], loc: Any) -> _PointSpec:
    sec, name = ("point", i), f"point {i + 1}"
    required = ("file", "rpm", "torque") if quantity == "dte" else ("file", "torque")
    check_keys(q, _POINT_KEYS, required, lambda key: loc(sec, key), name=name)
    file = q["file"]
    if not isinstance(file, str) or not file:
        raise ValueError(f"{loc(sec, 'file')}: {name}: file = {file!r}; expected a CSV file name")
    if file in seen:
        raise ValueError(f"{loc(sec, 'file')}: {name}: file {file!r} is listed twice; expected one file per point")
    seen.add(file)
    rpm, torque, gear = q.get("rpm"), q["torque"], q.get("gear_angle_rad")
    if rpm is not None and (not is_number(rpm) or not math.isfinite(rpm) or rpm <= 0):
        raise ValueError(f"{loc(sec, 'rpm')}: {name} ({file}): rpm = {rpm!r}; expected a pinion speed > 0 rev/min")
    if not is_number(torque) or not math.isfinite(torque) or torque < 0:
        raise ValueError(f"{loc(sec, 'torque')}: {name} ({file}): torque = {torque!r}; expected a pinion "
                         f"torque >= 0 N*m")
    if gear is not None:
        if quantity != "dte":
            raise ValueError(f"{loc(sec, 'gear_angle_rad')}: {name} ({file}): gear_angle_rad is for DTE sets; an "
                             f"angles set measures the gear angle (reference = 'index' gives its phase)")
        if not is_number(gear) or not math.isfinite(gear):
            raise ValueError(f"{loc(sec, 'gear_angle_rad')}: {name} ({file}): gear_angle_rad = {gear!r}; expected "
                             f"the gear's angle at the pinion's marker, a finite number in rad")
    return _PointSpec(file, None if rpm is None else float(rpm), float(torque), None if gear is None else float(gear))


def _read_dte_point(folder: Path, spec: _PointSpec, unit: str, rb1: float) -> MeasurementPoint:
    assert spec.rpm is not None
    path = folder / spec.file
    _, data, res = read_columns_resolved(path, [("t", "dte")])
    t, v = validate_record(data[:, 0], data[:, 1], None, str(path), csv_line, uniform=False)
    t, step = uniform_time(t, res[:, 0], str(path), csv_line)
    check_revolution(float(t[-1] - t[0]) + step, spec.rpm, str(path), t.size, step)
    return MeasurementPoint(file=spec.file, rpm=spec.rpm, torque=spec.torque, t=t, dte=to_rad(v, unit, rb1),
                            gear_angle_rad=spec.gear_angle_rad, nominal_rpm=spec.rpm,
                            time_resolution_s=float(np.median(res[:, 0])),
                            dte_resolution_rad=float(to_rad(np.median(res[:, 1]), unit, rb1)))


def _read_angle_point(folder: Path, spec: _PointSpec, unit: str, reference: str,
                      cpr: tuple[float, float] | None, teeth: tuple[int, int],
                      scale: tuple[float, float]) -> MeasurementPoint:
    path = folder / spec.file
    _, data, res = read_columns_resolved(path, [("t", "pinion", "gear")])
    t, step = uniform_time(data[:, 0], res[:, 0], str(path), csv_line)
    angles = shaft_angles(t, data[:, 1], data[:, 2], unit, cpr, str(path))
    printed = (float(np.median(res[:, 1])), float(np.median(res[:, 2])))
    if unit == "counts":
        assert cpr is not None
        steps = tuple(2.0 * math.pi / float(c) * max(1.0, r) * f for c, r, f in zip(cpr, printed, scale))
    else:
        steps = tuple(r * f for r, f in zip(printed, scale))
    if scale != (1.0, 1.0):
        angles = ShaftAngles(pinion_rad=angles.pinion_rad * scale[0], gear_rad=angles.gear_rad * scale[1],
                             tracking_rad=angles.tracking_rad * scale[0], pinion_sign=angles.pinion_sign,
                             gear_sign=angles.gear_sign)
        if cpr is not None:
            cpr = (cpr[0] / scale[0], cpr[1] / scale[1])
    rpm = mean_speed_rpm(t, angles.tracking_rad)
    check_revolution(float(t[-1] - t[0]) + step, rpm, f"{path} (measured {rpm:.6g} rpm)", t.size, step)
    ratio = check_ratio(spec.file, t, angles, teeth, cpr, where=str(path))
    gear0 = None
    if reference == "index":  # the gear's angle when the pinion last passed its marker
        z1, z2 = teeth
        gear0 = float(np.mod(angles.gear_rad[0] - (z1 / z2) * np.mod(angles.pinion_rad[0], 2 * np.pi), 2 * np.pi))
    return MeasurementPoint(file=spec.file, rpm=rpm, torque=spec.torque, t=t,
                            dte=dte_from_angles(angles.pinion_rad, angles.gear_rad, teeth), gear_angle_rad=gear0,
                            nominal_rpm=spec.rpm, pinion_angle_rad=angles.tracking_rad,
                            gear_shaft_angle_rad=angles.gear_rad, ratio=ratio,
                            time_resolution_s=float(np.median(res[:, 0])),
                            angle_resolution_rad=(float(steps[0]), float(steps[1])))


def read_measurement(path: str | Path, ratio: str = "error",
                     scale: tuple[float, float] | None = None) -> MeasurementSet:
    """Read and validate a measurement set (a folder, or its ``measurement.toml``).

    Everything is checked before anything is returned: the manifest (format, model, signal,
    points, no unknown keys), the model (loaded with :func:`gearcore.load_model`), and every CSV
    file (header, columns, numbers, finite values, uniform increasing time, at least one
    revolution). DTE in unit "m" is converted to rad on the pinion with the model's Rb1; an angles
    set gets its DTE, tracking angle and measured speed derived (:mod:`gearcore.data.angle_set`).

    ``ratio``: what a mean angle ratio off z2/z1 by more than 0.2 % does in an angles set:
    ``"error"`` (default) raises, naming the measured ratio, the encoder whose scale is off and
    the counts_per_rev that would make the set consistent; ``"report"`` loads the set and leaves
    the finding in :attr:`MeasurementSet.ratio_checks` (``consistent`` is then False).
    ``scale``: factors (dimensionless) on the (pinion, gear) angles of an angles set, e.g. a ratio check's
    ``scale_fix``: the set as if its counts_per_rev were the check's ``counts_per_rev_fix``
    (``MeasurementSet.counts_per_rev`` then reports those).
    Raises ``ValueError`` naming the file, the line where there is one, and what was expected.
    """
    if ratio not in RATIO_MODES:
        raise ValueError(f"ratio = {ratio!r}: expected one of {', '.join(RATIO_MODES)}")
    factors = (1.0, 1.0) if scale is None else tuple(float(v) for v in scale)
    if len(factors) != 2 or not all(math.isfinite(v) and v > 0 for v in factors):
        raise ValueError(f"scale = {scale!r}: expected two factors > 0 on the (pinion, gear) angles")
    folder, manifest, text, table = _open_manifest(path)
    lines = _key_lines(text)
    loc = lambda section, key: _locate(manifest, lines, section, key)  # noqa: E731
    description = _check_top(table, manifest, loc)
    nominal = _check_model(table["model"], folder, loc)
    rb1 = float(nominal.geometry["base_radius_m"][0])
    teeth = (int(nominal["gear.teeth"][0]), int(nominal["gear.teeth"][1]))
    quantity, unit, reference, cpr = _check_signal(table["signal"], loc)
    raw_points = table["point"]
    if not isinstance(raw_points, list) or not raw_points or not all(isinstance(q, dict) for q in raw_points):
        raise ValueError(f"{loc(None, 'point')}: expected one or more [[point]] tables")
    seen: set[str] = set()
    specs = [_check_point(q, i, quantity, seen, loc) for i, q in enumerate(raw_points)]
    if quantity == "dte":
        if scale is not None:
            raise ValueError(f"{manifest}: scale is for angles sets; this set holds a DTE")
        points = [_read_dte_point(folder, s, unit, rb1) for s in specs]
    else:
        points = [_read_angle_point(folder, s, unit, reference, cpr, teeth, factors) for s in specs]
        if cpr is not None:
            cpr = (cpr[0] / factors[0], cpr[1] / factors[1])
    warnings = []
    for p in points:
        if p.ratio is not None and not p.ratio.consistent:
            if ratio == "error":
                raise ValueError(p.ratio.message)
            warnings.append(p.ratio.message)
        if p.nominal_rpm is not None and p.measured_rpm is not None and abs(p.measured_rpm / p.nominal_rpm - 1) > 0.05:
            warnings.append(f"{folder / p.file}: measured {p.measured_rpm:.6g} rpm, the manifest says "
                            f"{p.nominal_rpm:g} rpm; the measured speed is used")
    first_at: dict[tuple[float, float], str] = {}
    for sp in specs:  # a repeat run is legitimate, but it is said, not taken silently
        if sp.rpm is None:
            continue
        op = (sp.rpm, sp.torque)
        if op in first_at:
            warnings.append(f"{folder / sp.file}: the same operating point as {first_at[op]} ({op[0]:g} rpm, "
                            f"{op[1]:g} N m): read as a repeat measurement")
        else:
            first_at[op] = sp.file
    return MeasurementSet(path=folder, model=table["model"], description=description, quantity=quantity, unit=unit,
                          reference=reference, points=points, base_radius_m=rb1, counts_per_rev=cpr, teeth=teeth,
                          warnings=warnings)


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------


def _model_ref(model: str | Path | Model, target: Path) -> tuple[Model, str, str | None]:
    """(the model, how the manifest names it, the text of model.toml to copy into the set or None)."""
    if isinstance(model, Model):
        return model, "model.toml", model.to_toml()
    if str(model) in PRESETS:
        return load_model(str(model)), str(model), None
    mp = Path(model)
    if not mp.is_file():
        raise ValueError(f"model {str(model)!r}: not a preset ({', '.join(PRESETS)}) and no such model file")
    return load_model(mp), os.path.relpath(mp.resolve(), target.resolve()), None


def _write_set_folder(target: Path, files: Mapping[str, str], overwrite: bool,
                      check: Any = None) -> Path:
    """Write ``files`` (name → text) as the folder ``target``, whole or not at all: into a
    temporary sibling, fsynced, ``check(folder)`` (raises to refuse), then renamed into place. An
    existing non-empty folder is replaced only with ``overwrite`` (renamed aside, then deleted)."""
    if target.exists() and not target.is_dir():
        raise ValueError(f"{target}: exists and is not a folder; expected a folder path for the measurement set")
    if target.is_dir() and any(target.iterdir()) and not overwrite:
        raise ValueError(f"{target}: folder exists and is not empty; pass overwrite=True to replace it")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent))
    old: Path | None = None
    try:
        for name, text in files.items():
            (tmp / name).write_text(text)
        for f in tmp.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        if check is not None:
            check(tmp)
        if target.is_dir() and any(target.iterdir()):
            if not overwrite:
                raise ValueError(f"{target}: folder exists and is not empty; pass overwrite=True to replace it")
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
            os.replace(target, old)  # old was an empty folder: replaced by the existing set
            try:
                os.replace(tmp, target)
            except BaseException:
                os.replace(old, target)
                old = None
                raise
        else:
            os.replace(tmp, target)  # replaces a missing or empty folder
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return target


def _point_fields(obj: Any, i: int) -> tuple[float, float, np.ndarray, np.ndarray, float | None]:
    try:
        rpm, torque, t, dte = obj.rpm, obj.torque, obj.t, obj.dte
    except AttributeError:
        raise ValueError(f"point {i}: expected a MeasurementPoint (or an object with rpm, torque, t, dte)") from None
    if getattr(obj, "pinion_angle_rad", None) is not None:
        raise ValueError(f"point {i}: comes from an angles set (its t is not counted from the marker, its speed is "
                         f"measured, not constant); expected a DTE point: write angles with write_angle_set")
    if not is_number(rpm) or not math.isfinite(rpm) or rpm <= 0:
        raise ValueError(f"point {i}: rpm = {rpm!r}; expected a pinion speed > 0 rev/min")
    if not is_number(torque) or not math.isfinite(torque) or torque < 0:
        raise ValueError(f"point {i}: torque = {torque!r}; expected a pinion torque >= 0 N*m")
    gear = getattr(obj, "gear_angle_rad", None)
    if gear is not None and not (is_number(gear) and math.isfinite(gear)):
        raise ValueError(f"point {i}: gear_angle_rad = {gear!r}; expected a finite angle in rad (or None)")
    tt, vv = validate_record(t, dte, float(rpm), f"point {i} ({float(rpm):g} rpm)")
    return float(rpm), float(torque), tt, vv, None if gear is None else float(gear)


def write_measurement(path: str | Path, points: Sequence[Any], model: str | Path | Model = "chen2014",
                      unit: str = "rad", description: str = "", overwrite: bool = False) -> Path:
    """Write a DTE measurement set folder (``measurement.toml`` and ``p000.csv``, ``p001.csv``, ...).

    ``points``: :class:`MeasurementPoint` objects (or anything with ``rpm``, ``torque``, ``t`` in s
    and ``dte`` in rad, such as a :class:`gearcore.Response`; an optional ``gear_angle_rad`` is
    written too); DTE is written in ``unit`` ("rad", or "m" = rad · Rb1 of the model); ``t`` as
    given (its start counts: t = 0 is the marker). ``model``: a preset name, a model TOML path (as
    seen from the current folder; the manifest records it relative to the set folder), or a
    :class:`Model` (copied into the set as ``model.toml``). Numbers are written with ``repr``
    (shortest exact round trip).

    Whole or not at all (see :func:`_write_set_folder`); an existing non-empty folder is refused
    unless ``overwrite``. Returns the folder path.
    """
    target = Path(path)
    if unit not in UNITS:
        raise ValueError(f"unit {unit!r}: expected 'rad' (on the pinion) or 'm' (along the line of action)")
    if not isinstance(description, str):
        raise ValueError("description: expected a string")
    if not points:
        raise ValueError("points: expected at least one operating point")
    nominal, model_ref, model_text = _model_ref(model, target)
    rb1 = float(nominal.geometry["base_radius_m"][0])
    fields = [_point_fields(obj, i) for i, obj in enumerate(points)]
    manifest: dict[str, Any] = {"format": FORMAT, "model": model_ref, "description": description,
                                "signal": {"quantity": "dte", "unit": unit, "reference": "once-per-rev"},
                                "point": []}
    files: dict[str, str] = {}
    for i, (rpm, torque, t, dte, gear) in enumerate(fields):
        name = f"p{i:03d}.csv"
        files[name] = _csv_text(t, from_rad(dte, unit, rb1), "t,dte")
        entry: dict[str, Any] = {"file": name, "rpm": rpm, "torque": torque}
        if gear is not None:
            entry["gear_angle_rad"] = gear
        manifest["point"].append(entry)
    if model_text is not None:
        files[model_ref] = model_text
    files[MANIFEST] = tomli_w.dumps(manifest)
    return _write_set_folder(target, files, overwrite)


@dataclass(eq=False)
class AngleRecord:
    """One point of an angles set to write: the two encoder angles as recorded."""

    t: np.ndarray          #: time, s (uniform step, any start)
    pinion: np.ndarray     #: pinion angle in the set's unit (counts or rad), either sign
    gear: np.ndarray       #: gear angle in the set's unit
    torque: float          #: pinion torque, N·m
    rpm: float | None = None   #: nominal pinion speed, rev/min (optional)


def _angles_manifest(model_ref: str, description: str, unit: str, cpr: list[int | float] | None, reference: str,
                     points: list[tuple[str, float, float | None]]) -> str:
    """The manifest of an angles set as a user would write it (counts_per_rev on one line, to edit)."""
    q = lambda v: tomli_w.dumps({"k": v}).split("=", 1)[1].strip()  # noqa: E731  a TOML string or number
    lines = [f"format = {q(FORMAT)}", f"model = {q(model_ref)}"]
    if description:
        lines.append(f"description = {q(description)}")
    lines += ["", "[signal]", 'quantity = "angles"', f"unit = {q(unit)}"]
    if cpr is not None:
        lines.append(f"counts_per_rev = [{q(cpr[0])}, {q(cpr[1])}]   # pinion, gear")
    lines.append(f"reference = {q(reference)}")
    for name, torque, rpm in points:
        lines += ["", "[[point]]", f"file = {q(name)}", f"torque = {q(torque)}"]
        if rpm is not None:
            lines.append(f"rpm = {q(rpm)}")
    return "\n".join(lines) + "\n"


def write_angle_set(path: str | Path, records: Sequence[AngleRecord], model: str | Path | Model = "chen2014",
                    unit: str = "counts", counts_per_rev: Sequence[float] | None = None, reference: str = "none",
                    description: str = "", overwrite: bool = False) -> Path:
    """Write an angles measurement set (``quantity = "angles"``, point files ``t,pinion,gear``).

    The set is read back before it is moved into place (every check of :func:`read_measurement`
    but the ratio check, which reports: a set with a wrong ``counts_per_rev`` is what a rig may
    well hand over, and writing it is no error). Whole or not at all. Returns the folder path.
    """
    target = Path(path)
    if unit not in ANGLE_UNITS:
        raise ValueError(f"unit {unit!r}: expected one of {', '.join(ANGLE_UNITS)}")
    if reference not in ANGLE_REFERENCES:
        raise ValueError(f"reference {reference!r}: expected one of {', '.join(ANGLE_REFERENCES)}")
    if not records:
        raise ValueError("records: expected at least one operating point")
    _, model_ref, model_text = _model_ref(model, target)
    cpr: list[int | float] | None = None
    if unit == "counts":
        if counts_per_rev is None or len(counts_per_rev) != 2:
            raise ValueError("counts_per_rev: expected [pinion, gear] counts per revolution with unit 'counts'")
        cpr = [int(c) if float(c).is_integer() else float(c) for c in counts_per_rev]
    files: dict[str, str] = {}
    points = []
    for i, r in enumerate(records):
        name = f"p{i:03d}.csv"
        files[name] = csv_text([r.t, r.pinion, r.gear], "t,pinion,gear")
        points.append((name, float(r.torque), None if r.rpm is None else float(r.rpm)))
    if model_text is not None:
        files[model_ref] = model_text
    files[MANIFEST] = _angles_manifest(model_ref, description, unit, cpr, reference, points)

    def check(folder: Path) -> None:  # errors name the set being written, not its temporary folder
        try:
            read_measurement(folder, ratio="report")
        except ValueError as e:
            raise ValueError(str(e).replace(str(folder), str(target))) from None

    return _write_set_folder(target, files, overwrite, check=check)


__all__ = [
    "ANGLE_REFERENCES", "ANGLE_UNITS", "AngleRecord", "FORMAT", "MANIFEST", "MeasurementPoint", "MeasurementSet",
    "UNIFORM_RTOL", "base_radius_of", "from_rad", "read_measurement", "read_record_csv", "to_rad",
    "validate_record", "write_angle_set", "write_measurement",
]
