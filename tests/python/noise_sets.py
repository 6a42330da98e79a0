"""Sets of noise alone, as a rig set's records: the null of the whiteness test
(tests/python/test_diagnosis_signal.py, bench/noise_null_rate.py). Beside the tests, not in
tests/support: it builds the diagnosis's own floor and blocks, which the judges there must not import."""
from __future__ import annotations

import numpy as np

from gearcore.diagnosis.compare import Block, Record, _block
from gearcore.diagnosis.rule import determined_sigmas
from gearcore.signal.noise import pooled_noise_floor
from gearcore.synth.noise import coloured_noise

FS_HZ = 25600.0
KINDS = ("band", "lowpass", "pink")


def noise_set(seed: int, kind: str) -> tuple[list[Record], list[Block]]:
    """A rig set's 18 records (9 speeds 400-2800 rpm x 2 loads, 2 revolutions at 25.6 kHz) of white
    noise (2e-7 rad) plus coloured noise of ``kind`` (``band``: sharp edges, the lower one
    log-uniform in 50-3000 Hz, the width a log-uniform factor 1.5-5; ``lowpass``: a corner
    log-uniform in 5-200 Hz; ``pink``) of RMS uniform in 0.5-2e-7 rad, and their blocks, with the
    floor pooled from the set's revolution differences as the diagnosis pools it."""
    rng = np.random.default_rng(seed)
    lo = float(np.exp(rng.uniform(np.log(50.0), np.log(3000.0))))
    band = (lo, min(lo * float(np.exp(rng.uniform(np.log(1.5), np.log(5.0)))), FS_HZ / 2))
    corner = float(np.exp(rng.uniform(np.log(5.0), np.log(200.0))))
    rms = float(rng.uniform(0.5e-7, 2e-7))
    recs = []
    for torque in (500.0, 5000.0):
        for rpm in np.linspace(400.0, 2800.0, 9):
            n = int(2 * 60 / rpm * FS_HZ)
            t = np.arange(n) / FS_HZ
            y = rng.normal(0.0, 2e-7, n) + coloured_noise(n, FS_HZ, rms, kind, rng, corner, band)
            recs.append(Record("x", rpm, rpm, torque, t, y - y.mean(), FS_HZ, (2 * FS_HZ / n, 0.4 * FS_HZ)))
    floor = pooled_noise_floor([(r.y, FS_HZ, 60.0 / r.rpm) for r in recs], 0.4 * FS_HZ,
                               min(r.band_hz[0] for r in recs), sigmas=determined_sigmas())
    for r in recs:
        r.noise = floor
    return recs, [_block(recs, i, 0, r.t.size, False) for i, r in enumerate(recs)]
