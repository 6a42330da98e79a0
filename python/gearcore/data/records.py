"""CSV records of measurement sets: validation and reading of ``t,<columns...>`` files, and the CSV
text the writers produce (docs/data-format.md).

Every problem is a ``ValueError`` naming the file, the line where there is one, and what was
expected. Reading is whole or nothing: a record is validated completely before it is returned.
"""
from __future__ import annotations

import math
import numbers
import re
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

#: uniform-sampling tolerance of a time column given as numbers (no printed resolution):
#: |dt_i - step| <= UNIFORM_RTOL * step (+ rounding of the t values). A column read from a file is
#: judged by the resolution it is printed with instead (:func:`uniform_time`).
UNIFORM_RTOL = 1e-6


def is_number(v: Any) -> bool:
    """A real number that fits a float (a 400-digit TOML integer does not)."""
    if not isinstance(v, numbers.Real) or isinstance(v, (bool, np.bool_)):
        return False
    try:
        float(v)
    except OverflowError:
        return False
    return True


def csv_line(row: int) -> str:
    """Location of data row ``row`` (0-based) in a CSV file with one header line."""
    return f", line {row + 2}"


def _sample(row: int) -> str:
    return f", sample {row}"


def check_time(t: ArrayLike, where: str, location: Callable[[int], str] = _sample,
               uniform: bool = True) -> tuple[np.ndarray, float]:
    """Check a time column (finite, strictly increasing, uniformly stepped if ``uniform``) and
    return it with its step (median difference, s). Raises ``ValueError``."""
    tt = np.asarray(t, dtype=float)
    bad = np.flatnonzero(~np.isfinite(tt))
    if bad.size:
        r = int(bad[0])
        raise ValueError(f"{where}{location(r)}: t is {float(tt[r])}; expected a finite number")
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
    return tt, step


_NUMBER = re.compile(r"[ \t]*[+-]?(\d*)\.?(\d*)(?:e([+-]?\d+))?[ \t\r]*\n")


def printed_resolution(tokens: Sequence[str], values: np.ndarray) -> np.ndarray:
    """The resolution each value of a column is printed with, in the column's unit: half of it is
    the most the printed number can differ from the value that was written.

    The column's format is inferred from all its numbers: the finest last decimal place any of them
    carries (10^L_min: a fixed number of decimals, "%.9f") and the most significant digits any of
    them carries (P: a relative precision, "%.10e", "%.9g", or repr's shortest round trip). A value
    printed with fewer digits (trailing zeros dropped, "0.5" in a "%.9g" column) is as precise as the
    column's format: its resolution is max(10^L_min, 10^(floor(log10|v|) - P + 1))."""
    parts = _NUMBER.findall("\n".join(tokens).lower() + "\n")   # (integer digits, decimals, exponent) per token
    if len(parts) != len(tokens):
        raise ValueError(f"printed_resolution: {len(tokens)} numbers expected, {len(parts)} found")
    decimals = np.fromiter((len(d) for _, d, _ in parts), float, len(parts))
    exponent = np.fromiter((int(e) if e else 0 for _, _, e in parts), float, len(parts))
    digits = np.fromiter((len((i + d).lstrip("0")) for i, d, _ in parts), float, len(parts))
    last_place = exponent - decimals
    finest = 10.0 ** float(last_place.min())
    precision = max(float(digits.max()), 1.0)
    v = np.abs(np.asarray(values, float))
    with np.errstate(divide="ignore"):
        magnitude = np.where(v > 0, np.floor(np.log10(np.where(v > 0, v, 1.0))), -np.inf)
    return np.maximum(finest, 10.0 ** (magnitude - precision + 1.0))


