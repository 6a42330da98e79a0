"""CSV records of measurement sets: validation and reading of ``t,<columns...>`` files, and the CSV
text the writers produce (docs/data-format.md).

Every problem is a ``ValueError`` naming the file, the line where there is one, and what was
expected. Reading is whole or nothing: a record is validated completely before it is returned.
"""
from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

#: uniform-sampling tolerance: |dt_i - step| <= UNIFORM_RTOL * step (+ rounding of the t values)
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
    return found, data


def read_record_csv(path: str | Path, value_column: str | Sequence[str] = "dte",
                    rpm: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a two-column CSV record with header exactly ``t,<value_column>`` (``value_column`` may
    be a sequence of accepted names, e.g. ``("dte", "te")``).

    Returns (t in s, values in the file's unit). Validates as :func:`validate_record` does
    (``rpm`` given: at least one revolution). Every error is a ``ValueError`` naming the file and
    the line.
    """
    names = [value_column] if isinstance(value_column, str) else list(value_column)
    found, data = read_columns_csv(path, [("t", n) for n in names])
    return validate_record(data[:, 0], data[:, 1], rpm, str(Path(path)), csv_line, value_name=found[1])


def csv_text(columns: Sequence[np.ndarray], header: str) -> str:
    """CSV text with shortest round-trip (repr) numbers: exact on reading back."""
    body = "\n".join(map(",".join, zip(*(map(repr, np.asarray(c, dtype=float).tolist()) for c in columns))))
    return f"{header}\n{body}\n"


__all__ = ["UNIFORM_RTOL", "check_time", "csv_line", "csv_text", "is_number", "read_columns_csv",
           "read_record_csv", "validate_record"]
