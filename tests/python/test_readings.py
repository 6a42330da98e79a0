"""The paper's readings (issue 15): each reading is a valid, distinct model; a small run writes the
reading x statement table whole."""
from __future__ import annotations

import csv

import pytest

import gearcore
from gearcore.study import default_readings, readings
from gearcore.study.reading_runs import readings_markdown, run_readings


def test_every_reading_is_a_valid_model_that_differs_from_the_preset(preset):
    rs = default_readings()
    assert len(rs) >= 8 and len({r.name for r in rs}) == len(rs)
    assert rs[0].name == "preset" and rs[0].model(preset) == preset
    for r in rs[1:]:
        m = r.model(preset)
        assert m != preset, r.name
        for key, value in r.overrides.items():
            assert m[key] == value, (r.name, key)
    derived = next(r for r in rs if r.name == "me_derived").model(preset)
    assert derived.geometry["equivalent_mass_kg"] == pytest.approx(4.1130, abs=5e-5)


def test_a_small_readings_run_writes_the_table(tmp_path):
    which = [r for r in default_readings() if r.name in ("preset", "Nh=1")]
    summary = readings(tmp_path, points=6, workers=2, progress=False, which=which)
    assert summary["readings"] == 2 and summary["statements"] == 19
    rows = list(csv.DictReader((tmp_path / "readings.csv").read_text().splitlines()))
    assert len(rows) == 2 * 19
    assert {r["reading"] for r in rows} == {"preset", "Nh=1"}
    assert {r["verdict"] for r in rows} <= {"agrees", "differs"}
    # the geometric statements do not depend on the reading; Nh = 1 changes the DF curves
    first = {r["reading"]: r for r in rows if r["statement_index"] == "1"}
    assert first["preset"]["verdict"] == first["Nh=1"]["verdict"] == "agrees"
    md = (tmp_path / "readings.md").read_text()
    assert "Best reading" in md and "no reading reproduces" in md
    assert (tmp_path / "readings_df.png").stat().st_size > 10_000


def test_statements_no_reading_reproduces_are_listed_with_their_figures(preset):
    res = run_readings([default_readings()[0]], points=5, workers=2, progress=False)
    md = readings_markdown(res)
    failing = [r.statement for r in res[0].rows if not r.agrees]
    assert failing, "the 5-speed study agrees with everything: the test would show nothing"
    for s in failing:
        assert f"**{s}**" in md
    assert gearcore.study.readings is readings
