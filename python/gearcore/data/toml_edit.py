"""Setting keys in the text of a TOML file in place, so that its comments and layout survive (a
model file that ``gearcore te --write`` updates keeps every comment the user wrote).

Only ``section.key`` keys of plain tables (``[section]``) are edited: a key's value is replaced
where it stands (a trailing comment is kept; comments inside a replaced multi-line array go with
the old value), a missing key is added at the end of its section,
a missing section at the end of the file. :func:`set_keys` returns the new text; the caller checks
that it parses to what it expects (:func:`gearcore.data.static_te.write_te_model_file` does).
"""
from __future__ import annotations

import re
from typing import Any, Mapping

import tomli_w

_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\-\"']+)\s*\]\s*(#.*)?$")
_ARRAY_HEADER = re.compile(r"^\s*\[\[")


def _value_text(value: Any) -> str:
    """A value as TOML (one line; numbers with repr, the shortest exact round trip)."""
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                for v in value):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    if isinstance(value, float) and value == value and abs(value) != float("inf"):
        return repr(value)
    line = tomli_w.dumps({"k": value}).strip()
    text = line.split("=", 1)[1].strip()
    return " ".join(part.strip() for part in text.splitlines())


def _value_end(lines: list[str], row: int, col: int) -> tuple[int, int]:
    """(row, column) just past the value that starts at lines[row][col] (arrays may span lines;
    strings may hold brackets and #)."""
    depth, quote = 0, ""
    r, c = row, col
    while r < len(lines):
        line = lines[r]
        while c < len(line):
            ch = line[c]
            if quote:
                if ch == "\\" and quote == '"':
                    c += 2
                    continue
                if ch == quote:
                    quote = ""
            elif ch in "\"'":
                quote = ch
            elif ch in "[{":
                depth += 1
            elif ch in "]}":
                depth -= 1
                if depth == 0:
                    return r, c + 1
            elif ch == "#" or (depth == 0 and ch in " \t" and c > col):
                if depth == 0:
                    return r, c
                break  # a comment inside a multi-line array: the rest of the line
            c += 1
        if depth == 0:
            return r, len(line.rstrip())
        r, c = r + 1, 0
    raise ValueError(f"line {row + 1}: the value does not end; expected a closed array")


def _sections(lines: list[str]) -> dict[str, tuple[int, int]]:
    """{section: (header row, end row exclusive)} of the plain tables; "" for the top level."""
    out: dict[str, tuple[int, int]] = {}
    name, start = "", 0
    for i, line in enumerate(lines):
        m = _HEADER.match(line)
        if m or _ARRAY_HEADER.match(line):
            out.setdefault(name, (start, i))
            name, start = (m[1].strip("\"'") if m else f"[[{i}]]"), i
    out.setdefault(name, (start, len(lines)))
    return out


def set_keys(text: str, entries: Mapping[str, Any]) -> str:
    """``text`` with every ``section.key`` of ``entries`` set to its value (see the module docstring).
    Raises ``ValueError`` for a key that is not of that form."""
    lines = text.splitlines()
    for dotted, value in entries.items():
        section, _, key = dotted.rpartition(".")
        if not section or "." in section or not re.fullmatch(r"[A-Za-z0-9_-]+", key):
            raise ValueError(f"key {dotted!r}: only section.key keys can be edited in place")
        sections = _sections(lines)
        new_value = _value_text(value)
        if section not in sections:
            if lines and lines[-1].strip():
                lines.append("")
            lines += [f"[{section}]", f"{key} = {new_value}"]
            continue
        start, end = sections[section]
        pattern = re.compile(rf"^(\s*{re.escape(key)}\s*=\s*)")
        for i in range(start + 1, end):
            m = pattern.match(lines[i])
            if m:
                r, c = _value_end(lines, i, m.end())
                lines[i:r + 1] = [m[1] + new_value + lines[r][c:]]
                break
        else:
            last = end - 1
            while last > start and not lines[last].strip():
                last -= 1
            lines.insert(last + 1, f"{key} = {new_value}")
    return "\n".join(lines) + "\n"


__all__ = ["set_keys"]