def uniform_time(t: np.ndarray, resolution_s: np.ndarray, where: str,
                 location: Callable[[int], str] = _sample) -> tuple[np.ndarray, float]:
    """A time column read from a file, checked for uniform sampling within the resolution it is
    printed with (``resolution_s``, per sample, s: :func:`printed_resolution`): each step may differ
    from the record's by the rounding of its two ends, half a resolution each, and no more. A column
    that is uniform only within its rounding (a 25.6 kHz record written with 9 decimals) is returned
    as the uniform grid fitted to it (its step by least squares, centred: at most a resolution
    from each printed value), not as the rounded numbers; a column uniform as printed is returned as it is. Returns
    (t in s, step in s). Raises ``ValueError`` naming the sample that is off."""
    tt, step = check_time(t, where, location, uniform=False)
    res = np.broadcast_to(np.asarray(resolution_s, float), tt.shape)
    dt = np.diff(tt)
    exact_tol = UNIFORM_RTOL * step + 16.0 * np.finfo(float).eps * max(abs(tt[0]), abs(tt[-1]))
    if np.all(np.abs(dt - step) <= exact_tol):
        return tt, step
    n = tt.size
    # the record's step: the mean of the steps that are the median's to within their rounding (a gap
    # or a jump elsewhere does not move it), accurate to about a resolution / sqrt(steps)
    near = np.abs(dt - step) <= 2.0 * np.maximum(res[1:], res[:-1]) + exact_tol
    mean_step = float(np.mean(dt[near]))
    # each end of a step rounded by half a resolution
    tol = 0.5 * (res[1:] + res[:-1]) * (1.0 + 4.0 / math.sqrt(max(int(near.sum()), 1))) \
        + 16.0 * np.finfo(float).eps * np.abs(tt[1:])
    bad = np.flatnonzero(np.abs(dt - mean_step) > tol)
    if bad.size:
        r = int(bad[0]) + 1
        raise ValueError(f"{where}{location(r)}: time step {dt[r - 1]:.10g} s from the previous sample "
                         f"differs from the record's step {mean_step:.10g} s by {abs(dt[r - 1] - mean_step):.3g} s "
                         f"({abs(dt[r - 1] - mean_step) / mean_step:.3g} of a step); expected uniform sampling "
                         f"within the rounding of the time stamps as printed (resolution {res[r]:.3g} s: at most "
                         f"{tol[r - 1]:.3g} s)")
    i = np.arange(n, dtype=float)
    slope, intercept = np.polyfit(i, tt, 1)
    resid = tt - (intercept + slope * i)
    grid = intercept + 0.5 * (resid.max() + resid.min()) + slope * i   # centred: the largest deviation least
    off = np.abs(grid - tt)
    worst = int(np.argmax(off - res))
    if off[worst] > res[worst] + 16.0 * np.finfo(float).eps * abs(tt[worst]):  # a clock that wanders, not rounding
        raise ValueError(f"{where}{location(worst)}: t = {float(tt[worst])!r} s lies {off[worst]:.3g} s from the "
                         f"uniform grid fitted to the record (step {slope:.10g} s), more than its printed resolution "
                         f"{res[worst]:.3g} s; expected uniform sampling")
    return grid, float(slope)


def check_revolution(duration_s: float, rpm: float, where: str, n: int, step: float) -> None:
    """A record of ``duration_s`` must cover one pinion revolution at ``rpm``."""
    needed = 60.0 / rpm
    if duration_s < needed * (1.0 - 1e-9):
        raise ValueError(f"{where}: the record lasts {duration_s:.6g} s ({n} samples at {1.0 / step:.6g} Hz), "
                         f"{duration_s / needed:.4g} of a pinion revolution; at {rpm:g} rpm one revolution "
                         f"takes {needed:.6g} s: expected at least {needed:.6g} s (one whole revolution)")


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
    tt, step = check_time(tt, where, location, uniform)
    if rpm is not None:
        check_revolution(float(tt[-1] - tt[0]) + step, rpm, where, n, step)  # = samples × step when uniform
    return tt, vv


def _parse_lines_slowly(path: Path, body: list[str], columns: Sequence[str]) -> np.ndarray:
    """Line-by-line parse, only to locate an error the fast path found (or to read what it refused)."""
    ncol = len(columns)
    out = np.empty((len(body), ncol))
    expected = ",".join(columns)
    words = {2: "two", 3: "three", 4: "four", 5: "five"}
    how_many = f"{words.get(ncol, ncol)} columns"
    for i, line in enumerate(body):
        no = i + 2
        parts = line.split(",")
        if len(parts) != ncol:
            if not line.strip():
                raise ValueError(f"{path}, line {no}: empty line; expected {how_many} '{expected}'")
            what = "missing column" if len(parts) < ncol else "extra column"
            raise ValueError(f"{path}, line {no}: {what}: {len(parts)} value(s) in {line!r}; "
                             f"expected {how_many} '{expected}'")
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


