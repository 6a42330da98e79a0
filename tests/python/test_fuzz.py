"""Fuzzed inputs (issue 7): the model TOML loader, the overrides parser, the measurement reader and
the command line. Bad input must give ``ValueError`` (exit code 2 on the command line, one line on
stderr), never another exception, a traceback or a half-read result.

Each fuzz test runs a fixed number of derandomized hypothesis examples (reproducible on CI), collects
every input that misbehaves, grouped by exception type and the gearcore line that raised it, and
fails at the end listing one (the shortest) reproducer per group. The regression tests at the bottom
pin the problems the fuzzing found with explicit inputs. The number of inputs fuzzed per target is
printed at the end of the run.
"""
from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import shutil
import tomllib
import traceback
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import gearcore
from gearcore import cli
from support.summary import section
from gearcore.data.measurement import MeasurementPoint, MeasurementSet, read_measurement, write_measurement
from gearcore.model import Model, model_from_toml_text

PRESET_TEXT = resources.files("gearcore").joinpath("presets", "chen2014.toml").read_text()
KNOWN_KEYS = [k["key"] for k in gearcore._core.config_keys()]
FUZZ_LINES = section("gearcore fuzzing: inputs per target")


# CI runs a fixed seed (reproducible); GEARCORE_FUZZ_EXPLORE=1 draws new inputs each run and keeps
# the failing ones in hypothesis' example database (.hypothesis/), so they are tried first next time.
EXPLORE = os.environ.get("GEARCORE_FUZZ_EXPLORE") == "1"
FUZZ_SEED = int(os.environ.get("GEARCORE_FUZZ_SEED", "20261215"))


def fuzz_settings(n: int):
    """A fuzz test: ``n`` examples; a misbehaving input fails it and hypothesis shrinks it to the
    smallest reproducer, which the failure prints."""
    def decorate(test):
        test = settings(max_examples=n, deadline=None, print_blob=True,
                        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                               HealthCheck.data_too_large])(test)
        return test if EXPLORE else seed(FUZZ_SEED)(test)
    return decorate


class Problems:
    """A misbehaving input fails the fuzz test at once, naming the kind of misbehaviour, the
    exception and the gearcore line that raised it; hypothesis then shrinks the input."""

    def __init__(self, target: str):
        self.target = target

    @staticmethod
    def _where(e: BaseException | None) -> str:
        if e is None:
            return ""
        frames = traceback.extract_tb(e.__traceback__)
        own = [f for f in frames if "gearcore" in f.filename and "tests" not in f.filename]
        f = (own or frames or [None])[-1]
        return f"{Path(f.filename).name}:{f.lineno} ({f.name})" if f else ""

    def add(self, kind: str, example: Any, detail: str, exc: BaseException | None = None) -> None:
        where = self._where(exc)
        raise AssertionError(f"{self.target}: {kind}{': ' + type(exc).__name__ if exc else ''}"
                             f"{' at ' + where if where else ''}\n    {detail[:400]}\n    input: {example!r:.600}")


def mutate_lines(draw, lines: list[str], ops: tuple[str, ...] = ("delete", "duplicate", "swap", "replace")) -> str:
    """One to four line edits: delete, duplicate, swap, replace with random text, or blank a line."""
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(ops))
        i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "replace":
            lines[i] = draw(st.text(max_size=30))
        elif op == "blank":
            lines[i] = ""
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# value strategies
# --------------------------------------------------------------------------------------------

SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, 1e-300, 1e300]
HUGE_INTS = [2**31, 2**63 - 1, 2**63, -2**63 - 1, 10**30, 10**400, -10**400]

scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-10**6, max_value=10**6),
    st.sampled_from(HUGE_INTS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(SPECIAL_FLOATS),
    st.text(max_size=12),
    st.sampled_from(["nan", "inf", "-inf", "NaN", "1e400", "impact", "gap", "shift", "always", "", " "]),
)
# python values that TOML can hold (no None)
toml_values = st.recursive(scalars, lambda c: st.one_of(st.lists(c, max_size=5),
                                                        st.dictionaries(st.text(max_size=6), c, max_size=3)),
                           max_leaves=8)
py_values = st.one_of(st.none(), toml_values, st.lists(st.none(), max_size=2))
# good values for known keys, so that accepted models are reached too
good_values = st.sampled_from([1.0, 1.5, 2.0, 0.07, 0.0, 1, 10, 0.5, [61, 61], [30, 90], [0.1, 0.2],
                               [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], "impact", "continuous", "mesh_only", "shift",
                               "kelvin_voigt", "flores", "x"])


