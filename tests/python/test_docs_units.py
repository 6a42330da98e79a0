"""Every numeric parameter of gearcore's public API states its unit, or "dimensionless", in its
docstring.

The public API is what the API reference documents: the names of ``gearcore.__all__`` and the
public members of the modules listed in docs/api-modules.md (a module's ``__all__``, or else its
functions and classes whose ``__module__`` is that module), with, for a class, its constructor and
its public methods defined in gearcore.

**Numeric parameter.** A parameter (not ``self``/``cls``, not ``*args``/``**kwargs``) whose
annotation names a number or an array of numbers — one of the words ``float``, ``int``,
``complex``, ``Real``, ``Number``, ``ndarray``, ``NDArray``, ``ArrayLike`` anywhere in it, so
``float | None`` and ``Sequence[float]`` count — or, when it has no such annotation, whose default
is an ``int`` or a ``float`` (never a ``bool``). ``bool`` annotations are not numeric. Two names
are not quantities and are exempt: ``seed`` (a random generator's seed) and ``workers`` (a thread
count).

**Unit statement.** The docstring (for a constructor: the class's docstring and its ``__init__``'s)
names the parameter — as ``` ``name`` ```, `` `name` `` or the bare word; a dataclass field's
``#:`` comment counts as its docstring, as autodoc renders it — and within the same
clause after the name (up to the next ``;``, the end of the sentence, or 160 characters) states a
unit: a word of ``UNITS`` below (SI and the units gear dynamics uses: rad, rpm, N m, Hz, s, m, kg,
mesh periods, pinion orders, counts, …) or "dimensionless". A name that ends in a unit
(``UNIT_SUFFIXES``: ``torque_Nm``, ``half_backlash_m``, ``fs_hz``), as the project names
quantities, states its unit by itself. A parameter that is an integer count
(annotation ``int``) may instead say what it counts with "number of", "count" or "how many", in
the same clause before or after its name.

Modules owned by other parts of the project that do not state every unit yet are listed in
``TO_DOCUMENT`` with their owner; the test fails when one of them becomes complete (so the list
only shrinks) and for every module not in it.
"""
from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

import pytest

import gearcore

REPO = Path(__file__).resolve().parents[2]
API_MODULES_PAGE = REPO / "docs" / "api-modules.md"

NUMERIC_ANNOTATION = re.compile(r"\b(float|int|complex|Real|Number|ndarray|NDArray|ArrayLike)\b")
NOT_QUANTITIES = {"seed", "workers"}
UNITS = (
    "dimensionless", "rad", "mrad", "µrad", "deg", "degrees", "rad/s", "rpm", "rev/min", "rev", "revolution",
    "revolutions", "s", "ms", "µs", "us", "Hz", "kHz", "1/s", "m", "mm", "µm", "um", "m/s", "N", "kN", "N m",
    "N·m", "N*m", "Nm", "N/m", "kg", "kg m2", "kg m²", "kgm2", "%", "dB", "mesh period", "mesh periods",
    "pinion order", "pinion orders", "shaft order", "shaft orders", "gear order", "gear orders", "order",
    "orders", "mesh order", "mesh orders", "counts", "counts/rev", "samples", "sample", "cycles", "bins",
    "points", "mesh harmonics", "harmonic", "teeth", "segments", "inch", "inches",
)
_UNIT_RE = re.compile(r"(?<![\w/])(" + "|".join(re.escape(u) for u in sorted(UNITS, key=len, reverse=True))
                      + r")(?![\w/])")
_COUNT_RE = re.compile(r"\b(number of|count|how many)\b", re.I)
# the project's naming rule: a unit in the name (torque_Nm, half_backlash_m, fs_hz) states it
UNIT_SUFFIXES = ("_m", "_mm", "_um", "_rad", "_deg", "_hz", "_Hz", "_s", "_ms", "_rpm", "_Nm", "_N", "_kg",
                 "_kgm2", "_m_per_s", "_N_per_m", "_per_rev", "_pct", "_dimensionless")

# module -> owner: modules whose numeric parameters do not all state a unit yet; each is owned by
# another part of the project, to be documented there (the test fails once one is complete)
TO_DOCUMENT: dict[str, str] = {}


def _api_modules() -> list[str]:
    if not API_MODULES_PAGE.is_file():
        pytest.skip(f"{API_MODULES_PAGE} is not in this checkout (an installed-package test run)")
    text = API_MODULES_PAGE.read_text(encoding="utf-8")
    listed = re.findall(r"^\s{3}(gearcore[\w.]*)\s*$", text, flags=re.M)
    pages = re.findall(r"^api-module-(\w+)\s*$", text, flags=re.M)
    return [*listed, *(f"gearcore.{p}" for p in pages)]


def _members(module_name: str) -> list[tuple[str, object]]:
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, v in vars(module).items() if not n.startswith("_")
                 and (inspect.isfunction(v) or inspect.isclass(v)) and getattr(v, "__module__", None) == module_name]
    return [(f"{module_name}.{n}", getattr(module, n)) for n in names]


def _callables(qualname: str, obj: object):
    """(qualified name, callable, docstring to search) for a function, or a class's constructor and methods."""
    if inspect.isclass(obj):
        if not (obj.__module__ or "").startswith("gearcore"):
            return
        init_doc = inspect.getdoc(obj.__init__) if "__init__" in vars(obj) else ""
        yield qualname, obj, "\n".join(filter(None, [inspect.getdoc(obj), init_doc, _attribute_docs(obj)]))
        for name, member in vars(obj).items():
            if name.startswith("_"):
                continue
            if isinstance(member, (staticmethod, classmethod)):
                member = member.__func__
            if inspect.isfunction(member):
                yield f"{qualname}.{name}", member, inspect.getdoc(member) or ""
    elif inspect.isfunction(obj) or inspect.isbuiltin(obj):
        yield qualname, obj, inspect.getdoc(obj) or ""


