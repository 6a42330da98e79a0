"""Measured dynamic transmission error: the measurement-set format (docs/data-format.md).

A *measurement set* is a folder holding ``measurement.toml`` and one CSV file per operating point
(header ``t,dte``; ``t`` in s, ``dte`` in the manifest's unit, ``"rad"`` on the pinion or ``"m"``
along the line of action). :func:`read_measurement` validates the whole set before it returns
(nothing is half-read) and every problem is a :class:`ValueError` naming the file, the line where
there is one, and what was expected. :func:`write_measurement` writes a set whole or not at all.

Order tracking of the records lives in :mod:`gearcore.signal`.
"""
from __future__ import annotations

import math
import numbers
import os
import re
import shutil
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np
import tomli_w
from numpy.typing import ArrayLike

from ..model import PRESETS, Model, load_model

FORMAT = "gearcore-measurement/1"
MANIFEST = "measurement.toml"
UNITS = ("rad", "m")
QUANTITIES = ("dte",)
REFERENCES = ("once-per-rev",)

#: uniform-sampling tolerance: |dt_i - step| <= UNIFORM_RTOL * step (+ rounding of the t values)
UNIFORM_RTOL = 1e-6

_TOP_KEYS = ("format", "model", "description", "signal", "point")
_SIGNAL_KEYS = ("quantity", "unit", "reference")
_POINT_KEYS = ("file", "rpm", "torque")


# --------------------------------------------------------------------------------------------
# data classes
# --------------------------------------------------------------------------------------------


@dataclass(eq=False)
class MeasurementPoint:
    """One operating point of a measurement set.

    ``dte`` is always in rad on the pinion (converted from the set's unit on reading); its mean
    level is arbitrary (encoder zero). ``t`` is in s, uniformly sampled, t = 0 at the marker.
    """

    file: str          #: CSV file name, relative to the set folder
    rpm: float         #: nominal pinion speed, rev/min
    torque: float      #: pinion torque, N·m
    t: np.ndarray      #: time, s
    dte: np.ndarray    #: dynamic transmission error, rad on the pinion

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
        """Samples per pinion revolution at the nominal speed (not necessarily an integer)."""
        return self.sample_rate_hz / self.shaft_frequency_hz

    def mesh_frequency_hz(self, teeth: int) -> float:
        """Mesh frequency z1·rpm/60, Hz."""
        return teeth * self.shaft_frequency_hz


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
# record validation (shared by the reader, the writer and gearcore.te)
# --------------------------------------------------------------------------------------------


def _csv_line(row: int) -> str:
    """Location of data row ``row`` (0-based) in a CSV file with one header line."""
    return f", line {row + 2}"


def _sample(row: int) -> str:
    return f", sample {row}"