def read_columns_csv(path: str | Path, headers: Sequence[Sequence[str]]) -> tuple[tuple[str, ...], np.ndarray]:
    """Read a CSV file whose header is exactly one of ``headers`` (each a tuple of column names).

    Returns (the header found, the data as an (n, columns) float array: every value a finite
    number, at least two data lines). Nothing about the time column is checked here. Fast path:
    :func:`numpy.loadtxt`; a line-by-line pass runs only to locate an error.
    """
    found, data, _ = read_columns_resolved(path, headers)
    return found, data


def read_columns_resolved(path: str | Path, headers: Sequence[Sequence[str]]
                          ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """:func:`read_columns_csv`, and the resolution each value is printed with (an (n, columns)
    array in the columns' units: :func:`printed_resolution`)."""
    path = Path(path)
    headers = [tuple(h) for h in headers]
    expected = " or ".join(f"'{','.join(h)}'" for h in headers)
    try:
        raw = path.read_bytes()
    except ValueError as e:  # e.g. an embedded null byte in the name
        raise ValueError(f"{str(path)!r}: unusable file name ({e}); expected a CSV file with header {expected}") from None
    except FileNotFoundError:
        raise ValueError(f"{path}: file not found; expected a CSV file with header {expected}") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a folder; expected a CSV file with header {expected}") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text (byte {e.start}); expected a CSV file with header {expected}") from None
    lines = text.splitlines()
    if not lines:
        raise ValueError(f"{path}, line 1: empty file; expected the header {expected}")
    found = tuple(c.strip() for c in lines[0].split(","))
    if found not in headers:
        raise ValueError(f"{path}, line 1: header {lines[0]!r}; expected exactly {expected}")
    end = len(lines)
    while end > 1 and not lines[end - 1].strip():  # trailing empty lines are harmless
        end -= 1
    body = lines[1:end]
    if len(body) < 2:
        raise ValueError(f"{path}: {len(body)} data line(s); expected at least 2 lines of '{','.join(found)}'")
    data: np.ndarray | None
    try:
        data = np.loadtxt(body, delimiter=",", comments=None, dtype=float, ndmin=2)
    except ValueError:
        data = None
    if data is None or data.shape != (len(body), len(found)) or not np.all(np.isfinite(data)):
        data = _parse_lines_slowly(path, body, found)
    columns = list(zip(*(line.split(",") for line in body)))
    resolution = np.column_stack([printed_resolution(col, data[:, j]) for j, col in enumerate(columns)])
    return found, data, resolution


def read_record_csv(path: str | Path, value_column: str | Sequence[str] = "dte",
                    rpm: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a two-column CSV record with header exactly ``t,<value_column>`` (``value_column`` may
    be a sequence of accepted names, e.g. ``("dte", "te")``).

    Returns (t in s, values in the file's unit). Validates as :func:`validate_record` does
    (``rpm`` given: at least one revolution). Every error is a ``ValueError`` naming the file and
    the line.
    """
    t, v, _ = read_record_resolved(path, value_column, rpm)
    return t, v


def read_record_resolved(path: str | Path, value_column: str | Sequence[str] = "dte",
                         rpm: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`read_record_csv`, with the time stamps judged by the resolution they are printed with
    (:func:`uniform_time`: a column uniform only within its rounding comes back as the fitted
    uniform grid), and the values' printed resolution (the median over the record, in the file's
    unit). Returns (t in s, values, value resolution)."""
    names = [value_column] if isinstance(value_column, str) else list(value_column)
    found, data, res = read_columns_resolved(path, [("t", n) for n in names])
    where = str(Path(path))
    t, v = validate_record(data[:, 0], data[:, 1], None, where, csv_line, value_name=found[1], uniform=False)
    t, step = uniform_time(t, res[:, 0], where, csv_line)
    if rpm is not None:
        check_revolution(float(t[-1] - t[0]) + step, rpm, where, t.size, step)
    return t, v, float(np.median(res[:, 1]))


def csv_text(columns: Sequence[np.ndarray], header: str) -> str:
    """CSV text with shortest round-trip (repr) numbers: exact on reading back."""
    body = "\n".join(map(",".join, zip(*(map(repr, np.asarray(c, dtype=float).tolist()) for c in columns))))
    return f"{header}\n{body}\n"


__all__ = ["UNIFORM_RTOL", "check_time", "csv_line", "csv_text", "is_number", "printed_resolution",
           "read_columns_csv", "read_columns_resolved", "read_record_csv", "read_record_resolved", "uniform_time",
           "validate_record"]
