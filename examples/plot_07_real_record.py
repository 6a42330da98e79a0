"""
A real two-encoder record (where you have it)
=============================================

One operating point of a real spur-gear test box (z 15/30, two 1000-line encoders, about 84 rpm,
no brake, no index channel), from a public repository without a licence: it is not in this
repository, and this example runs only where the record lies at ``../shared/real/tobias-degli/``
beside the clone (or where ``GEARCORE_REAL_RECORD`` names its folder). Elsewhere it prints
``skipped: … is not here`` and ends, by the gallery's rule.

The record is read as a user would first describe it (the datasheet's 4000 counts per revolution
for both encoders); the ratio check finds the pinion encoder's scale 3.3 % off, the manifest is
fixed as the check says, and the record is diagnosed against the pair's model (whose stiffness,
backlash, exponent and damping are assumed: there is no slow roll of this box).
"""
import os
import shutil
import tempfile
from pathlib import Path

from gearcore import diagnose
from gearcore.cli import main

try:
    here = Path(__file__).resolve().parent
except NameError:  # run from an interactive session
    here = Path.cwd()
REAL = Path(os.environ.get("GEARCORE_REAL_RECORD", here.parent.parent / "shared" / "real" / "tobias-degli"))

if not (REAL / "measurement.toml").is_file():
    print(f"skipped: {REAL} is not here")
else:
    work = Path(tempfile.mkdtemp()) / "real"
    shutil.copytree(REAL, work)
    for f in work.iterdir():
        f.chmod(0o644)
    main(["orders", str(work)])           # the ratio check fails and names the fix
    manifest = work / "measurement.toml"
    manifest.write_text(manifest.read_text().replace("counts_per_rev = [4000.0, 4000.0]",
                                                     "counts_per_rev = [3868, 4000]"))
    d = diagnose(work, progress=None)
    print(d.explain())
    fig = d.plot_residuals()