def validate_record(t: ArrayLike, values: ArrayLike, rpm: float | None, where: str,
                    location: Callable[[int], str] = _sample, *, value_name: str = "dte",
                    uniform: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Check a record and return it as float arrays: 1-D, equal lengths, at least 2 samples,
    finite, ``t`` strictly increasing and (if ``uniform``) uniformly stepped, and covering at
    least one pinion revolution at ``rpm`` (duration = t[-1] − t[0] + step ≥ 60/rpm s; for a
    uniform record that is samples × step).

    ``where`` names the record in messages (a file path); ``location(row)`` names a row in it
    (", line 17" for CSV files). Raises ``ValueError``.
    """
    tt = np.asarray(t, dtype=float)
    vv = np.asarray(values, dtype=float)
    if tt.ndim != 1 or vv.ndim != 1 or tt.size != vv.size:
        raise ValueError(f"{where}: t and {value_name} must be 1-D arrays of equal length "
                         f"(got shapes {tt.shape} and {vv.shape})")
    n = tt.size
    if n < 2:
        raise ValueError(f"{where}: {n} sample(s); expected at least 2 (the time step needs two samples)")
    for name, arr in (("t", tt), (value_name, vv)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            r = int(bad[0])
            raise ValueError(f"{where}{location(r)}: {name} is {float(arr[r])}; expected a finite number")
    dt = np.diff(tt)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        r = int(bad[0]) + 1
        raise ValueError(f"{where}{location(r)}: t = {float(tt[r])!r} s is not greater than the previous "
                         f"t = {float(tt[r - 1])!r} s; expected strictly increasing time")
    step = float(np.median(dt))
    if uniform:
        tol = UNIFORM_RTOL * step + 16.0 * np.finfo(float).eps * max(abs(tt[0]), abs(tt[-1]))
        bad = np.flatnonzero(np.abs(dt - step) > tol)
        if bad.size:
            r = int(bad[0]) + 1
            raise ValueError(f"{where}{location(r)}: time step {dt[r - 1]:.10g} s from the previous sample "
                             f"differs from the record's step {step:.10g} s by {abs(dt[r - 1] - step) / step:.3g} "
                             f"of a step; expected uniform sampling (relative tolerance {UNIFORM_RTOL:g})")
    if rpm is not None:
        needed = 60.0 / rpm
        duration = float(tt[-1] - tt[0]) + step  # = samples × step when uniform
        if duration < needed * (1.0 - 1e-9):
            raise ValueError(f"{where}: the record lasts {duration:.6g} s ({n} samples at {1.0 / step:.6g} Hz), "
                             f"{duration / needed:.4g} of a pinion revolution; at {rpm:g} rpm one revolution "
                             f"takes {needed:.6g} s: expected at least {needed:.6g} s (one whole revolution)")
    return tt, vv


def _parse_lines_slowly(path: Path, body: list[str], columns: tuple[str, str]) -> np.ndarray:
    """Line-by-line parse, only to locate an error the fast path found (or to read what it refused)."""
    out = np.empty((len(body), 2))
    expected = ",".join(columns)
    for i, line in enumerate(body):
        no = i + 2
        parts = line.split(",")
        if len(parts) != 2:
            if not line.strip():
                raise ValueError(f"{path}, line {no}: empty line; expected two columns '{expected}'")
            what = "missing column" if len(parts) < 2 else "extra column"
            raise ValueError(f"{path}, line {no}: {what}: {len(parts)} value(s) in {line!r}; "
                             f"expected two columns '{expected}'")
        for j, part in enumerate(parts):
            try:
                x = float(part)
            except ValueError:
                raise ValueError(f"{path}, line {no}: {columns[j]} = {part.strip()!r} is not a number; "
                                 f"expected a decimal number") from None
            if not math.isfinite(x):
                raise ValueError(f"{path}, line {no}: {columns[j]} is {part.strip()}; expected a finite number")
            out[i, j] = x
    return out


def read_record_csv(path: str | Path, value_column: str = "dte", rpm: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a two-column CSV record with header exactly ``t,<value_column>``.

    Returns (t in s, values in the file's unit). Validates as :func:`validate_record` does
    (``rpm`` given: at least one revolution). Every error is a ``ValueError`` naming the file and
    the line. Fast path: :func:`numpy.loadtxt`; a line-by-line pass runs only to locate an error.
    """
    path = Path(path)
    columns = ("t", value_column)
    expected = ",".join(columns)
    try:
        raw = path.read_bytes()
    except ValueError as e:  # e.g. an embedded null byte in the name
        raise ValueError(f"{str(path)!r}: unusable file name ({e}); expected a CSV file with header '{expected}'") from None
    except FileNotFoundError:
        raise ValueError(f"{path}: file not found; expected a CSV file with header '{expected}'") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a folder; expected a CSV file with header '{expected}'") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text (byte {e.start}); expected a CSV file with header '{expected}'") from None
    lines = text.splitlines()
    if not lines:
        raise ValueError(f"{path}, line 1: empty file; expected the header '{expected}'")
    if [c.strip() for c in lines[0].split(",")] != list(columns):
        raise ValueError(f"{path}, line 1: header {lines[0]!r}; expected exactly '{expected}'")
    end = len(lines)
    while end > 1 and not lines[end - 1].strip():  # trailing empty lines are harmless
        end -= 1
    body = lines[1:end]
    if len(body) < 2:
        raise ValueError(f"{path}: {len(body)} data line(s); expected at least 2 lines of '{expected}'")
    data: np.ndarray | None
    try:
        data = np.loadtxt(body, delimiter=",", comments=None, dtype=float, ndmin=2)
    except ValueError:
        data = None
    if data is None or data.shape != (len(body), 2):
        data = _parse_lines_slowly(path, body, columns)
    return validate_record(data[:, 0], data[:, 1], rpm, str(path), _csv_line, value_name=value_column)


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


def _is_number(v: Any) -> bool:
    """A real number that fits a float (a 400-digit TOML integer does not)."""
    if not isinstance(v, numbers.Real) or isinstance(v, (bool, np.bool_)):
        return False
    try:
        float(v)
    except OverflowError:
        return False
    return True


def _locate(path: str | Path, lines: dict[tuple[Any, str], int], section: Any, key: str) -> str:
    no = lines.get((section, key)) or lines.get((section, ""))
    return f"{path}, line {no}" if no else f"{path}"


