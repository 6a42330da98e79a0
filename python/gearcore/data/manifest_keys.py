"""The key check of a manifest table, shared by measurement sets and ramp sets: a key the format
does not know, and a key it requires but the table lacks, are errors naming the key and the place."""
from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence


def check_keys(table: Mapping[str, Any], allowed: Sequence[str], required: Sequence[str],
               where: Callable[[str], str], name: str = "", prefix: str = "",
               expected_required: str | None = None) -> None:
    """Raise ValueError for the first key of ``table`` not in ``allowed``, then for the first of
    ``required`` it lacks.

    ``where(key)`` is the place a message starts with (``key`` is ``""`` for a missing key: the
    table itself); ``name`` what the table is ("point 2"); ``prefix`` the table's path before a
    key ("signal."), which writes the key bare instead of quoted; ``expected_required`` what a
    missing key's message says is expected (default: the required keys)."""
    lead = f"{name}: " if name else ""

    def label(key: str) -> str:
        return f"{prefix}{key}" if prefix else repr(key)

    for key in table:
        if key not in allowed:
            raise ValueError(f"{where(key)}: {lead}unknown key {label(key)}; expected only {', '.join(allowed)}")
    for key in required:
        if key not in table:
            hint = expected_required if expected_required is not None else ", ".join(required)
            raise ValueError(f"{where('')}: {lead}missing key {label(key)}; expected {hint}")