def toml_literal(v: Any) -> str:
    """A TOML value literal for v (inline tables and arrays; may be invalid TOML for odd strings)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_literal(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_literal(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


raw_literals = st.one_of(
    toml_values.map(toml_literal),
    st.sampled_from(["nan", "+inf", "-inf", "'nan'", '"inf"', "1e999", "-1e999", "0x7fffffffffffffff",
                     "0xffffffffffffffffffff", "9" * 400, "1979-05-27", "07:32:00", "1979-05-27T07:32:00Z",
                     "[1, [2, [3]]]", "{a = 1}", "[{a = 1}]", "[]", "true", "\"\"", "'''x'''", "[1, 'a']",
                     "1_000", "0b101", "0o17", "+1.5", ".5", "1.", "[61, 61, 61]", "[61.0, 61.0]"]),
    st.text(max_size=10),
)
key_names = st.one_of(st.sampled_from(KNOWN_KEYS), st.sampled_from(["", ".", "..", "mesh.", ".mesh", "mesh",
                                                                     "gear", "mesh.exponent.x", "effects",
                                                                     "effects.tooth_fault", "gear.teeth[0]",
                                                                     "a" * 300, "bogus.key", "MESH.EXPONENT"]),
                      st.text(max_size=20))


# --------------------------------------------------------------------------------------------
# (a) the model TOML loader
# --------------------------------------------------------------------------------------------

_VALUE_LINES = [i for i, ln in enumerate(PRESET_TEXT.splitlines()) if re.match(r"^\s*[A-Za-z_]+\s*=", ln)]


@st.composite
def corrupted_model_files(draw) -> bytes:
    kind = draw(st.sampled_from(["flip", "truncate", "lines", "value", "table", "structured", "random_doc"]))
    text = PRESET_TEXT
    if kind == "flip":
        b = bytearray(text.encode())
        for _ in range(draw(st.integers(1, 8))):
            b[draw(st.integers(0, len(b) - 1))] = draw(st.integers(0, 255))
        return bytes(b)
    if kind == "truncate":
        return text.encode()[:draw(st.integers(0, len(text)))]
    lines = text.splitlines()
    if kind == "lines":
        return mutate_lines(draw, lines).encode()
    if kind == "value":
        for _ in range(draw(st.integers(1, 3))):
            i = draw(st.sampled_from(_VALUE_LINES))
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {draw(raw_literals)}"
        return "\n".join(lines).encode()
    if kind == "table":
        name = draw(st.one_of(st.sampled_from(["gear", "mesh", "extra", "effects.bogus", "effects.tooth_fault",
                                               "te.x", "[point]"]), st.from_regex(r"[a-z]{1,6}", fullmatch=True)))
        body = "\n".join(f"{draw(st.from_regex(r'[a-z_]{1,8}', fullmatch=True))} = {draw(raw_literals)}"
                         for _ in range(draw(st.integers(0, 3))))
        return (text + f"\n[{name}]\n{body}\n").encode()
    if kind == "structured":
        table = tomllib.loads(text)
        for _ in range(draw(st.integers(1, 3))):
            section = draw(st.sampled_from(["gear", "mesh", "contact", "te", "load", "effects", "extra", None]))
            key = draw(st.one_of(st.sampled_from([k.split(".")[-1] for k in KNOWN_KEYS]), st.text(max_size=8)))
            node = table if section is None else table.setdefault(section, {}) if isinstance(
                table.get(section, {}), dict) else table
            if draw(st.booleans()) and key in node:
                del node[key]
            else:
                node[key] = draw(st.one_of(toml_values, good_values))
        return tomli_w.dumps(table).encode()
    # random TOML document
    doc = draw(st.dictionaries(st.one_of(st.sampled_from(["gear", "mesh", "name", "te", "contact"]),
                                         st.text(max_size=6)),
                               st.one_of(toml_values, st.dictionaries(st.text(max_size=6), toml_values, max_size=4)),
                               max_size=5))
    return tomli_w.dumps(doc).encode()


def test_fuzz_model_loader(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz_model")
    path = folder / "model.toml"
    problems = Problems("gearcore.load_model(path)")
    count, accepted = [0], [0]

    @fuzz_settings(150)
    @given(data=corrupted_model_files())
    def run(data: bytes):
        count[0] += 1
        path.write_bytes(data)
        try:
            m = gearcore.load_model(path)
        except ValueError as e:
            if str(path) not in str(e):
                problems.add("ValueError not naming the file", data, str(e), e)
            return
        except Exception as e:  # noqa: BLE001
            problems.add("unexpected exception", data, f"{type(e).__name__}: {e}", e)
            return
        accepted[0] += 1
        try:
            assert isinstance(m, Model) and m.entries
            again = model_from_toml_text(m.to_toml(), "roundtrip")
            assert again == m
        except Exception as e:  # noqa: BLE001
            problems.add("accepted model does not round-trip through to_toml", data, f"{type(e).__name__}: {e}", e)

    try:
        run()
    finally:
        FUZZ_LINES.append(f"(a) load_model(path) on corrupted model TOML: {count[0]} inputs")
        FUZZ_LINES.append(f"(a) accepted as a valid Model: {accepted[0]} of {count[0]}")


# --------------------------------------------------------------------------------------------
# (b) the overrides parser and load_model(overrides=...)
# --------------------------------------------------------------------------------------------

def _good_for(key: str, value: Any) -> list[Any]:
    """Plausible values for a key of the preset: its value, scaled, and the other allowed words."""
    if isinstance(value, bool):
        return [value, not value]
    if isinstance(value, (int, float)):
        return [value, value * 2, value * 0.5, type(value)(1)] if value else [value, 1, 0.5]
    if isinstance(value, list):
        return [value, [x * 1.1 for x in value], value[:-1], value + value[-1:]]
    allowed = next((k["allowed"] for k in gearcore._core.config_keys() if k["key"] == key), "")
    return [value, *re.findall(r'"([^"]+)"', allowed)]


GOOD_BY_KEY = {k: _good_for(k, v) for k, v in gearcore.load_model("chen2014").entries.items()}
GOOD_BY_KEY.update({"effects.tooth_fault.tooth": [0, 17, 60, 61], "effects.tooth_fault.depth": [0.1, 0.99, 1.0],
                    "effects.runout.order": [1, 64, 65], "effects.runout.amplitude_rad": [1e-6, 0.0],
                    "effects.torque_ripple.order": [2.0, 0.5], "effects.torque_ripple.amplitude": [0.1, 0.0],
                    "effects.torque_ripple.frequency_hz": [50.0],
                    "effects.shaft_compliance.frequency_hz": [400.0], "effects.shaft_compliance.inertia_ratio": [2.0],
                    "effects.shaft_compliance.damping_ratio": [0.05], "mesh.equivalent_mass_kg": [4.1, 1e-3, 1e6]})


@st.composite
def key_value_pairs(draw) -> tuple[str, Any]:
    """Mostly a real key with a plausible value (so accepted models are reached), else anything."""
    if draw(st.integers(0, 2)):
        key = draw(st.sampled_from(sorted(GOOD_BY_KEY)))
        value = draw(st.one_of(st.sampled_from(GOOD_BY_KEY[key]), st.sampled_from(GOOD_BY_KEY[key]), py_values))
        return key, value
    return draw(key_names), draw(st.one_of(py_values, good_values))


override_texts = st.one_of(
    st.text(max_size=40),
    st.builds(lambda k, sep, v: f"{k}{sep}{v}", key_names, st.sampled_from(["=", " = ", "==", "= ", " ="]),
              raw_literals),
    key_value_pairs().filter(lambda kv: kv[1] is not None and not (isinstance(kv[1], list) and None in kv[1]))
    .map(lambda kv: f"{kv[0]}={toml_literal(kv[1])}"),
)


def _check_override_model(problems: Problems, example: Any, overrides: dict, accepted: list[int]) -> None:
    try:
        m = gearcore.load_model("chen2014", overrides)
    except ValueError:
        return
    except Exception as e:  # noqa: BLE001
        problems.add("load_model(overrides=...) raised a non-ValueError", example, f"{type(e).__name__}: {e}", e)
        return
    accepted[0] += 1
    try:
        assert isinstance(m, Model)
        for k, v in overrides.items():
            if isinstance(v, (int, float, str, list)) and not isinstance(v, bool) and k in m.entries:
                assert m[k] == v, f"{k}: set {v!r}, model holds {m[k]!r}"
        assert model_from_toml_text(m.to_toml()) == m
    except Exception as e:  # noqa: BLE001
        problems.add("accepted override gives an inconsistent model", example, f"{type(e).__name__}: {e}", e)


def test_fuzz_overrides(tmp_path_factory):
    problems = Problems("gearcore.parse_override / load_model(overrides=...)")
    count, accepted = [0], [0]

    @fuzz_settings(150)
    @given(text=override_texts)
    def run_text(text: str):
        count[0] += 1
        try:
            key, value = gearcore.parse_override(text)
        except ValueError:
            return
        except Exception as e:  # noqa: BLE001
            problems.add("parse_override raised a non-ValueError", text, f"{type(e).__name__}: {e}", e)
            return
        if not (isinstance(key, str) and key and key == key.strip()):
            problems.add("parse_override returned a bad key", text, repr(key))
        _check_override_model(problems, text, {key: value}, accepted)

    @fuzz_settings(150)
    @given(pairs=st.lists(key_value_pairs(), min_size=1, max_size=4))
    def run_dict(pairs: list):
        overrides = dict(pairs)
        count[0] += 1
        _check_override_model(problems, overrides, overrides, accepted)

    try:
        run_text()
        run_dict()
    finally:
        FUZZ_LINES.append(f"(b) parse_override + load_model(overrides=...): {count[0]} inputs")
        FUZZ_LINES.append(f"(b) overrides accepted into a valid Model: {accepted[0]} of {count[0]}")


# --------------------------------------------------------------------------------------------
# (c) the measurement reader
# --------------------------------------------------------------------------------------------


def _point(rpm: float, torque: float, spr: int = 128, revs: int = 1) -> MeasurementPoint:
    n = spr * revs
    t = np.arange(n) / (spr * rpm / 60.0)
    th = 2 * np.pi * rpm / 60.0 * t
    return MeasurementPoint(file="", rpm=rpm, torque=torque, t=t, dte=3e-5 + 2e-6 * np.sin(th) + 1e-6 * np.sin(61 * th))


@pytest.fixture(scope="module")
def measurement_base(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("fuzz_meas")
    return write_measurement(root / "base", [_point(600.0, 5000.0), _point(900.0, 500.0)], description="fuzz")


_numbers = st.one_of(st.sampled_from(HUGE_INTS + SPECIAL_FLOATS + [600, 600.0, 0, -1, True, "600"]),
                    st.sampled_from([10**309, -10**309, 2**1024]), st.floats(), st.integers())
MANIFEST_VALUES = {
    "rpm": _numbers, "torque": _numbers,
    "file": st.one_of(st.sampled_from(["p000.csv", "p001.csv", "../base/p000.csv", "measurement.toml", ".", "/",
                                       "x" * 300, "p000.csv\x00", "", " "]), st.text(max_size=8)),
    "model": st.one_of(st.sampled_from(["chen2014", "nope", "m" * 300 + ".toml", "p000.csv", "measurement.toml", ".",
                                        "/", "../x.toml", "CHEN2014", "", "p000.csv/x.toml"]), st.text(max_size=8)),
    "format": st.sampled_from(["gearcore-measurement/1", "gearcore-measurement/2", ""]),
}
CELL_VALUES = ["nan", "NaN", "inf", "-inf", "", " ", "abc", "1e400", "-1e400", "1,2", "0x1", "1e-320", "--1",
               "9" * 400, "1_0", "١", "\x00", "\t"]


@st.composite
def corrupted_sets(draw, base: Path) -> tuple[str, bytes]:
    target = draw(st.sampled_from(["measurement.toml", "measurement.toml", "p000.csv", "p001.csv"]))
    raw = (base / target).read_bytes()
    kind = draw(st.sampled_from(["flip", "truncate", "lines", "random_bytes"] +
                                (["structured"] * 8 if target.endswith(".toml") else
                                 ["cell", "cell", "columns", "time", "time", "header"])))
    if kind == "flip":
        b = bytearray(raw)
        for _ in range(draw(st.integers(1, 6))):
            b[draw(st.integers(0, len(b) - 1))] = draw(st.integers(0, 255))
        return target, bytes(b)
    if kind == "truncate":
        return target, raw[:draw(st.integers(0, len(raw)))]
    if kind == "random_bytes":
        return target, draw(st.binary(max_size=200))
    text = raw.decode()
    lines = text.split("\n")
    if kind == "lines":
        return target, mutate_lines(draw, lines, ("delete", "duplicate", "swap", "replace", "blank")).encode()
    if kind == "structured":
        table = tomllib.loads(text)
        for _ in range(draw(st.sampled_from([1, 1, 1, 2, 3]))):
            op = draw(st.sampled_from(["top", "top", "signal", "point", "point", "point", "point", "delete", "unknown",
                                       "points"]))
            if op == "top":
                key = draw(st.sampled_from(["format", "model", "model", "description"]))
                table[key] = draw(st.one_of(toml_values, MANIFEST_VALUES.get(key, toml_values)))
            elif op == "signal":
                sig = table.get("signal")
                if isinstance(sig, dict):
                    sig[draw(st.sampled_from(["quantity", "unit", "reference"]))] = draw(
                        st.one_of(toml_values, st.sampled_from(["m", "rad", "dte", "once-per-rev", "te"])))
                else:
                    table["signal"] = draw(toml_values)
            elif op == "point" and isinstance(table.get("point"), list) and table["point"]:
                q = table["point"][draw(st.integers(0, len(table["point"]) - 1))]
                if isinstance(q, dict):
                    key = draw(st.sampled_from(["file", "rpm", "torque"]))
                    q[key] = draw(st.one_of(toml_values, MANIFEST_VALUES[key]))
            elif op == "delete":
                path = draw(st.sampled_from(["format", "model", "signal", "point", "description"]))
                table.pop(path, None)
            elif op == "unknown":
                table[draw(st.text(min_size=1, max_size=8))] = draw(toml_values)
            elif op == "points" and isinstance(table.get("point"), list):
                pts = table["point"]
                choice = draw(st.sampled_from(["dup", "empty", "drop_key", "extra_key", "not_table"]))
                if choice == "dup" and pts:
                    pts.append(dict(pts[0]) if isinstance(pts[0], dict) else pts[0])
                elif choice == "empty":
                    table["point"] = []
                elif choice == "drop_key" and pts and isinstance(pts[0], dict) and pts[0]:
                    pts[0].pop(draw(st.sampled_from(sorted(pts[0]))), None)
                elif choice == "extra_key" and pts and isinstance(pts[0], dict):
                    pts[0][draw(st.text(min_size=1, max_size=6))] = draw(toml_values)
                elif choice == "not_table" and pts:
                    pts[0] = draw(toml_values)
        return target, tomli_w.dumps(table).encode()
    # CSV-specific edits; lines[0] is the header, the last element is "" (final newline)
    body = [ln.split(",") for ln in lines[1:] if ln]
    if kind == "cell":
        for _ in range(draw(st.integers(1, 3))):
            r = draw(st.integers(0, len(body) - 1))
            body[r][draw(st.integers(0, 1))] = draw(st.one_of(st.sampled_from(CELL_VALUES), st.text(max_size=6),
                                                              st.floats().map(repr)))
    elif kind == "columns":
        op = draw(st.sampled_from(["drop_all", "drop_one", "add_all", "add_one"]))
        rows = range(len(body)) if op.endswith("all") else [draw(st.integers(0, len(body) - 1))]
        for r in rows:
            body[r] = body[r][:1] if op.startswith("drop") else body[r] + ["1.0"]
        if op == "drop_all" and draw(st.booleans()):
            lines[0] = "t"
    elif kind == "time":
        op = draw(st.sampled_from(["swap", "repeat", "jitter", "reverse", "shift"]))
        r = draw(st.integers(0, len(body) - 2))
        if op == "swap":
            body[r][0], body[r + 1][0] = body[r + 1][0], body[r][0]
        elif op == "repeat":
            body[r + 1][0] = body[r][0]
        elif op == "jitter":
            body[r][0] = repr(float(body[r][0]) + draw(st.sampled_from([1e-9, 1e-6, 1e-4, -1e-4, 1.0])))
        elif op == "reverse":
            col = [b[0] for b in body][::-1]
            for b, t in zip(body, col):
                b[0] = t
        else:
            for b in body:
                b[0] = repr(float(b[0]) + draw(st.sampled_from([-1.0, 1e9, 1e300])))
    elif kind == "header":
        lines[0] = draw(st.one_of(st.sampled_from(["t,te", "dte,t", "t", "t,dte,x", "T,DTE", "", "t;dte",
                                                   " t , dte ", "\ufefft,dte"]), st.text(max_size=10)))
    out = "\n".join([lines[0]] + [",".join(b) for b in body]) + "\n"
    return target, out.encode("utf-8", "surrogatepass")


def _valid_set(s: MeasurementSet) -> str | None:
    """Why an accepted set breaks docs/data-format.md §§1–5, or None."""
    if not isinstance(s, MeasurementSet) or not s.points:
        return "not a MeasurementSet with points"
    for p in s.points:
        t, v = np.asarray(p.t), np.asarray(p.dte)
        if t.ndim != 1 or t.size < 2 or t.size != v.size:
            return f"{p.file}: shapes {t.shape} {v.shape}"
        if not (np.isfinite(t).all() and np.isfinite(v).all()):
            return f"{p.file}: non-finite samples"
        if not (np.diff(t) > 0).all():
            return f"{p.file}: time not increasing"
        if not (math.isfinite(p.rpm) and p.rpm > 0 and math.isfinite(p.torque) and p.torque >= 0):
            return f"{p.file}: rpm {p.rpm}, torque {p.torque}"
        if p.revolutions < 1 - 1e-9:
            return f"{p.file}: {p.revolutions} revolutions"
    return None


def test_fuzz_measurement_reader(measurement_base):
    work = measurement_base.parent / "work"
    problems = Problems("gearcore.data.measurement.read_measurement")
    count, accepted = [0], [0]

    @fuzz_settings(150)
    @given(edit=corrupted_sets(measurement_base))
    def run(edit):
        count[0] += 1
        name, data = edit
        shutil.rmtree(work, ignore_errors=True)
        shutil.copytree(measurement_base, work)
        (work / name).write_bytes(data)
        try:
            s = read_measurement(work)
        except ValueError as e:
            msg = str(e)
            files = [str(work)]
            try:  # a file named in the manifest may lie outside the folder
                files += [str(work / q["file"]) for q in tomllib.loads((work / "measurement.toml").read_text())["point"]
                          if isinstance(q["file"], str)]
            except Exception:  # noqa: BLE001
                pass
            if not any(f in msg for f in files):
                problems.add("ValueError not naming the file", edit, msg, e)
            return
        except Exception as e:  # noqa: BLE001
            problems.add("unexpected exception", edit, f"{type(e).__name__}: {e}", e)
            return
        accepted[0] += 1
        why = _valid_set(s)
        if why:
            problems.add("accepted an invalid set", edit, why)

    try:
        run()
    finally:
        FUZZ_LINES.append(f"(c) read_measurement on corrupted sets: {count[0]} inputs")
        FUZZ_LINES.append(f"(c) corrupted sets still accepted (edits that kept them valid): {accepted[0]} of {count[0]}")
        shutil.rmtree(work, ignore_errors=True)


# --------------------------------------------------------------------------------------------
# (d) the command line
# --------------------------------------------------------------------------------------------

SUBCOMMANDS = ("simulate", "sweep", "reproduce", "te", "synth", "diagnose")
LONG = "x" * 300
# garbage values; a value starting with "-" is only one of these (an arbitrary one could abbreviate a
# real flag, e.g. "--he" for --help or "--rp" for --rpm)
garbage = st.one_of(
    st.text(alphabet=st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=12)
    .filter(lambda s: not s.startswith("-")),
    st.sampled_from(["", " ", "-", "--", "nan", "inf", "-inf", "1e400", "-1", "0", "0x10", "1,2", "a=b", "=", "[1,",
                     "'", '"', "\\", LONG, "é", "--bogus", "-q", "1:2:3", ":::", "adir", "afile"]),
)
BAD_MODELS = ["nope.toml", "afile", "adir", "bad.toml", LONG, LONG + ".toml", "afile/x.toml", "adir/", "CHEN2014",
              "nope"]
BAD_PATHS = ["adir", "afile/x.json", LONG, "afile/sub/x", ""]
# overrides that keep a 3000 rpm simulation well under a second (checked), and bad ones
CHEAP_SETS = ["mesh.exponent=1.0", "load.fluctuation=0.1", "name=x", "mesh.damping_ratio=0.1", "te.combine=shift",
              "contact.damping_velocity=impact"]
BAD_SETS = ["mesh.exponent=abc", "mesh.exponent=nan", "bogus.key=1", "=1", "noequals", "gear.teeth=[61]",
            "gear.teeth=[61, 61.5]", "mesh.half_backlash_m=-1", "contact.law=nope", "mesh.exponent=[1.0]",
            "mesh.exponent=", "mesh.stiffness_harmonics=1e3", "te.combine=1"]
# speeds that stop every command before anything integrates
BAD_SPEEDS = ["-5", "0", "nan", "inf", "-inf", "1e400", "abc", "", "-0", "0:0:1", "1:2", "5:-5:3", "0:3000:3",
              "3000,3000", "a:b:c", "1:2:0", "1e-300", "nan:1:2"]
# synth checks nothing before its thread pool starts: one bad speed only (a list such as 0:3000:3 would
# still integrate its good points at rtol 1e-10 before the error comes out)
BAD_SYNTH_SPEEDS = ["-5", "0", "nan", "inf", "-inf", "1e400", "abc", "", "-0", "0:0:1", "1:2", "a:b:c", "1:2:0",
                    "1e-300", "0,0"]
BAD_SIM_SPEEDS = ["-5", "0", "nan", "inf", "-inf", "1e400", "abc", "", "-0", "3000,", "1e-400"]


def _cfg(required, optional, bad, positional=None, safe_random_sets=True):
    return {"required": required, "optional": optional, "bad": bad, "positional": positional,
            "safe_random_sets": safe_random_sets}


CLI = {
    "simulate": _cfg(
        required={"--rpm": ["3000"], "--torque": ["5000", "500", "0"]},
        optional={"--revolutions": ["1"], "--samples-per-mesh": ["8", "32"], "--rtol": ["1e-6", "1e-8"],
                  "--atol": ["1e-10"], "--model": ["chen2014", "good.toml"], "--set": CHEAP_SETS,
                  "--json": ["out.json", "new/sub/out.json"]},
        bad={"--rpm": BAD_SIM_SPEEDS, "--torque": ["-1", "nan", "inf", "1e400", "x", ""],
             "--revolutions": ["0", "-1", "x", "1.5", "99999999999999999999", "3000000000", "10001"],
             "--samples-per-mesh": ["0", "100001", "x", "99999999999999999999"],
             "--rtol": ["0", "1", "nan", "-1", "x"], "--atol": ["0", "inf", "nan", "x"], "--model": BAD_MODELS,
             "--set": BAD_SETS, "--json": BAD_PATHS},
        safe_random_sets=False),
    "sweep": _cfg(  # the speeds are always bad: nothing integrates (a valid sweep draws figures: seconds)
        required={"--rpm": BAD_SPEEDS, "--torque": ["5000", "500,5000", "0:5000:2"], "--out": ["o"]},
        optional={"--model": ["chen2014", "good.toml"], "--set": CHEAP_SETS, "--grid": ["mesh.exponent=[1.0,1.5]"],
                  "--mode": ["independent", "up", "down"], "--workers": ["1", "2"], "--revolutions": ["1"],
                  "--rtol": ["1e-6"], "--fpt": ["17.9"]},
        bad={"--torque": ["-1", "nan", "", "1:2", "x"], "--out": ["afile", "adir", LONG], "--model": BAD_MODELS,
             "--set": BAD_SETS, "--grid": ["mesh.exponent=[]", "bogus=[1]", "mesh.exponent=[1.0,1.0]", "x"],
             "--mode": ["sideways", ""], "--workers": ["0", "x"], "--revolutions": ["0", "x"],
             "--rtol": ["0", "nan"], "--fpt": ["0", "-1", "nan", "x"]},
        positional=(["chen2014", "good.toml"], BAD_MODELS)),
    "synth": _cfg(  # the speeds are always bad: nothing integrates
        required={"--rpm": BAD_SYNTH_SPEEDS, "--torque": ["5000", "500,5000"], "--out": ["s"]},
        optional={"--model": ["chen2014", "good.toml"], "--set": CHEAP_SETS,
                  "--effect": ["tooth_fault:tooth=17,depth=0.1", "runout:order=1,amplitude=1e-6"],
                  "--noise": ["2e-7"], "--fs": ["25600"], "--line-count": ["1024"], "--speed-error": ["0"],
                  "--seed": ["1"], "--revolutions": ["2"], "--truth": ["truth.json"], "--overwrite": None,
                  "--description": ["d"]},
        bad={"--torque": ["-1", "nan", ""], "--out": ["afile", "adir", LONG], "--model": BAD_MODELS,
             "--set": BAD_SETS, "--effect": ["bogus", "tooth_fault:tooth=x", "damping:xi=nan", ":", "runout:"],
             "--noise": ["-1", "nan", "x"], "--fs": ["0", "-1", "nan", "inf", "1e300", "x"],
             "--line-count": ["0", "x"], "--speed-error": ["0.5", "nan"], "--seed": ["x", "1.5"],
             "--revolutions": ["0", "x"], "--truth": BAD_PATHS}),
    "te": _cfg(  # cheap even when valid (an 8-revolution slow-roll record)
        required={"--rpm": ["6"]},
        optional={"--teeth": ["61"], "--model": ["chen2014", "good.toml"], "--set": CHEAP_SETS,
                  "--method": ["eq25", "lstsq"], "--window": ["rect", "hann"], "--bandwidth-bins": ["5", "2"],
                  "--zero-phases": None, "--write": ["out.toml", "new/out.toml"]},
        bad={"--rpm": ["0", "-1", "nan", "x", "1e400", "1e-300", "60"], "--teeth": ["0", "-1", "x", "2000", "5"],
             "--model": BAD_MODELS, "--set": BAD_SETS, "--method": ["bogus"], "--window": ["bogus"],
             "--bandwidth-bins": ["0", "-1", "x", "100"], "--write": BAD_PATHS},
        positional=(["te.csv"], ["nope.csv", "adir", "afile", "bad.csv", LONG, "afile/x.csv"])),
    "diagnose": _cfg(  # never a readable set: since one operating point suffices, any set would integrate
        required={},
        optional={"--model": ["chen2014", "good.toml"], "--effects": ["tooth_fault", "runout,damping"],
                  "--workers": ["1"], "--json": ["d.json"], "--report": ["rep"]},
        bad={"--model": BAD_MODELS, "--effects": ["bogus,runout", "", ","], "--workers": ["0", "x"],
             "--json": BAD_PATHS, "--report": BAD_PATHS},
        positional=(["badset"], ["nope", "afile", "adir", "badset", LONG, "two_points/measurement.toml"])),
}
# flags whose value may be any garbage (numeric flags get only listed values: garbage such as "9999"
# revolutions could start a long simulation)
GARBAGE_OK = {"--model", "--json", "--out", "--write", "--truth", "--report", "--effects", "--effect", "--description"}
MUTATIONS = ["bad_value", "bad_value", "bad_value", "bad_path", "bad_path", "drop", "garbage", "unknown_flag",
             "random_set", "repeat_bad", "bad_positional", "missing_value"]
PATH_FLAGS = ("--json", "--write", "--out", "--truth", "--report", "--model")


@st.composite
def cli_argvs(draw) -> list[str]:
    sub = draw(st.sampled_from(SUBCOMMANDS + ("garbage",)))
    if sub == "garbage":  # the first word is never a subcommand (nor an abbreviation of --help)
        first = draw(garbage.filter(lambda s: s not in SUBCOMMANDS))
        return [first] + draw(st.lists(garbage, max_size=4))
    if sub == "reproduce":  # always one bad element: the whole study must never start
        pairs = [[f, draw(st.sampled_from(v))] for f, v in (("--out", ["res", "afile", LONG]), ("--points", ["1", "2"]),
                                                             ("--workers", ["1", "2"])) if draw(st.booleans())]
        bad = draw(st.sampled_from([["--points", "0"], ["--points", "x"], ["--points", "-3"], ["--workers", "0"],
                                    ["--workers", "1.5"], ["--bogus"], ["extra-positional"], ["--points", ""]]))
        pairs.insert(draw(st.integers(0, len(pairs))), bad)
        return ["reproduce"] + [a for p in pairs for a in p]
    cfg = CLI[sub]
    flags: list[list[str]] = [[f, draw(st.sampled_from(v))] for f, v in cfg["required"].items()]
    for f, v in cfg["optional"].items():
        if draw(st.integers(0, 2)) == 0:
            flags.append([f] if v is None else [f, draw(st.sampled_from(v))])
    positional = [draw(st.sampled_from(cfg["positional"][0]))] if cfg["positional"] else []
    if sub == "sweep" and draw(st.booleans()):
        positional = []  # the model file is optional for sweep
    missing = None
    for _ in range(draw(st.sampled_from([0, 0, 1, 1, 1, 2, 3]))):
        m = draw(st.sampled_from(MUTATIONS))
        bad_flags = sorted(cfg["bad"])
        if m == "bad_path":  # a file or folder the OS refuses (a folder, a path through a file, a too-long name)
            m, bad_flags = "bad_value", [f for f in bad_flags if f in PATH_FLAGS]
        if m in ("bad_value", "repeat_bad") and bad_flags:
            f = draw(st.sampled_from(bad_flags))
            v = draw(st.one_of(st.sampled_from(cfg["bad"][f]), garbage) if f in GARBAGE_OK else
                     st.sampled_from(cfg["bad"][f]))
            if m == "bad_value":
                flags = [p for p in flags if p[0] != f]
            flags.append([f, v])
        elif m == "drop" and flags:
            del flags[draw(st.integers(0, len(flags) - 1))]
        elif m == "garbage":
            flags.append([draw(garbage.filter(lambda s: not s.startswith("-")))])
        elif m == "unknown_flag":
            flags.append(draw(st.sampled_from([["--bogus"], ["--bogus", "1"], ["-q"], ["--rpm-x", "1"]])))
        elif m == "random_set":
            flags.append(["--set", draw(override_texts)])
            if not cfg["safe_random_sets"]:  # any override may be expensive: make the speed bad too
                flags = [p for p in flags if p[0] != "--rpm"] + [["--rpm", draw(st.sampled_from(BAD_SIM_SPEEDS))]]
        elif m == "bad_positional" and cfg["positional"]:
            positional = [draw(st.one_of(st.sampled_from(cfg["positional"][1]), garbage))]
        elif m == "missing_value":
            missing = draw(st.sampled_from(sorted(cfg["bad"]) or ["--bogus"]))
    flags = draw(st.permutations(flags))
    argv = [sub] + positional
    for p in flags:
        if len(p) == 2 and draw(st.integers(0, 5)) == 0:
            argv.append(f"{p[0]}={p[1]}")
        else:
            argv += p
    if missing:  # last, so that it cannot take the next word as its value
        argv.append(missing)
    return argv


@pytest.fixture(scope="module")
def cli_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzz_cli")
    (d / "adir").mkdir()
    (d / "afile").write_text("just text\n")
    (d / "bad.toml").write_text(PRESET_TEXT.replace("exponent = 1.5", "exponent = 'x'"))
    gearcore.load_model("chen2014").to_toml(d / "good.toml")
    revs, spr, rpm = 8, 512, 6.0
    t = np.arange(revs * spr) * (60.0 / rpm) / spr
    th = 2 * np.pi * rpm / 60.0 * t
    te = -8.4644e-4 * np.cos(th) + 2.5e-5 * np.cos(2 * th) + 7.9e-6 * np.cos(61 * th)
    (d / "te.csv").write_text("t,te\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(t.tolist(), te.tolist())) + "\n")
    (d / "bad.csv").write_text("t,te\n0,1\n0,2\n")
    write_measurement(d / "two_points", [_point(600.0, 5000.0), _point(900.0, 500.0)])
    write_measurement(d / "badset", [_point(600.0, 5000.0)])
    (d / "badset" / "p000.csv").write_text("t,dte\n0,nan\n")
    return d


def run_cli(argv: list[str]) -> tuple[Any, str, str, BaseException | None]:
    out, err = io.StringIO(), io.StringIO()
    exc = None
    rc: Any = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(list(argv))
        except BaseException as e:  # noqa: BLE001 - SystemExit and KeyboardInterrupt are findings too
            exc = e
    return rc, out.getvalue(), err.getvalue(), exc


def cli_problem(rc, err: str, exc: BaseException | None) -> str | None:
    if exc is not None:
        return f"main raised {type(exc).__name__}: {exc}"
    if rc not in (0, 1, 2):
        return f"exit code {rc!r}"
    if "Traceback" in err:
        return f"traceback on stderr: {err[-300:]}"
    if rc != 0:
        msg = err.strip()
        if not msg:
            return f"exit code {rc} without a message on stderr"
        if "\n" in msg:
            return f"error message of {msg.count(chr(10)) + 1} lines: {msg[:300]!r}"
        if not msg.startswith("gearcore"):
            return f"error message not from gearcore: {msg[:200]!r}"
    return None


def _last_values(argv: list[str]) -> dict[str, str | None]:
    """The value argparse keeps for each flag of ``argv`` (the last one given)."""
    vals: dict[str, str | None] = {}
    i = 1
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and "=" in a:
            f, v = a.split("=", 1)
            vals[f] = v
        elif a.startswith("--"):
            nxt = argv[i + 1] if i + 1 < len(argv) else None
            takes = nxt is not None and not nxt.startswith("--")
            vals[a] = nxt if takes else None
            i += takes
        i += 1
    return vals


def accepted_problem(argv: list[str], out: str) -> str | None:
    """What an exit 0 must mean: no value known to be bad was kept, the summary was printed, and
    every output file asked for exists and is whole."""
    sub = argv[0] if argv else ""
    if sub not in CLI:
        return None if sub in ("reproduce",) else f"exit 0 for {sub!r}, which is no command"
    vals = _last_values(argv)
    good = {f: set(v or []) for f, v in {**CLI[sub]["required"], **CLI[sub]["optional"]}.items()}
    for f, v in vals.items():
        if f in CLI[sub]["bad"] and v in CLI[sub]["bad"][f] and v not in good.get(f, set()) and f != "--set":
            return f"exit 0 although {f} {v!r} is invalid"
    if "--bogus" in vals:
        return "exit 0 with an unknown flag"
    if sub == "simulate":
        m = re.search(r"DF = (\S+)", out)
        if not m or not math.isfinite(float(m.group(1))) and vals.get("--torque") != "0":
            return f"exit 0 without a finite DF in the summary: {out[:200]!r}"
        if vals.get("--json"):
            try:
                doc = json.loads(Path(vals["--json"]).read_text())
            except (OSError, ValueError) as e:
                return f"exit 0 but --json {vals['--json']!r} is not a whole JSON file: {e}"
            if doc.get("rpm") != float(vals["--rpm"]):
                return f"--json summary rpm {doc.get('rpm')!r} differs from --rpm {vals['--rpm']!r}"
    if sub == "te":
        if "h1" not in out:
            return f"exit 0 without the harmonics table: {out[:200]!r}"
        if vals.get("--write"):
            try:
                gearcore.load_model(vals["--write"])
            except (OSError, ValueError) as e:
                return f"exit 0 but --write {vals['--write']!r} is not a loadable model: {e}"
    return None


def test_fuzz_cli(cli_dir, monkeypatch):
    monkeypatch.chdir(cli_dir)
    problems = Problems("gearcore.cli.main(argv)")
    count = [0]
    codes: dict[Any, int] = {}

    @fuzz_settings(150)
    @given(argv=cli_argvs())
    def run(argv):
        count[0] += 1
        rc, out, err, exc = run_cli(argv)
        outcome = f"exit {rc}" if exc is None else f"raised {type(exc).__name__}"
        codes[outcome] = codes.get(outcome, 0) + 1
        why = cli_problem(rc, err, exc) or (accepted_problem(argv, out) if rc == 0 else None)
        if why:
            problems.add("bad CLI outcome", argv, why, exc)

    try:
        run()
    finally:
        FUZZ_LINES.append(f"(d) gearcore.cli.main(argv): {count[0]} inputs")
        FUZZ_LINES.append("(d) outcomes: " + ", ".join(f"{k}: {v}" for k, v in sorted(codes.items())))


# --------------------------------------------------------------------------------------------
# regressions: explicit reproducers of what the fuzzing found (each fails until fixed)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("key", [5, None, ("mesh", "exponent")], ids=["int", "None", "tuple"])
def test_override_keys_that_are_not_strings_give_value_error(preset, key):
    """gearcore.model.Model.with_overrides / load_model: a non-string key reaches the C++ binding."""
    with pytest.raises(ValueError):
        gearcore.load_model("chen2014", {key: 1.0})
    with pytest.raises(ValueError):
        preset.with_overrides({key: 1.0})


@pytest.mark.parametrize("name", ["long.toml", "long", "through_file.toml"])
def test_model_paths_the_os_refuses_give_value_error(tmp_path, name):
    """gearcore.model.load_model / _read_text: OS errors other than not-found/directory/permission."""
    (tmp_path / "afile").write_text("x")
    src = {"long.toml": str(tmp_path / ("m" * 300 + ".toml")), "long": str(tmp_path / ("m" * 300)),
           "through_file.toml": str(tmp_path / "afile" / "m.toml")}[name]
    with pytest.raises(ValueError) as ei:
        gearcore.load_model(src)
    assert src[:40] in str(ei.value)


def test_models_accepted_by_the_loader_have_finite_geometry():
    """Every key is within its documented range, yet the derived natural frequency overflows: the
    loader validates derived quantities (the contact ratio) and should refuse this one too."""
    for ov in ({"mesh.equivalent_mass_kg": 1e-300}, {"mesh.stiffness_N_per_m": 1e300, "mesh.equivalent_mass_kg": 1e-10}):
        try:
            m = gearcore.load_model("chen2014", ov)
        except ValueError:
            continue
        g = m.geometry
        assert math.isfinite(g["natural_frequency_hz"]) and g["natural_frequency_hz"] > 0, \
            f"load_model accepted {ov} with natural frequency {g['natural_frequency_hz']} Hz"


@pytest.mark.parametrize("kw", [{"revolutions": 1.5}, {"revolutions": 2**40}, {"samples_per_mesh": "8"},
                                {"rtol": "1e-6"}, {"atol": None}], ids=lambda kw: f"{kw}")
def test_simulate_option_types_give_value_error(preset, kw):
    """gearcore.simulate.make_options: the named options are set without turning TypeError into ValueError."""
    with pytest.raises(ValueError):
        gearcore.simulate(preset, 3000.0, 5000.0, **kw)


CLI_REGRESSIONS = {
    "simulate --json onto a folder": ["simulate", "--rpm", "3000", "--torque", "5000", "--json", "adir"],
    "simulate --json under a file": ["simulate", "--rpm", "3000", "--torque", "5000", "--json", "afile/x.json"],
    "simulate --model with a too-long name": ["simulate", "--rpm", "-1", "--torque", "5000", "--model", LONG],
    "simulate --model through a file": ["simulate", "--rpm", "-1", "--torque", "5000", "--model", "afile/x.toml"],
    "simulate --revolutions beyond int": ["simulate", "--rpm", "3000", "--torque", "5000", "--revolutions",
                                          "3000000000"],
    "te --write onto a folder": ["te", "te.csv", "--rpm", "6", "--write", "adir"],
    "sweep --out onto a file": ["sweep", "--rpm", "3000", "--torque", "5000", "--workers", "1", "--out", "afile"],
    "synth --rpm 0": ["synth", "--rpm", "0", "--torque", "5000", "--out", "s"],
    "synth --rpm 1e-300": ["synth", "--rpm", "1e-300", "--torque", "5000", "--out", "s"],
    "--help": ["--help"],
    "simulate --help": ["simulate", "--help"],
}


@pytest.mark.parametrize("argv", list(CLI_REGRESSIONS.values()), ids=list(CLI_REGRESSIONS))
def test_cli_regressions(cli_dir, monkeypatch, argv):
    monkeypatch.chdir(cli_dir)
    rc, _, err, exc = run_cli(argv)
    why = cli_problem(rc, err, exc)
    assert why is None, f"gearcore {' '.join(a if len(a) < 40 else a[:10] + '...' for a in argv)}: {why}"


MANIFEST_REGRESSIONS = {
    "rpm as a 400-digit integer": ("rpm = 600.0", "rpm = " + "9" * 400),
    "torque as a 400-digit integer": ("torque = 5000.0", "torque = " + "9" * 400),
    "file name with a NUL": ('file = "p000.csv"', 'file = "p\\u0000.csv"'),
    "model name too long for the OS": ('model = "chen2014"', 'model = "' + "m" * 300 + '.toml"'),
}


@pytest.mark.parametrize("edit", list(MANIFEST_REGRESSIONS.values()), ids=list(MANIFEST_REGRESSIONS))
def test_measurement_manifest_regressions(measurement_base, tmp_path, edit):
    """gearcore.data.measurement.read_measurement: ValueError naming the manifest (docs/data-format.md §5, bad input)."""
    work = tmp_path / "set"
    shutil.copytree(measurement_base, work)
    text = (work / "measurement.toml").read_text()
    old, new = edit
    assert old in text
    (work / "measurement.toml").write_text(text.replace(old, new, 1))
    try:
        read_measurement(work)
    except ValueError as e:
        assert str(work) in str(e), f"the error does not name the set's file: {e}"
    except Exception as e:  # noqa: BLE001
        pytest.fail(f"read_measurement raised {type(e).__name__}: {e}")
    else:
        pytest.fail("read_measurement accepted the corrupted manifest")


@pytest.mark.parametrize("argv, module, compute", [
    (["simulate", "--rpm", "3000", "--torque", "5000", "--json", "adir"], "simulate", "simulate"),
    (["te", "te.csv", "--rpm", "6", "--write", "adir"], "te", "harmonics_from_record"),
    (["sweep", "--rpm", "3000", "--torque", "5000", "--out", "afile"], "study", "sweep"),
    (["synth", "--rpm", "600", "--torque", "5000", "--out", "s", "--truth", "adir"], "synth", "synth"),
], ids=["simulate --json", "te --write", "sweep --out", "synth --truth"])
def test_unusable_output_paths_fail_before_the_computation(cli_dir, monkeypatch, argv, module, compute):
    import importlib

    def must_not_run(*a, **k):
        raise AssertionError(f"{compute} ran although the output path is unusable")

    monkeypatch.chdir(cli_dir)
    monkeypatch.setattr(importlib.import_module(f"gearcore.cli.{module}"), compute, must_not_run)
    rc, _, err, exc = run_cli(argv)
    assert exc is None and rc == 2, (rc, err, exc)
    assert "folder" in err or "file" in err, err