def read_measurement(path: str | Path) -> MeasurementSet:
    """Read and validate a measurement set (a folder, or its ``measurement.toml``).

    Everything is checked before anything is returned: the manifest (format, model, signal,
    points, no unknown keys), the model (loaded with :func:`gearcore.load_model`), and every CSV
    file (header, columns, numbers, finite values, uniform increasing time, at least one
    revolution). DTE in unit "m" is converted to rad on the pinion with the model's Rb1.
    Raises ``ValueError`` naming the file, the line where there is one, and what was expected.
    """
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
    lines = _key_lines(text)
    loc = lambda section, key: _locate(manifest, lines, section, key)  # noqa: E731

    for key in table:
        if key not in _TOP_KEYS:
            raise ValueError(f"{loc(None, key)}: unknown key {key!r}; expected only {', '.join(_TOP_KEYS)}")
    for key in ("format", "model", "signal", "point"):
        if key not in table:
            raise ValueError(f"{manifest}: missing key {key!r}; expected {', '.join(_TOP_KEYS)} (description optional)")

    fmt = table["format"]
    if fmt != FORMAT:
        raise ValueError(f"{loc(None, 'format')}: format = {fmt!r}; expected {FORMAT!r}")

    description = table.get("description", "")
    if not isinstance(description, str):
        raise ValueError(f"{loc(None, 'description')}: description must be a string")

    model = table["model"]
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
        nominal = load_model(source)
    except ValueError as e:
        raise ValueError(f"{loc(None, 'model')}: model {model!r}: {e}") from None
    rb1 = float(nominal.geometry["base_radius_m"][0])

    signal = table["signal"]
    sig_sec = ("signal", None)
    if not isinstance(signal, dict):
        raise ValueError(f"{loc(None, 'signal')}: signal must be a table [signal]")
    for key in signal:
        if key not in _SIGNAL_KEYS:
            raise ValueError(f"{loc(sig_sec, key)}: unknown key signal.{key}; expected only "
                             f"{', '.join(_SIGNAL_KEYS)}")
    for key, allowed, what in (("quantity", QUANTITIES, "dynamic transmission error on the pinion"),
                               ("unit", UNITS, "rad on the pinion or m along the line of action"),
                               ("reference", REFERENCES, "t = 0 at the pinion's once-per-revolution marker")):
        if key not in signal:
            raise ValueError(f"{loc(sig_sec, '')}: missing key signal.{key}; expected "
                             f"{' or '.join(repr(a) for a in allowed)} ({what})")
        if signal[key] not in allowed:
            raise ValueError(f"{loc(sig_sec, key)}: signal.{key} = {signal[key]!r}; expected "
                             f"{' or '.join(repr(a) for a in allowed)} ({what})")
    unit = signal["unit"]

    raw_points = table["point"]
    if not isinstance(raw_points, list) or not raw_points or not all(isinstance(q, dict) for q in raw_points):
        raise ValueError(f"{loc(None, 'point')}: expected one or more [[point]] tables")
    specs: list[tuple[str, float, float]] = []
    seen: set[str] = set()
    for i, q in enumerate(raw_points):
        sec = ("point", i)
        name = f"point {i + 1}"
        for key in q:
            if key not in _POINT_KEYS:
                raise ValueError(f"{loc(sec, key)}: {name}: unknown key {key!r}; expected only "
                                 f"{', '.join(_POINT_KEYS)}")
        for key in _POINT_KEYS:
            if key not in q:
                raise ValueError(f"{loc(sec, '')}: {name}: missing key {key!r}; expected "
                                 f"{', '.join(_POINT_KEYS)}")
        file = q["file"]
        if not isinstance(file, str) or not file:
            raise ValueError(f"{loc(sec, 'file')}: {name}: file = {file!r}; expected a CSV file name")
        if file in seen:
            raise ValueError(f"{loc(sec, 'file')}: {name}: file {file!r} is listed twice; expected one file per point")
        seen.add(file)
        rpm, torque = q["rpm"], q["torque"]
        if not _is_number(rpm) or not math.isfinite(rpm) or rpm <= 0:
            raise ValueError(f"{loc(sec, 'rpm')}: {name} ({file}): rpm = {rpm!r}; expected a pinion "
                             f"speed > 0 rev/min")
        if not _is_number(torque) or not math.isfinite(torque) or torque < 0:
            raise ValueError(f"{loc(sec, 'torque')}: {name} ({file}): torque = {torque!r}; expected a "
                             f"pinion torque >= 0 N*m")
        specs.append((file, float(rpm), float(torque)))

    points = []
    for file, rpm, torque in specs:
        t, v = read_record_csv(folder / file, "dte", rpm)
        points.append(MeasurementPoint(file=file, rpm=rpm, torque=torque, t=t, dte=to_rad(v, unit, rb1)))
    return MeasurementSet(path=folder, model=model, description=description, quantity=signal["quantity"],
                          unit=unit, reference=signal["reference"], points=points, base_radius_m=rb1)


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------


