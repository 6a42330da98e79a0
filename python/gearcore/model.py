"""Gear-pair models: presets, model TOML files (docs/model.md §13) and dotted-key overrides.

Keys, types, units and ranges live in the C++ core (``gearcore._core.config_keys()``); this module
only reads and writes TOML and turns it into (dotted key, value) pairs.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import tomli_w

from . import _core

PRESETS = ("chen2014",)


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            out.extend(_flatten(value, dotted + "."))
        else:
            out.append((dotted, value))
    return out


def _nest(entries: list[tuple[str, Any]]) -> dict[str, Any]:
    root: dict[str, Any] = {}
    for key, value in entries:
        parts = key.split(".")
        node = root
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return root


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``key=value`` as given on the command line; the value is read as a TOML value
    (``1.0``, ``"impact"``, ``[1, 2]``), or as a bare string when it is not one (``impact``)."""
    if "=" not in text:
        raise ValueError(f"override {text!r}: expected KEY=VALUE, e.g. mesh.exponent=1.0")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise ValueError(f"override {text!r}: the key is empty")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


@dataclass(frozen=True)
class Model:
    """An immutable, validated gear-pair model.

    Build one with :func:`load_model`. ``entries`` maps dotted keys (with units in their names,
    e.g. ``mesh.half_backlash_m``) to values.
    """

    name: str
    source: str
    _config: _core.Config = field(repr=False, compare=False)

    @property
    def config(self) -> _core.Config:
        """The C++ model the core simulates."""
        return self._config

    @property
    def entries(self) -> dict[str, Any]:
        """Every key that is set, as {dotted key: value}."""
        return dict(self._config.entries())

    def __reduce__(self):  # picklable for process pools and dask: travels as its TOML text
        return (model_from_toml_text, (self.to_toml(), self.source))

    def __getitem__(self, key: str) -> Any:
        entries = self.entries
        if key not in entries:
            raise KeyError(f"{key!r} is not set in model {self.name!r}")
        return entries[key]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Model) and self.entries == other.entries

    def __hash__(self) -> int:
        return hash(tuple(sorted((k, repr(v)) for k, v in self.entries.items())))

    @property
    def geometry(self) -> dict[str, Any]:
        """Derived geometry: radii (m), contact ratio, equivalent mass (kg), natural frequency."""
        return dict(self._config.geometry())

    def with_overrides(self, overrides: Mapping[str, Any] | None = None, remove: list[str] | None = None) -> "Model":
        """A new model with dotted-key overrides applied (and optional keys removed)."""
        cfg = self._config
        for key in list(overrides or {}) + list(remove or []):
            if not isinstance(key, str):
                raise ValueError(f"override key {key!r}: expected a dotted key string such as 'mesh.exponent'")
        if remove:
            cfg = cfg.without(list(remove))
        if overrides:
            cfg = cfg.with_entries(list(overrides.items()))
        return Model(name=self.name, source=self.source, _config=cfg)

    def to_toml(self, path: str | Path | None = None) -> str:
        """The model as TOML text in the schema of docs/model.md §13; written whole to ``path`` if given."""
        text = tomli_w.dumps(_nest(self._config.entries()))
        if path is not None:
            from .io_atomic import write_text_atomic

            write_text_atomic(Path(path), text)
        return text


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")  # a BOM from a Windows editor is not TOML's business
    except FileNotFoundError:
        raise ValueError(f"{path}: model file not found") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ValueError(f"{path}: cannot read the model file: {e}") from None


def model_from_toml_text(text: str, source: str = "<text>") -> Model:
    """A model from TOML text (the inverse of :meth:`Model.to_toml`)."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{source}: not valid TOML: {e}") from None
    try:
        cfg = _core.Config.from_entries(_flatten(table))
    except ValueError as e:
        raise ValueError(f"{source}: {e}") from None
    return Model(name=str(dict(cfg.entries()).get("name", source)), source=source, _config=cfg)


def load_model(source: str | Path = "chen2014", overrides: Mapping[str, Any] | None = None) -> Model:
    """Load a preset by name (``"chen2014"``) or a model TOML file by path, then apply
    ``overrides``, a dict of dotted keys such as ``{"mesh.exponent": 1.0}``.

    Raises ``ValueError`` naming the file and key for any unknown key, wrong type or value out of range.
    """
    if isinstance(source, Model):
        model = source
    else:
        src = str(source)
        if src in PRESETS:
            text = resources.files("gearcore").joinpath("presets", f"{src}.toml").read_text()
            model = model_from_toml_text(text, src)
        else:
            path = Path(src)
            try:
                exists = path.exists()
            except (OSError, ValueError) as e:
                raise ValueError(f"model {src[:80]!r}: not a usable path: {e}") from None
            if path.suffix != ".toml" and not exists:
                raise ValueError(f"model {src!r}: not a preset ({', '.join(PRESETS)}) and no such file")
            model = model_from_toml_text(_read_text(path), str(path))
    if overrides:
        try:
            model = model.with_overrides(overrides)
        except ValueError as e:
            raise ValueError(f"override: {e}") from None
    return model
