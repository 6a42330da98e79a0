"""
From raw two-encoder counts to a diagnosis
==========================================

A rig with an encoder on each shaft records A/B quadrature channels, not a DTE. This example makes
such a record with gearcore's synthetic encoder rig (:mod:`gearcore.synth.angles`): a spur pair
z 15/30, two 1000-line encoders sampled at 50 kHz, about 84 rpm drifting ±2 %, three pinion
revolutions, a 30 mrad once-per-revolution error of the gear, a pinion encoder 1 mrad eccentric
and 3 % off in scale. It then runs what a user runs on a real record: ``gearcore ingest`` (decode,
count, check the angle ratio), ``gearcore orders`` (the DTE order spectrum) and a diagnosis.
The commands are called through :func:`gearcore.cli.main`, so their output is the command line's.
"""
import tempfile
from pathlib import Path

from gearcore import diagnose
from gearcore.cli import main
from gearcore.synth.angles import rig_model, write_rig_ab_file

work = Path(tempfile.mkdtemp())
write_rig_ab_file(work / "run1_ab.csv")           # t,pinion_a,pinion_b,gear_a,gear_b at 50 kHz
rig_model().to_toml(work / "pair.toml")           # the nominal model: chen2014 with z 15/30
print((work / "run1_ab.csv").read_text().splitlines()[:3])

# %%
# Ingest: decode both encoders (x4), resample to 10 kHz, check the mean angle ratio against z2/z1.
# The datasheet's 4000 counts per revolution are wrong for the pinion encoder, and the check says
# so, with the counts that make the set consistent:
main(["ingest", str(work / "rig"), "--ab", str(work / "run1_ab.csv"), "--counts-per-rev", "4000", "4000",
      "--torque", "20", "--rpm", "84", "--model", str(work / "pair.toml"), "--fs", "10000"])

# %%
# Fix the manifest as the check says, and look at the order spectrum. It spans a whole pair
# period (two pinion revolutions), so the gear's once-per-revolution sits at pinion order 0.5:
manifest = work / "rig" / "measurement.toml"
manifest.write_text(manifest.read_text().replace("counts_per_rev = [4000, 4000]", "counts_per_rev = [3880, 4000]"))
main(["orders", str(work / "rig")])

# %%
# Diagnose the one operating point (held out: alternate revolutions):
d = diagnose(work / "rig", progress=None)
print(d.explain())
fig = d.plot_residuals()
