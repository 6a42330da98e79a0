"""The synthetic rig's truth shares no code with the fitting side: synth imports nothing from
gearcore.diagnosis, and a truth turned into model input is what the model's documented keys say
(docs/model.md §11, §13.3), checked on numbers."""
from __future__ import annotations

import ast
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gearcore.synth
from gearcore.model import load_model
from gearcore.synth import Cause, truth_model
from gearcore.synth.catalogue import CATALOGUE_NAMES, angle_error, model_keys, parse

SYNTH_DIR = Path(gearcore.synth.__file__).parent


def _imports(path: Path) -> list[str]:
    """Every module a file imports, absolute (relative imports resolved against gearcore.synth)."""
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ["gearcore", "synth"][: 2 - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append(mod)
            out += [f"{mod}.{a.name}" for a in node.names]
    return out


def test_no_synth_module_imports_the_diagnosis():
    files = sorted(SYNTH_DIR.glob("*.py"))
    assert len(files) >= 5
    for f in files:
        bad = [m for m in _imports(f) if m.startswith("gearcore.diagnosis") or m == "diagnosis"
               or m.startswith("gearcore.diagnosis")]
        assert not bad, f"{f.name} imports {bad}"


def test_importing_and_running_synth_loads_no_diagnosis_module():
    code = ("import sys\n"
            "from gearcore.synth import Cause, synth, truth_model, write_synth\n"
            "from gearcore.synth.judge import judge\n"
            "from gearcore.model import load_model\n"
            "m = load_model('chen2014')\n"
            "pts, truth = synth(m, [1500.0], [5000.0], causes=[Cause('tooth_fault', {'tooth': 3, 'depth': 0.1})], "
            "revolutions=1)\n"
            "print(sorted(k for k in sys.modules if k.startswith('gearcore.diagnosis')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


MODEL = load_model("chen2014")


def test_catalogue_effects_become_the_documented_model_keys():
    keys = truth_model(MODEL, [Cause("tooth_fault", {"tooth": 12, "depth": 0.09, "width": 1.3})])
    assert keys["effects.tooth_fault.tooth"] == 12
    assert keys["effects.tooth_fault.depth"] == pytest.approx(0.09)
    assert keys["effects.tooth_fault.width_mesh_periods"] == pytest.approx(1.3)
    m = truth_model(MODEL, [Cause("mesh_stiffness", {"scale": 1.1})])
    assert m["mesh.stiffness_N_per_m"] == pytest.approx(1.1 * 9.9455e8, rel=1e-15)
    assert m["mesh.damping_ratio"] == 0.07          # xi is relative to k0: unchanged
    r = truth_model(MODEL, [Cause("runout", {"order": 3, "amplitude_rad": 2.5e-5, "phase_rad": -0.6})])
    assert (r["effects.runout.order"], r["effects.runout.amplitude_rad"], r["effects.runout.phase_rad"]) == (3, 2.5e-5, -0.6)
    assert r["te.combine"] == "gap"                 # 2.5e-5 rad x Rb1 is far below half the gap
    big = model_keys(MODEL, "runout", {"order": 1, "amplitude": 0.03, "shaft": "gear"})
    assert big["te.combine"] == "shift" and big["effects.runout.shaft"] == "gear"
    q = truth_model(MODEL, [Cause("torque_ripple", {"frequency_hz": 53.3, "amplitude": 0.03, "phase": 0.7})])
    assert q["effects.torque_ripple.frequency_hz"] == 53.3 and q["effects.torque_ripple.location"] == "pinion"
    s = model_keys(MODEL, "shaft_compliance", {"frequency_hz": 845.4, "inertia_ratio": 1.2})
    assert s == {"effects.shaft_compliance.frequency_hz": 845.4, "effects.shaft_compliance.inertia_ratio": 1.2}
    assert model_keys(MODEL, "damping", {"xi": 0.09}) == {"mesh.damping_ratio": 0.09}
    assert model_keys(MODEL, "contact_exponent", {"n": 1.3}) == {"mesh.exponent": 1.3}
    assert model_keys(MODEL, "encoder_eccentricity", {"order": 1, "amplitude": 1e-5}) == {}
    assert set(CATALOGUE_NAMES) == {"tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness",
                                    "damping", "contact_exponent", "encoder_eccentricity", "backlash"}


def test_backlash_keeps_the_contact_law():
    # docs/model.md §6.2: elastic force K delta_m^n with K = k0 B^(1-n); c = 2 xi sqrt(k0 me) kept
    s, n = 1.7, 1.5
    m = truth_model(MODEL, [Cause("backlash", {"scale": s})])
    b0, k0, xi0 = 0.36685e-3, 9.9455e8, 0.07
    assert m["mesh.half_backlash_m"] == pytest.approx(s * b0, rel=1e-14)
    K = lambda k, b: k * b ** (1 - n)  # noqa: E731
    assert K(m["mesh.stiffness_N_per_m"], m["mesh.half_backlash_m"]) == pytest.approx(K(k0, b0), rel=1e-13)
    assert m["mesh.damping_ratio"] * math.sqrt(m["mesh.stiffness_N_per_m"]) == pytest.approx(xi0 * math.sqrt(k0), rel=1e-13)


def test_encoder_error_is_the_dte_definition():
    # DTE = theta1 - (z2/z1) theta2; a gear encoder's error A sin(k theta2 + phi) enters as -(z2/z1) of it
    m = load_model("chen2014", {"gear.teeth": [23, 41]})
    theta1 = np.linspace(0.0, 20.0, 101)
    gear = angle_error(m, "encoder_eccentricity", {"order": 2, "amplitude": 3e-5, "phase": 0.4, "shaft": "gear"})
    expected = -(41 / 23) * 3e-5 * np.sin(2 * theta1 * 23 / 41 + 0.4)
    np.testing.assert_allclose(gear(theta1), expected, rtol=1e-13, atol=0)
    pinion = angle_error(m, "encoder_eccentricity", {"order": 1, "amplitude": 2e-5})
    np.testing.assert_allclose(pinion(theta1), 2e-5 * np.sin(theta1), rtol=1e-13, atol=0)


def test_parse_and_bad_parameters_name_the_effect():
    assert parse("tooth_fault:tooth=17,depth=0.1,shaft=gear") == ("tooth_fault", {"tooth": 17, "depth": 0.1, "shaft": "gear"})
    with pytest.raises(ValueError, match="tooth_fault: missing parameter"):
        model_keys(MODEL, "tooth_fault", {"tooth": 3})
    with pytest.raises(ValueError, match="unknown parameter"):
        model_keys(MODEL, "damping", {"zeta": 0.1})
    with pytest.raises(ValueError, match="exactly one of frequency_hz and order"):
        model_keys(MODEL, "torque_ripple", {"amplitude": 0.01})
    with pytest.raises(ValueError, match="unknown effect"):
        parse("gear_whine:x=1")


def test_the_diagnosis_writes_the_same_keys_where_it_has_the_older_interface():
    """Two implementations written apart, agreeing on numbers (skipped once the diagnosis has
    another interface)."""
    effects = pytest.importorskip("gearcore.diagnosis.effects")
    fn = getattr(effects, "effect_overrides", None)
    if fn is None:
        pytest.skip("the diagnosis has no effect_overrides")
    cases = [("tooth_fault", {"tooth": 40, "depth": 0.15, "width": 1.3, "offset": 0.2}),
             ("runout", {"order": 3, "amplitude": 2.5e-5, "phase": -0.6}),
             ("torque_ripple", {"frequency_hz": 1480.0, "amplitude": 0.035, "phase": 0.3}),
             ("shaft_compliance", {"frequency_hz": 845.4, "inertia_ratio": 1.2, "damping_ratio": 0.03}),
             ("mesh_stiffness", {"scale": 1.06}), ("damping", {"xi": 0.06}), ("contact_exponent", {"n": 1.35}),
             ("backlash", {"scale": 1.4})]
    for name, p in cases:
        a = MODEL.with_overrides(model_keys(MODEL, name, p))
        b = MODEL.with_overrides(fn(MODEL, name, p))
        for k in set(model_keys(MODEL, name, p)) | set(fn(MODEL, name, p)):
            va, vb = a[k], b[k]
            if isinstance(va, (int, float)):
                assert va == pytest.approx(vb, rel=1e-14), (name, k)
            else:
                assert va == vb, (name, k)


def test_the_judges_import_nothing_from_the_diagnosis():
    """The hidden-case drawing and judging (tests/support) and the validation judge judge the
    diagnosis by their own numbers."""
    support = Path(__file__).resolve().parents[1] / "support"
    for f in sorted(support.glob("*.py")) + [SYNTH_DIR / "judge.py"]:
        bad = [m for m in _imports(f) if "diagnosis" in m]
        assert not bad, f"{f.name} imports {bad}"