def _numeric_parameters(func) -> list[str]:
    try:
        signature = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    numeric = []
    for p in signature.parameters.values():
        if p.name in ("self", "cls") or p.name in NOT_QUANTITIES or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if p.annotation is p.empty:
            annotation = ""
        else:
            annotation = p.annotation if isinstance(p.annotation, str) else inspect.formatannotation(p.annotation)
        if re.fullmatch(r"\s*bool\s*(\|\s*None\s*)?", annotation):
            continue
        if NUMERIC_ANNOTATION.search(annotation):
            numeric.append((p.name, bool(re.fullmatch(r"\s*int\s*(\|\s*None\s*)?", annotation))))
        elif not annotation.strip() and isinstance(p.default, (int, float)) and not isinstance(p.default, bool):
            numeric.append((p.name, isinstance(p.default, int)))
    return numeric


def _attribute_docs(cls: type) -> str:
    """The ``#:`` comments of a class's fields (what autodoc renders as their docs), as
    "name: comment" lines."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return ""
    out, pending = [], []
    for line in source.splitlines():
        stripped = line.strip()
        if stripped.startswith("#:"):
            pending.append(stripped[2:].strip())
            continue
        field = re.match(r"(\w+)\s*:[^=#]*(?:=[^#]*)?(?:#:\s*(.*))?$", stripped)
        if field and (pending or field.group(2)):
            out.append(f"``{field.group(1)}``: {' '.join(pending + [field.group(2) or ''])}")
        pending = []
    return "\n".join(out)


def _states_unit(doc: str, name: str, is_count: bool) -> bool:
    if name.endswith(UNIT_SUFFIXES):
        return True
    for m in re.finditer(r"(``|`)?\b" + re.escape(name) + r"\b(``|`)?", doc):
        clause = re.split(r";|\.\s|\.$", doc[m.end():m.end() + 160], maxsplit=1)[0]
        before = re.split(r";|\.\s", doc[max(0, m.start() - 60):m.start()])[-1]
        if _UNIT_RE.search(clause) or (is_count and _COUNT_RE.search(before + clause)):
            return True
    return False


def _missing_units(module_names: list[str]) -> dict[str, list[str]]:
    """module -> ["qualified.function: parameter", ...] without a unit statement."""
    missing: dict[str, list[str]] = {}
    seen: set[int] = set()
    for module_name in module_names:
        for qualname, obj in _members(module_name):
            for name, func, doc in _callables(qualname, obj):
                if id(func) in seen:
                    continue
                seen.add(id(func))
                for parameter, is_count in _numeric_parameters(func):
                    if not _states_unit(doc, parameter, is_count):
                        missing.setdefault(module_name, []).append(f"{name}: {parameter}")
    return missing


def test_the_definitions_can_fail():
    """The rule finds a missing unit, and accepts the forms it names."""
    def f(rpm: float, torque: float, teeth: int, flag: bool = False, scale=1.0, seed: int = 0):
        """Simulate at ``rpm`` (rev/min); the number of ``teeth``."""

    assert _numeric_parameters(f) == [("rpm", False), ("torque", False), ("teeth", True), ("scale", False)]
    doc = inspect.getdoc(f)
    assert _states_unit(doc, "rpm", False)
    assert not _states_unit(doc, "torque", False)
    assert not _states_unit(doc, "teeth", False) and _states_unit("the number of ``teeth``", "teeth", True)
    assert _states_unit("``scale`` (dimensionless)", "scale", False)
    assert not _states_unit("``scale`` is the scale. It is in Hz.", "scale", False)  # another sentence


def test_every_public_module_is_in_the_api_reference():
    listed = set(_api_modules())
    public = {f"gearcore.{m}" for m in gearcore._SUBPACKAGES} | {f"gearcore.{m}" for m in gearcore._MODULE_ALIASES.values()}
    public |= {"gearcore.sweep", "gearcore.plotting"}
    assert not public - listed, f"docs/api-modules.md lacks these public modules: {sorted(public - listed)}"


def test_every_public_name_is_in_a_module_of_the_api_reference():
    """gearcore's own names are checked with the module that documents them."""
    members = {id(obj) for m in _api_modules() for _, obj in _members(m)}
    # the CONTACT_* codes are ints; SolverError is the core's (gearcore._core), on the names page
    absent = [n for n in gearcore.__all__ if n != "__version__" and id(getattr(gearcore, n)) not in members
              and not isinstance(getattr(gearcore, n), int) and getattr(gearcore, n).__module__ != "gearcore._core"]
    assert not absent, f"public names of gearcore that no module of docs/api-modules.md holds: {absent}"


def test_every_numeric_parameter_states_its_unit():
    missing = _missing_units(_api_modules())
    unlisted = {m: v for m, v in missing.items() if m not in TO_DOCUMENT}
    assert not unlisted, f"numeric parameters without a unit (or 'dimensionless') in their docstrings: {unlisted}"
    done = [m for m in TO_DOCUMENT if m not in missing]
    assert not done, f"these modules now state every unit: remove them from TO_DOCUMENT: {done}"
