"""Two `gearcore frc` branches of the same case compared: their folds (each matched to the nearest
fold of the other) and, at evenly spaced points of each branch, the DF of the orbit at the same
speed on the other branch (Newton from that branch's interpolated crossing nearest in state, at
the branch's own tolerances), with the stability of both. Give the same file twice for the floor:
Newton from a branch's own points.

    .venv/bin/python bench/frc_compare.py OLD/frc.nc NEW/frc.nc [POINTS]

Prints the figures bench/folds_results.md quotes for the before/after check of `frc`.
"""
from __future__ import annotations

import sys

import numpy as np

from gearcore.dynamics.branch import crossings, model_of, open_branch
from gearcore.dynamics.flow_map import FlowMap
from gearcore.dynamics.periodic_orbit import ShootingError, newton


def polished_df(branch, rpm: float, state: np.ndarray) -> float:
    """DF of the orbit at ``rpm`` (rev/min) by Newton from the segment states ``state``."""
    a = branch.attrs
    with FlowMap(model_of(branch), rpm, float(branch["torque"].values[0]), "rpm", segments=state.shape[0],
                 rtol=a["rtol"], atol=a["atol"], workers=2) as fm:
        fm.size = state.shape[1]
        sol = newton(fm, rpm, state, a["tol"], 12)
        return max(float(v.response.df) for v in sol.values)


def main() -> int:
    first, second = open_branch(sys.argv[1]), open_branch(sys.argv[2])
    samples = int(sys.argv[3]) if len(sys.argv) > 3 else 25
    fa, fb = (sorted(b["value"].values[b["bifurcation"].values == "fold"]) for b in (first, second))
    print("folds:", np.round(fa, 4).tolist(), "|", np.round(fb, 4).tolist())
    if fa and fb:
        print("largest distance to the nearest fold of the other:",
              max(max(min(abs(x - y) for y in fb) for x in fa), max(min(abs(x - y) for y in fa) for x in fb)))
    for name, x, y in (("first on second", first, second), ("second on first", second, first)):
        diffs, unmatched, stability = [], 0, 0
        for k in np.unique(np.linspace(0, x.sizes["point"] - 1, samples).astype(int)):
            rpm, state, df = float(x["value"].values[k]), x["segment_states"].values[k], float(x["df"].values[k])
            cs = crossings(y, rpm)
            c = min(cs, key=lambda c: np.max(np.abs(c["state"] - state))) if cs else None
            if c is None or np.max(np.abs(c["state"] - state)) > 0.2 * float(x.attrs["y_scale"]):
                unmatched += 1
                print(f"  {name}: {rpm:.4f} rpm: no crossing of the other branch within 0.2 F0")
                continue
            try:
                d = abs(polished_df(y, rpm, c["state"]) - df) / df
            except ShootingError as e:
                unmatched += 1
                print(f"  {name}: {rpm:.4f} rpm: Newton failed, residual {e.residual:.2e}")
                continue
            diffs.append((rpm, d))
            if d > 1e-6:
                print(f"  {name}: {rpm:.4f} rpm: DF {df:.6f}, relative difference {d:.2e}")
            stability += bool(x["stable"].values[k]) != c["stable"] and \
                bool(y["stable"].values[c["index"]]) == bool(y["stable"].values[c["index"] + 1])
        d = np.array([x[1] for x in diffs])
        print(f"{name}: worst relative DF difference {d.max():.2e}, median {np.median(d):.1e}, "
              f"{int(np.sum(d <= 1e-6))} of {d.size} within 1e-6, unmatched {unmatched}, stability differs {stability}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