def _csv_text(t: np.ndarray, v: np.ndarray, header: str) -> str:
    """CSV text with shortest round-trip (repr) numbers: exact on reading back."""
    body = "\n".join(map(",".join, zip(map(repr, t.tolist()), map(repr, v.tolist()))))
    return f"{header}\n{body}\n"


def _point_fields(obj: Any, i: int) -> tuple[float, float, np.ndarray, np.ndarray]:
    try:
        rpm, torque, t, dte = obj.rpm, obj.torque, obj.t, obj.dte
    except AttributeError:
        raise ValueError(f"point {i}: expected a MeasurementPoint (or an object with rpm, torque, t, dte)") from None
    if not _is_number(rpm) or not math.isfinite(rpm) or rpm <= 0:
        raise ValueError(f"point {i}: rpm = {rpm!r}; expected a pinion speed > 0 rev/min")
    if not _is_number(torque) or not math.isfinite(torque) or torque < 0:
        raise ValueError(f"point {i}: torque = {torque!r}; expected a pinion torque >= 0 N*m")
    tt, vv = validate_record(t, dte, float(rpm), f"point {i} ({float(rpm):g} rpm)")
    return float(rpm), float(torque), tt, vv


def write_measurement(path: str | Path, points: Sequence[Any], model: str | Path | Model = "chen2014",
                      unit: str = "rad", description: str = "", overwrite: bool = False) -> Path:
    """Write a measurement set folder (``measurement.toml`` and ``p000.csv``, ``p001.csv``, ...).

    ``points``: :class:`MeasurementPoint` objects (or anything with ``rpm``, ``torque``, ``t`` in s
    and ``dte`` in rad, such as a :class:`gearcore.Response`); DTE is written in ``unit`` ("rad",
    or "m" = rad · Rb1 of the model). ``model``: a preset name, a model TOML path (as seen from the
    current folder; the manifest records it relative to the set folder), or a :class:`Model`
    (copied into the set as ``model.toml``). Numbers are written with ``repr`` (shortest exact
    round trip).

    The set is written into a temporary sibling folder, checked, then renamed into place, so an
    interrupted write leaves nothing half-written. An existing non-empty folder is refused unless
    ``overwrite``; then it is replaced (renamed aside, then deleted once the new set is in place).
    Returns the folder path.
    """
    target = Path(path)
    if unit not in UNITS:
        raise ValueError(f"unit {unit!r}: expected 'rad' (on the pinion) or 'm' (along the line of action)")
    if not isinstance(description, str):
        raise ValueError("description: expected a string")
    if not points:
        raise ValueError("points: expected at least one operating point")
    model_text: str | None = None
    if isinstance(model, Model):
        nominal, model_ref, model_text = model, "model.toml", model.to_toml()
    elif str(model) in PRESETS:
        nominal, model_ref = load_model(str(model)), str(model)
    else:
        mp = Path(model)
        if not mp.is_file():
            raise ValueError(f"model {str(model)!r}: not a preset ({', '.join(PRESETS)}) and no such model file")
        nominal = load_model(mp)
        model_ref = os.path.relpath(mp.resolve(), target.resolve())
    rb1 = float(nominal.geometry["base_radius_m"][0])
    fields = [_point_fields(obj, i) for i, obj in enumerate(points)]

    if target.exists() and not target.is_dir():
        raise ValueError(f"{target}: exists and is not a folder; expected a folder path for the measurement set")
    if target.is_dir() and any(target.iterdir()) and not overwrite:
        raise ValueError(f"{target}: folder exists and is not empty; pass overwrite=True to replace it")

    manifest: dict[str, Any] = {"format": FORMAT, "model": model_ref, "description": description,
                                "signal": {"quantity": "dte", "unit": unit, "reference": "once-per-rev"},
                                "point": []}
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent))
    old: Path | None = None
    try:
        for i, (rpm, torque, t, dte) in enumerate(fields):
            name = f"p{i:03d}.csv"
            (tmp / name).write_text(_csv_text(t, from_rad(dte, unit, rb1), "t,dte"))
            manifest["point"].append({"file": name, "rpm": rpm, "torque": torque})
        if model_text is not None:
            (tmp / model_ref).write_text(model_text)
        (tmp / MANIFEST).write_text(tomli_w.dumps(manifest))
        for f in tmp.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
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


__all__ = [
    "FORMAT", "MANIFEST", "MeasurementPoint", "MeasurementSet", "base_radius_of", "from_rad",
    "read_measurement", "read_record_csv", "to_rad", "validate_record", "write_measurement",
]
