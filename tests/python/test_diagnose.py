"""`gearcore diagnose` from the command line and through the package API: strict JSON, bad input,
progress callbacks (the diagnosis cases themselves: test_diagnosis_cases.py)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from diagnosis_cases import make_set
from gearcore.diagnosis import diagnose


def test_cli_writes_strict_json_and_reports(tmp_path):
    path = make_set(tmp_path / "s", speeds=(700.0, 1000.0, 1300.0))
    out = subprocess.run([sys.executable, "-m", "gearcore", "diagnose", str(path), "--quiet", "--effects",
                          "mesh_stiffness", "--json", str(tmp_path / "d.json"), "--report", str(tmp_path / "rep")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "verdict: none (complete: yes)" in out.stdout
    assert out.stderr == ""  # --quiet: no progress
    doc = json.loads((tmp_path / "d.json").read_text())
    assert doc["format"] == "gearcore-diagnosis/2" and doc["complete"] is True
    assert set(doc) >= {"verdict", "causes", "complete", "indistinguishable", "speed", "warnings", "parameters",
                        "gain", "residual", "ranking"}
    assert (tmp_path / "rep" / "report.md").read_text().startswith("# gearcore diagnosis")
    assert (tmp_path / "rep" / "residuals.png").exists()


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="no such measurement set|measurement.toml"):
        diagnose(tmp_path / "absent")
    path = make_set(tmp_path / "s", speeds=(700.0,), revolutions=2)
    with pytest.raises(ValueError, match="unknown; the catalogue has"):
        diagnose(path, effects=["gremlins"])
    with pytest.raises(ValueError, match="effects"):
        diagnose(path, effects="")


def test_progress_callback_is_called_and_library_is_silent(tmp_path, capsys):
    path = make_set(tmp_path / "s", speeds=(700.0, 1000.0, 1300.0))
    seen = []
    d = diagnose(path, effects="mesh_stiffness", progress=lambda stage, done, _: seen.append((stage, done)))
    assert d.verdict == "none"
    assert any("speed" in s for s, _ in seen) and max(n for _, n in seen) == d.simulations
    assert capsys.readouterr().out == ""
