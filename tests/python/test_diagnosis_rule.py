"""The one decision rule (docs/decision-rule.md) and the noise model it is calibrated on: the
rule's null law checked by simulation of its own statistic, the noise floor that a line at a
fractional pinion order (a gear order) cannot raise, the encoders' resolution as a floor, the
folding of what a record's sampling aliases, the per-record phase of a cause fixed in Hz, and an
effect added by a test alone (one spec, nothing else touched)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from gearcore.diagnosis import registry as reg
from gearcore.diagnosis.compare import folded
from gearcore.diagnosis.fit import _phase_components
from gearcore.diagnosis.rule import FAMILY_ALPHA, bonferroni_counts, threshold, white_limit
from gearcore.signal.noise import pooled_noise_floor, quantisation_variance


def test_threshold_is_the_bonferroni_chi2_quantile():
    for tried in (1, 7, 30):
        for extra in (0, 12):
            t = threshold(extra, tried)
            assert chi2.sf(t, 1 + extra) == pytest.approx(FAMILY_ALPHA / tried, rel=1e-9)
    assert threshold(0, 30) > threshold(0, 3)          # more candidates tried: a higher bar
    assert white_limit() == pytest.approx(-math.log(FAMILY_ALPHA))


def test_the_statistic_is_the_chi2_change_on_noise_and_scaled_back_on_structure():
    """rule.statistic: where the better explanation leaves noise in the bins where the two differ,
    the dispersion is about 1 and the statistic the held-out chi2 change; where it takes 5 % out of
    a line that neither explains, the dispersion is that line's leftover power and the statistic
    falls below the threshold that the bare chi2 change passes."""
    from gearcore.diagnosis.compare import Fitness
    from gearcore.diagnosis.rule import dispersion, passes, statistic

    rng = np.random.default_rng(3)
    n = 4000

    def fit(z: np.ndarray) -> Fitness:
        return Fitness(2.0 * float(np.sum(np.abs(z) ** 2)), 2 * z.size, math.nan, z)

    noise = (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2.0)
    line = np.zeros(n, complex)
    line[100:103] = 40.0                                   # a line 1600 x the noise power in 3 bins
    whole = fit(noise + line)
    explained = fit(noise)                                 # a cause that removes the line
    assert dispersion(whole, explained) == pytest.approx(1.0, abs=0.6)
    assert statistic(whole, explained) == pytest.approx(whole.chi2 - explained.chi2, rel=0.4)
    assert passes(whole, explained, threshold(0, 3))
    sliver = fit(noise + 0.95 * line)                      # one that takes 5 % of its amplitude
    gain = whole.chi2 - sliver.chi2
    assert gain > threshold(0, 3) * 10                     # the bare chi2 change passes easily ...
    assert dispersion(whole, sliver) > 1000.0              # ... the line's leftover is the dispersion ...
    assert not passes(whole, sliver, threshold(0, 3))      # ... and the rule does not name it
    assert dispersion(whole, whole) == 1.0                 # no difference: nothing to weigh


def test_heldout_gain_of_a_cause_that_is_not_there_stays_below_the_threshold_at_the_stated_rate():
    """The rule's null: a linear cause of k parameters fitted on training noise, its chi2 gain
    measured on independent held-out noise. Over 20 000 draws the rate above threshold(0, m) is at
    most FAMILY_ALPHA / m (the bound P(chi2_1 > T) / 2), whatever k."""
    rng = np.random.default_rng(1)
    n, m, draws = 400, 5, 20000
    t = threshold(0, m)
    for k in (1, 4):
        X = rng.standard_normal((n, k))
        P = np.linalg.pinv(X)
        exceed = 0
        for _ in range(draws // 200):
            train = rng.standard_normal((n, 200))
            held = rng.standard_normal((n, 200))
            # the same cause's response on held-out data (same design: the fit's prediction)
            theta = P @ train
            pred = X @ theta
            gain = np.sum(held ** 2, axis=0) - np.sum((held - pred) ** 2, axis=0)
            exceed += int(np.sum(gain > t))
        # bound FAMILY_ALPHA / m = 0.002: 40 expected at most; binomial 3-sigma margin
        assert exceed <= draws * FAMILY_ALPHA / m + 3 * math.sqrt(draws * FAMILY_ALPHA / m)


def test_the_step_shares_its_error_rate_by_the_training_gains_and_keeps_it():
    """Weighted Bonferroni: equal training gains give the plain count, a candidate that removed no
    training chi2 gets no share of the rate, and on noise alone the step's best held-out candidate
    passes its own weighted threshold at most at FAMILY_ALPHA (three linear causes of 1, 2 and 4
    parameters fitted on training noise, their weights from those fits, 20 000 draws)."""
    assert bonferroni_counts([3.0, 3.0, 3.0], 2) == [5.0, 5.0, 5.0]
    assert bonferroni_counts([0.0, -1.0], 1) == [3.0, 3.0]
    c = bonferroni_counts([9.0, 1.0, -2.0], 0)
    assert c[0] == pytest.approx(10 / 9) and c[1] == pytest.approx(10.0) and c[2] == math.inf
    assert threshold(0, math.inf) == math.inf
    rng = np.random.default_rng(4)
    n, draws = 400, 20000
    designs = [rng.standard_normal((n, k)) for k in (1, 2, 4)]
    named = 0
    for _ in range(draws // 500):
        train = rng.standard_normal((n, 500))
        held = rng.standard_normal((n, 500))
        train_gain, held_gain = [], []
        for X in designs:
            pred = X @ (np.linalg.pinv(X) @ train)
            train_gain.append(np.sum(train ** 2, axis=0) - np.sum((train - pred) ** 2, axis=0))
            held_gain.append(np.sum(held ** 2, axis=0) - np.sum((held - pred) ** 2, axis=0))
        for d in range(500):
            counts = bonferroni_counts([g[d] for g in train_gain], 0)
            best = max(range(3), key=lambda j: held_gain[j][d])
            named += int(held_gain[best][d] > threshold(0, counts[best]))
    # at most FAMILY_ALPHA: 200 expected at most; binomial 3-sigma margin
    assert named <= draws * FAMILY_ALPHA + 3 * math.sqrt(draws * FAMILY_ALPHA)


def test_gear_order_lines_are_not_noise():
    """A 15/30 pair, three pinion revolutions: the gear's orders are the pinion's half orders (its
    once-per-rev, pinion order 0.5, and the odd gear orders of an eccentric, out-of-round wheel).
    The difference over the pair's period (two pinion revolutions) cancels them all; over one
    pinion revolution it doubles them, and with a line on every other bin they are the noise."""
    fs, rpm, revs, sigma = 10000.0, 84.0, 3.0, 1e-3
    n = int(revs * 60.0 / rpm * fs)
    t = np.arange(n) / fs
    rng = np.random.default_rng(3)
    f_gear = 0.5 * rpm / 60.0
    y = sigma * rng.standard_normal(n)
    for k in range(1, 200, 2):   # odd gear orders: pinion orders 0.5, 1.5, 2.5, ...
        y += 20e-3 / k * np.sin(2 * np.pi * k * f_gear * t + 0.3 * k)
    pair = pooled_noise_floor([(y, fs, 2 * 60.0 / rpm)], 2500.0, 0.5)
    pinion = pooled_noise_floor([(y, fs, 60.0 / rpm)], 2500.0, 0.5)
    probe = np.array([3.0, 10.0, 30.0, 100.0, 1000.0])
    assert np.all(np.abs(np.log(pair.at(probe) / sigma ** 2)) < math.log(2.0))
    # the pinion-revolution difference holds the gear's lines: its floor is far above the noise
    assert np.all(pinion.at(probe[:3]) > 10 * pair.at(probe[:3]))


def test_quantisation_floor_of_two_encoders():
    q = 2 * math.pi / 4000
    assert quantisation_variance((4000, 4000), (15, 30)) == pytest.approx((q * q + 4 * q * q) / 12)
    assert quantisation_variance(None, (15, 30)) == 0.0
    # a floor below what the counts allow is raised to it
    rng = np.random.default_rng(2)
    quiet = pooled_noise_floor([(1e-9 * rng.standard_normal(20000), 1000.0, 1.0)], 400.0, 1.0, floor=q * q / 12)
    assert np.all(quiet.level >= q * q / 12)


def test_folded_lines_are_the_samples_of_what_lies_above_nyquist():
    fs = 1000.0
    t = 0.0123 + np.arange(500) / fs
    f = np.array([730.0, 1210.0])
    c = np.array([1e-3 * np.exp(0.4j), 2e-4 * np.exp(-1.1j)])
    cols = folded((f, c), t, fs)
    want = np.real(np.exp(2j * np.pi * np.outer(t, f)) @ c)
    np.testing.assert_allclose(cols[:, 0], want - want.mean(), atol=1e-15)
    np.testing.assert_allclose(cols[:, 2], (np.real(np.exp(2j * np.pi * np.outer(t, f)) @ (c * f / fs)))
                               - np.mean(np.real(np.exp(2j * np.pi * np.outer(t, f)) @ (c * f / fs))), atol=1e-15)
    # the folded content lies below the Nyquist frequency, at fs - f
    spec = np.abs(np.fft.rfft(cols[:, 0] * np.hanning(t.size)))
    assert abs(np.fft.rfftfreq(t.size, 1 / fs)[np.argmax(spec)] - (fs - 730.0)) < 2 * fs / t.size


@pytest.mark.parametrize("harmonics", [1, 2, 3])
def test_phase_components_reconstruct_a_response_to_its_harmonics_in_the_phase(harmonics):
    rng = np.random.default_rng(harmonics)
    m, *cs = rng.standard_normal((1 + 2 * harmonics, 50))
    n = 2 * harmonics + 1
    at = [m + sum(cs[2 * j] * math.cos((j + 1) * p) + cs[2 * j + 1] * math.sin((j + 1) * p) for j in range(harmonics))
          for p in 2 * math.pi * np.arange(n) / n]
    got = _phase_components(at, harmonics)
    for g, w in zip(got, [m, *cs]):
        np.testing.assert_allclose(g, w, atol=1e-12)


class _PhaseBlock:
    """A block whose whitening is the identity (its bins the samples themselves)."""
    rec, heldout = 0, False

    @staticmethod
    def whitened(x):
        return np.asarray(x, complex)


@pytest.mark.parametrize("amplitudes, want", [
    ([1000.0 * 0.01 ** j for j in range(1, 12)], 1),
    ([1000.0 * 0.09 ** j for j in range(1, 12)], 2),
    ([1000.0 * 0.2 ** j for j in range(1, 12)], 4),
    ([10.0, 20.0], 1),   # harmonic 2 above harmonic 1: not a series that converges
])
def test_a_ripples_phase_harmonics_are_as_many_as_the_noise_needs(amplitudes, want, monkeypatch):
    """Harmonic j of the response in the ripple's phase has whitened amplitude ``amplitudes[j - 1]``:
    the least h whose next harmonic is below the noise (whitened power 1) in every bin of the record
    is chosen, from the simulations alone; where the series does not shrink it stops there."""
    from gearcore.diagnosis import fit as fitmod

    class Ev:
        def simulate_many(self, models, idx):
            return [{0: np.real(sum(a * np.exp(1j * j * mdl) for j, a in enumerate(amplitudes, 1))) * np.ones(8)}
                    for mdl in models]

    prob = object.__new__(fitmod.Problem)
    prob.blocks, prob.ev, prob.harmonics_memory = [_PhaseBlock()], Ev(), {}
    monkeypatch.setattr(fitmod, "_model_key", lambda m: m)
    prob.model_of = lambda causes: float(causes[0].params["phase"])   # the "model" is the phase itself
    cause = fitmod.Cause(reg.spec("torque_ripple"), {"frequency_hz": 50.0, "amplitude": 0.01, "phase": 0.0})
    assert prob.phase_harmonics([cause], 0)[0] == {0: want}


def test_a_ripples_phase_harmonics_follow_its_amplitude():
    """Harmonic j's power scales as amplitude^2j: read at one amplitude, the count at another is
    chosen without simulating, and left to be simulated where the powers read do not reach it."""
    from gearcore.diagnosis import fit as fitmod
    cause = fitmod.Cause(reg.spec("torque_ripple"), {"frequency_hz": 50.0, "amplitude": 0.01, "phase": 0.0})
    cause.phase_harmonics, cause.phase_powers = {0: 2}, {0: (0.01, [1e4, 30.0, 0.5])}
    cause.params["amplitude"] = 0.002   # powers 400, 0.048, 3e-5: harmonic 2 below the noise
    fitmod.rechoose_harmonics(cause)
    assert cause.phase_harmonics == {0: 1}
    cause.params["amplitude"] = 0.02    # powers 4e4, 480, 32: harmonic 4 would have to be read
    fitmod.rechoose_harmonics(cause)
    assert cause.phase_harmonics is None and cause.phase_powers is None


def _toy_spec() -> reg.EffectSpec:
    """A toy effect, written as a file in effects/ would be: a line at pinion order 7 on the
    measurement (no model key), its starts at that order."""
    return reg.EffectSpec(
        name="toy_offset", description="a toy measurement-side line",
        parameters=(reg.Parameter("order", "", 1, 10, "pinion order", kind="int", tolerance=reg.EXACT, fitted=False),
                    reg.Parameter("amplitude", "rad", 0.0, 1e-3, "amplitude"),
                    reg.Parameter("phase", "rad", -math.pi, math.pi, "phase", optional=True, relative_step=False)),
        model_keys=(), overrides=None, starts=lambda sig: [{"order": 7, "amplitude": 1e-6, "phase": 0.0}],
        measurement=lambda model, theta, p: reg.harmonic(p["amplitude"], p.get("phase", 0.0), p["order"] * theta),
        harmonic=("amplitude", "phase"))


def test_the_speed_errors_sigma_is_its_spread_on_noise():
    """Block.speed_sigma, the threshold of a speed refined from a residual (search.refine_speeds):
    the spread of the speed coefficient read from white noise of the block's own level, over 400
    draws, within 10 % (the taper's correlation of neighbouring bins aside, the least-squares law)."""
    from scipy.signal.windows import tukey
    from gearcore.diagnosis.compare import TAPER, Block

    rng = np.random.default_rng(11)
    n, fs, sigma = 4096, 25600.0, 2e-7
    t = np.arange(n) / fs
    f = np.fft.rfftfreq(n, 1.0 / fs)
    bins = np.flatnonzero((f > 2 * fs / n) & (f <= 0.25 * fs))
    taper = tukey(n, TAPER)
    level = np.full(bins.size, sigma ** 2)   # the rfft noise level a bin of white noise of sigma has
    b = Block(0, 0, n, False, f[bins], taper, bins, 1.0 / np.sqrt(level * np.sum(taper ** 2)))
    # a response's speed sensitivity: lines at the mesh orders, with their time derivative's shape
    speed = sum(np.cos(2 * np.pi * 610.0 * k * t + k) * k for k in (1, 2, 3))
    b.nuisance = np.column_stack([b.raw_spectrum(speed), b.raw_spectrum(speed * (t - t.mean()))])
    got = [b.speed_coefficient(b.raw_spectrum(rng.normal(0.0, sigma, n))) for _ in range(400)]
    assert b.speed_sigma() > 0.0
    assert np.std(got) == pytest.approx(b.speed_sigma(), rel=0.1)


def test_an_effect_is_one_spec(monkeypatch):
    """The toy effect, registered as a file in effects/ would be, is in the catalogue, checked and
    translated by the generic code; nothing else is touched."""
    toy = _toy_spec()
    found = dict(reg._discover())
    found["toy_offset"] = toy
    monkeypatch.setattr(reg, "_discover", lambda: found)
    assert "toy_offset" in reg.catalogue()
    assert reg.choose_names("toy_offset") == ["toy_offset"]
    assert reg.spec("toy_offset").side == "measurement"
    assert reg.spec("toy_offset").normalise({"order": 3, "amplitude_rad": 2e-6}) == {"order": 3, "amplitude": 2e-6}
    with pytest.raises(ValueError, match="toy_offset: amplitude"):
        reg.spec("toy_offset").normalise({"order": 3, "amplitude": "x"})


def test_a_toy_effect_is_found_by_the_pipeline_untouched(tmp_path, monkeypatch):
    """The toy effect alone, on a rig set whose measurement holds its line (3e-6 rad at pinion order
    7, 15 x the noise): the pipeline, which names no effect, proposes, fits and names it by the
    rule, amplitude and phase to a few per cent; the same pipeline on the set without the line
    names nothing."""
    from diagnosis_cases import make_set
    from gearcore.diagnosis import diagnose

    found = dict(reg._discover())
    found["toy_offset"] = _toy_spec()
    monkeypatch.setattr(reg, "_discover", lambda: found)
    speeds = (900.0, 1500.0, 2100.0)
    path = make_set(tmp_path / "toy", speeds=speeds, measurement_term=lambda th: 3e-6 * np.sin(7 * th + 0.4))
    d = diagnose(path, effects="toy_offset", workers=2)
    assert [c["effect"] for c in d.causes] == ["toy_offset"]
    c = d.causes[0]["parameters"]
    assert c["order"] == 7 and c["amplitude"] == pytest.approx(3e-6, rel=0.05)
    assert math.remainder(c["phase"] - 0.4, 2 * math.pi) == pytest.approx(0.0, abs=0.05)
    plain = diagnose(make_set(tmp_path / "plain", speeds=speeds), effects="toy_offset", workers=2)
    assert plain.causes == []


RIG_NULL = Path("/work/rig-cases/p5")


@pytest.mark.skipif(not (RIG_NULL / "measurement.toml").exists(), reason="the rig cases are not unpacked here")
def test_another_codes_null_record_is_white_once_its_folded_lines_are_a_nuisance():
    """Another code's rig, no effect, 2800 rpm and 5000 N m, sampled without an anti-alias filter:
    the mesh harmonics above the Nyquist frequency fold into the band (the 7th onto 5673 Hz, the
    16th onto 5653 Hz, beside the 2nd mesh harmonic). With the folded content as a nuisance of the
    block the residual is at the noise (2e-7 rad white): no bin above what Bonferroni allows."""
    from gearcore.data.measurement import read_measurement
    from gearcore.diagnosis import compare as C
    from gearcore.signal.noise import NoiseFloor

    ms = read_measurement(RIG_NULL)
    model = ms.load_model()
    recs = [C.prepare(ms, model)[17]]
    assert (recs[0].rpm_nominal, recs[0].torque) == (2800.0, 5000.0)
    ev = C.Evaluator(recs, 1)
    try:
        C.measure_speeds(recs, model, ev)
        r = recs[0]
        sim = ev.simulate(model, [0])[0]
        info = ev.info(model, 0)
    finally:
        ev.close()
    r.speed_sensitivity = info["speed_sensitivity"]
    r.noise = NoiseFloor(np.array([1.0, 2e4]), np.array([4e-14, 4e-14]), "white")
    plain = np.abs(C._block([r], 0, 0, r.t.size, False).whitened(r.y - sim)) ** 2
    r.alias = C.folded(info["above_nyquist"], r.sim_t, r.fs)
    folded_out = np.abs(C._block([r], 0, 0, r.t.size, False).whitened(r.y - sim)) ** 2
    limit = math.log(plain.size / FAMILY_ALPHA)   # Bonferroni over the block's bins
    assert plain.max() > 10 * limit
    assert folded_out.max() < limit


@pytest.mark.slow
def test_noise_alone_is_called_complete_at_the_stated_rate():
    """Three records of white noise at a known floor (2 revolutions each): whiteness (bins off the
    shaft orders, groups, shaft orders over every record) exceeds the limit in at most about
    FAMILY_ALPHA of 300 draws."""
    from gearcore.diagnosis import compare as C
    from gearcore.signal.noise import NoiseFloor

    rng = np.random.default_rng(11)
    fs, sigma = 25600.0, 2e-7
    floor = NoiseFloor(np.array([1.0, 2e4]), np.array([sigma ** 2, sigma ** 2]), "white")
    recs = []
    for rpm in (700.0, 1600.0, 2500.0):
        n = int(round(2 * 60.0 / rpm * fs))
        t = np.arange(n) / fs
        recs.append(C.Record("x.csv", rpm, rpm, 5000.0, t, np.zeros(n), fs, (2 * fs / n, 0.25 * fs), noise=floor))
    blocks = [C._block(recs, i, 0, r.t.size, False) for i, r in enumerate(recs)]
    draws, above = 300, 0
    for _ in range(draws):
        res = {i: sigma * rng.standard_normal(r.t.size) for i, r in enumerate(recs)}
        above += C.whiteness(res, blocks, recs, (61, 61)) >= white_limit()
    assert above <= draws * FAMILY_ALPHA + 3 * math.sqrt(draws * FAMILY_ALPHA)


def test_folded_harmonics_by_fft_equal_the_sum_of_their_lines():
    """The harmonics of one period folded by the inverse FFT and spline equal the direct sum of
    their lines to 3e-4 of the largest (a record of 2 periods, drift-warped instants)."""
    rng = np.random.default_rng(3)
    period, fs = 0.05, 1000.0
    k = np.arange(30, 100)   # 600 .. 1980 Hz: above the Nyquist frequency, below 2 fs
    c = 1e-6 * (rng.standard_normal(k.size) + 1j * rng.standard_normal(k.size))
    t = 0.003 + np.arange(100) / fs
    t = t + 1e-4 * (t - t.mean()) ** 2
    fast = folded((k / period, c, period), t, fs)
    direct = folded((k / period, c), t, fs)
    assert np.max(np.abs(fast - direct)) < 3e-4 * np.max(np.abs(c))


def _package_constants() -> list[str]:
    """Every module-level numeric constant of gearcore.diagnosis, as "module.NAME"."""
    import ast

    import gearcore.diagnosis as pkg

    root = Path(pkg.__file__).parent
    out = []
    for f in sorted(root.rglob("*.py")):
        for node in ast.parse(f.read_text()).body:
            target, value = None, None
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                target, value = node.targets[0].id, node.value
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                target, value = node.target.id, node.value
            if (target and target.isupper() and isinstance(value, ast.Constant)
                    and isinstance(value.value, (int, float)) and not isinstance(value.value, bool)):
                out.append(f"{f.relative_to(root).with_suffix('').as_posix()}.{target}")
    return out


def test_every_number_of_the_package_is_in_the_docs_table():
    """docs/decision-rule.md states how many numeric constants the package holds and names each with
    its kind: the count is the code's, not a hope."""
    import re

    doc = (Path(__file__).resolve().parents[2] / "docs" / "decision-rule.md").read_text()
    section = doc[doc.index("## Numbers in the package"):doc.index("## Measured")]
    consts = _package_constants()
    listed = re.findall(r"`([a-z_/]+\.[A-Z_0-9]+)`", section)
    assert sorted(listed) == sorted(consts)
    assert f"**{len(consts)}**" in section


def test_the_diagnosis_package_has_no_circular_import():
    """No module of gearcore.diagnosis imports, directly or through others, a module that imports
    it (every relative import counted, those inside functions too)."""
    import ast

    import gearcore.diagnosis as pkg

    root = Path(pkg.__file__).parent
    deps: dict[str, set[str]] = {}
    for f in root.rglob("*.py"):
        parts = list(f.relative_to(root).with_suffix("").parts)
        here = parts[:-1] if parts[-1] != "__init__" else parts[:-1]
        name = ".".join(parts if parts[-1] != "__init__" else parts[:-1])
        out = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                base = here[:len(here) - (node.level - 1)] if node.level > 1 else here
                out.add(".".join(base + ([node.module] if node.module else [])))
        deps[name] = {d for d in out if d != name}

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        for d in deps.get(start, ()):
            if d == goal or (d not in seen and reaches(d, goal, seen | {d})):
                return True
        return False
    circular = [m for m in deps if m and reaches(m, m, {m})]
    assert not circular, circular
