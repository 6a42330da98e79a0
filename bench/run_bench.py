#!/usr/bin/env python3
"""gearcore benchmarks: gearcore (Python API and the C++ binary) against peers at matched accuracy.

Runs everything in one process on this machine, side by side, and writes a markdown report
(--out, default bench/results.md) and a CSV beside it (results.csv):

* converged references: gearcore at rtol 1e-12, atol 1e-14 (and with the exact seed damping law,
  contact.rate_regularization_m_per_s = 0, when the core has that key);
* cross-validation: every peer at a tight setting against the references;
* time per point at matched accuracy (DF error <= 1e-6 relative) at 4 benchmark points for
  gearcore's Python API, the C++ binary (bench/gearcore_bench.cpp) and the peers (bench/peers/):
  scipy solve_ivp DOP853 and LSODA (plain-Python RHS, events), numba fixed-step RK4, LSODA
  (numbalsoda) with a numba RHS; ratios peer/gearcore;
* the C++ 300-speed sweep on 1 and p threads, the solver-choice table (from the binary);
* `gearcore reproduce` wall time, when the CLI has it; peak memory of a 300-point sweep.

Tuning rule (every solver alike): a ladder of settings from loose to tight; a rung qualifies when
its DF error and the next tighter rung's are both <= 1e-6 (so a lucky cancellation does not
count); the fastest qualifying rung is used. The scipy peers take seconds per point, so by default
they run once each at the rungs found by `--tune-scipy` (stored in SCIPY_RTOL below) and are
verified there; a point whose verification fails is retried one rung tighter.
"""
from __future__ import annotations

import argparse
import csv
import datetime as _dt
import importlib
import io
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

POINTS = [(300.0, 5000.0, 1.5), (1000.0, 5000.0, 1.5), (2500.0, 5000.0, 1.5), (800.0, 500.0, 1.0)]
TARGET = 1e-6
REF_RTOL, REF_ATOL = 1e-12, 1e-14
RTOL_LADDER = [1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11]
SCIPY_LADDER = [1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9]
RK4_LADDER = [50, 71, 100, 141, 200, 283, 400, 566, 800, 1131, 1600, 2263, 3200, 4525, 6400]
# Rungs picked by `run_bench.py --tune-scipy` on this machine (the rule above); verified each run.
SCIPY_RTOL = {
    ("DOP853", 300.0): 1e-6, ("DOP853", 1000.0): 1e-5, ("DOP853", 2500.0): 1e-6, ("DOP853", 800.0): 1e-7,
    ("LSODA", 300.0): 1e-6, ("LSODA", 1000.0): 1e-6, ("LSODA", 2500.0): 3e-6, ("LSODA", 800.0): 1e-7,
}
SCIPY_WALL_LIMIT = 120.0  # s per point; past it the run is cut and its time extrapolated
TIGHT = dict(scipy_rtol=1e-10, lsoda_rtol=1e-11, rk4_steps=6400)


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def point_label(p):
    rpm, torque, n = p
    return f"{rpm:g} rpm / {torque:g} N m / n {n:g}"


def rel_err(df, ref):
    return abs(df / ref - 1.0) if (df == df and ref) else float("nan")


def timed(fn, repeat=3, min_time=0.3, max_runs=30):
    """Median wall time of fn() over >= repeat runs and >= min_time s; (median, last result)."""
    times, out = [], None
    start = time.perf_counter()
    c0 = time.process_time()
    while len(times) < repeat or (time.perf_counter() - start < min_time and len(times) < max_runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    CPU_WALL.append((time.process_time() - c0) / max(1e-12, sum(times)))
    return statistics.median(times), out


CPU_WALL = []  # CPU time / wall time of every timed() block: well below 1 when the CPU was shared


def pick_rung(rows):
    """rows: [(setting, err, time)] loose -> tight; the fastest rung that passes with its next tighter."""
    ok = [i for i in range(len(rows) - 1) if rows[i][1] <= TARGET and rows[i + 1][1] <= TARGET]
    if not ok:
        return None
    return min(ok, key=lambda i: rows[i][2])


# --- machine ---------------------------------------------------------------------------------
def machine_info():
    info = {}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            info[k.strip()] = v.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    import numpy
    import scipy
    rows = [
        ("CPU model", info.get("Model name", platform.processor() or "?")),
        ("CPUs (lscpu) / nproc", f"{info.get('CPU(s)', '?')} / {os.cpu_count()}"),
        ("cores per socket, threads per core", f"{info.get('Core(s) per socket', '?')}, {info.get('Thread(s) per core', '?')}"),
        ("OS", f"{platform.system()} {platform.release()}"),
        ("Python", platform.python_version()),
        ("numpy / scipy", f"{numpy.__version__} / {scipy.__version__}"),
    ]
    for mod in ("numba", "numbalsoda", "gearcore"):
        try:
            m = importlib.import_module(mod)
            v = getattr(m, "__version__", None)
            if v is None:
                from importlib.metadata import version
                v = version(mod)
            rows.append((mod, str(v)))
        except Exception as e:  # noqa: BLE001
            rows.append((mod, f"not available ({type(e).__name__})"))
    try:
        import gearcore
        rows.append(("SUNDIALS (gearcore._core)", str(gearcore._core.sundials_version)))
    except Exception:  # noqa: BLE001
        pass
    try:
        rev = subprocess.run(["git", "-C", str(HERE.parent), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(HERE.parent), "status", "--porcelain", "cpp", "bindings"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        rows.append(("gearcore commit", rev + (" (cpp/ or bindings/ modified)" if dirty else "")))
    except (OSError, subprocess.SubprocessError):
        pass
    return rows


def ensure_numbalsoda():
    """numbalsoda is not a declared dependency: install it into this interpreter when missing."""
    try:
        import numbalsoda  # noqa: F401
        return "already installed"
    except ImportError:
        pass
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "numbalsoda"], capture_output=True, text=True)
    try:
        importlib.invalidate_caches()
        import numbalsoda  # noqa: F401
        return "installed by run_bench.py (pip install numbalsoda)"
    except ImportError:
        return None if r.returncode else None


# --- gearcore --------------------------------------------------------------------------------
class Gearcore:
    def __init__(self):
        import gearcore
        self.gc = gearcore
        keys = {k["key"] for k in gearcore._core.config_keys()}
        self.exact_key = "contact.rate_regularization_m_per_s" if "contact.rate_regularization_m_per_s" in keys else None
        self.models = {p: gearcore.load_model(overrides={"mesh.exponent": p[2]}) for p in POINTS}
        self.exact_models = {}
        if self.exact_key:
            self.exact_models = {p: gearcore.load_model(overrides={"mesh.exponent": p[2], self.exact_key: 0.0})
                                 for p in POINTS}

    def run(self, p, rtol, atol=None, exact=False, **kw):
        m = (self.exact_models if exact else self.models)[p]
        return self.gc.simulate(m, p[0], p[1], rtol=rtol, atol=rtol * 1e-2 if atol is None else atol, **kw)


# --- the report ------------------------------------------------------------------------------
class Report:
    def __init__(self):
        self.md = io.StringIO()
        self.rows = []

    def w(self, s=""):
        self.md.write(s + "\n")

    def table(self, header, rows):
        self.w("| " + " | ".join(header) + " |")
        self.w("|" + "---|" * len(header))
        for r in rows:
            self.w("| " + " | ".join(str(c) for c in r) + " |")
        self.w()

    def csv_row(self, **kw):
        self.rows.append(kw)


CSV_FIELDS = ["section", "point", "solver", "setting", "time_s", "df", "df_ref", "df_rel_err", "steps", "rhs_evals",
              "ratio_to_gearcore", "note"]


def fmt_ms(t):
    return "n/a" if t is None or t != t else (f"{t * 1e3:.1f}" if t < 10 else f"{t * 1e3:.0f}")


def fmt_s(t):
    return "n/a" if t is None or t != t else f"{t:.3g}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bench-binary", default=str(HERE.parent / "build/bench/gearcore_bench"))
    ap.add_argument("--out", default=str(HERE / "results.md"))
    ap.add_argument("--csv", default=None, help="default: --out with .csv")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2, help="p of the parallel sweep")
    ap.add_argument("--tune-scipy", action="store_true", help="run the full scipy ladder (slow) instead of SCIPY_RTOL")
    ap.add_argument("--skip-scipy", action="store_true")
    ap.add_argument("--skip-binary", action="store_true")
    ap.add_argument("--skip-compare", action="store_true", help="no solver-choice table from the binary")
    ap.add_argument("--reproduce-timeout", type=float, default=300.0)
    args = ap.parse_args(argv)
    csv_path = Path(args.csv) if args.csv else Path(args.out).with_suffix(".csv")
    warnings.simplefilter("ignore")
    t_start = time.perf_counter()
    load0 = os.getloadavg()
    rep = Report()

    nbl_status = ensure_numbalsoda()
    log("numbalsoda:", nbl_status)
    machine = machine_info()
    G = Gearcore()

    # ---- references ---------------------------------------------------------------------------
    log("references ...")
    refs, refs_exact, refs_13 = {}, {}, {}
    for p in POINTS:
        refs[p] = G.run(p, REF_RTOL, REF_ATOL).df
        refs_13[p] = G.run(p, 1e-13, 1e-15).df
        if G.exact_key:
            refs_exact[p] = G.run(p, REF_RTOL, REF_ATOL, exact=True).df

    # ---- peers: compile --------------------------------------------------------------------
    from peers import model as pm
    from peers import rk4_numba
    params = {p: pm.make_params(*p) for p in POINTS}
    t0 = time.perf_counter()
    rk4_numba.warm_up()
    jit_rk4 = time.perf_counter() - t0
    lsoda_numba = None
    jit_lsoda = float("nan")
    if nbl_status:
        try:
            from peers import lsoda_numba as _ln
            t0 = time.perf_counter()
            _ln.warm_up()
            jit_lsoda = time.perf_counter() - t0
            lsoda_numba = _ln
        except Exception as e:  # noqa: BLE001
            nbl_status = None
            log("numbalsoda peer unusable:", e)
    from peers import scipy_peer

    # ---- cross-validation at tight settings --------------------------------------------------
    log("cross-validation ...")
    xval = {}
    for p in POINTS:
        row = {}
        r = rk4_numba.simulate(params[p], TIGHT["rk4_steps"])
        row["RK4 (numba), h = T_n/%d" % TIGHT["rk4_steps"]] = r["df"]
        if lsoda_numba:
            r = lsoda_numba.simulate(params[p], TIGHT["lsoda_rtol"])
            row["LSODA (numbalsoda), rtol %.0e" % TIGHT["lsoda_rtol"]] = r["df"]
        if not args.skip_scipy:
            r = scipy_peer.simulate(params[p], "DOP853", TIGHT["scipy_rtol"], max_wall_s=SCIPY_WALL_LIMIT)
            row["scipy DOP853, rtol %.0e" % TIGHT["scipy_rtol"]] = r["df"] if r["done"] else float("nan")
        xval[p] = row

    # ---- the C++ binary -------------------------------------------------------------------
    cpp_rows, cpp_md, cpp_err = [], "", None
    binary = Path(args.bench_binary)
    if not args.skip_binary:
        if binary.exists():
            log("C++ binary (points, solver choice, sweep) ...")
            with tempfile.TemporaryDirectory() as td:
                cmd = [str(binary), "--tune", "--sweep", "300", "--sweep-threads", f"1,{args.threads}",
                       "--csv", f"{td}/cpp.csv", "--md", f"{td}/cpp.md", "--quiet"]
                if not args.skip_compare:
                    cmd.insert(2, "--compare")
                try:
                    subprocess.run(cmd, check=True, timeout=1200, capture_output=True, text=True)
                    cpp_md = Path(f"{td}/cpp.md").read_text()
                    cpp_rows = list(csv.DictReader(open(f"{td}/cpp.csv")))
                except subprocess.CalledProcessError as e:
                    cpp_err = f"gearcore_bench failed (exit {e.returncode}): {e.stderr.strip()[-500:]}"
                except subprocess.TimeoutExpired:
                    cpp_err = "gearcore_bench timed out after 1200 s"
        else:
            cpp_err = f"binary {binary} not found (build it: see bench/README.md)"
    # ---- gearcore Python API at matched accuracy --------------------------------------------
    log("gearcore Python API ...")
    gc_py = {}
    # the same core: the Python API runs at the rtol the C++ binary picked (its ladder is shown),
    # so that both time the same work; without the binary it walks the ladder itself
    cpp_pick = {r["point"]: float(r["rtol"]) for r in cpp_rows if r["section"] == "point" and r["ok"] == "1"}
    cpp_ladder = {}
    for r in cpp_rows:
        if r["section"] == "ladder":
            cpp_ladder.setdefault(r["point"], []).append(
                (float(r["rtol"]), float(r["df_rel_err"]) if r["ok"] == "1" else float("inf"), float(r["time_s"])))
    for p in POINTS:
        if point_label(p) in cpp_pick:
            rt = cpp_pick[point_label(p)]
            t, r = timed(lambda: G.run(p, rt))
            gc_py[p] = dict(time=t, setting=f"rtol {rt:.0e}", rtol=rt, err=rel_err(r.df, refs[p]), df=r.df,
                            steps=r.stats["steps"], rhs=r.stats["rhs_evals"], ladder=cpp_ladder.get(point_label(p)),
                            picked_by="binary")
            continue
        rows = []
        for rt in RTOL_LADDER:
            t0 = time.perf_counter()
            r = G.run(p, rt)
            rows.append((rt, rel_err(r.df, refs[p]), time.perf_counter() - t0))
        i = pick_rung(rows)
        cands = sorted((j for j in range(len(rows) - 1) if rows[j][1] <= TARGET and rows[j + 1][1] <= TARGET),
                       key=lambda j: rows[j][2])[:2]
        best = None
        for j in cands:
            t, r = timed(lambda: G.run(p, rows[j][0]))
            if best is None or t < best[0]:
                best = (t, r, rows[j][0])
        if i is None or best is None:
            gc_py[p] = dict(time=float("nan"), setting="none of the ladder", err=float("nan"))
            continue
        t, r, rt = best
        gc_py[p] = dict(time=t, setting=f"rtol {rt:.0e}", rtol=rt, err=rel_err(r.df, refs[p]), df=r.df,
                        steps=r.stats["steps"], rhs=r.stats["rhs_evals"], ladder=rows)

    # ---- RK4 (numba) ----------------------------------------------------------------------
    log("RK4 (numba) ...")
    rk4 = {}
    for p in POINTS:
        rows = []
        for n in RK4_LADDER:
            r = rk4_numba.simulate(params[p], n)
            rows.append((n, rel_err(r["df"], refs[p]), r["wall_s"]))
            if len(rows) >= 2 and rows[-1][1] <= TARGET and rows[-2][1] <= TARGET:
                break  # cost grows with n: the first qualifying rung is the fastest
        i = pick_rung(rows)
        if i is None:
            rk4[p] = dict(time=float("nan"), setting=f"none up to T_n/{RK4_LADDER[-1]}", err=rows[-1][1])
            continue
        n = rows[i][0]
        t, r = timed(lambda: rk4_numba.simulate(params[p], n))
        rk4[p] = dict(time=t, setting=f"h = T_n/{n}", err=rel_err(r["df"], refs[p]), df=r["df"], steps=r["steps"],
                      rhs=r["rhs_evals"], ladder=rows)

    # ---- LSODA (numbalsoda) ------------------------------------------------------------------
    lsn = {}
    if lsoda_numba:
        log("LSODA (numbalsoda) ...")
        for p in POINTS:
            rows = []
            for rt in RTOL_LADDER:
                r = lsoda_numba.simulate(params[p], rt)
                rows.append((rt, rel_err(r["df"], refs[p]), r["wall_s"]))
            cands = sorted((j for j in range(len(rows) - 1) if rows[j][1] <= TARGET and rows[j + 1][1] <= TARGET),
                           key=lambda j: rows[j][2])[:2]
            best = None
            for j in cands:
                t, r = timed(lambda: lsoda_numba.simulate(params[p], rows[j][0]))
                if best is None or t < best[0]:
                    best = (t, r, rows[j][0])
            if best is None:
                lsn[p] = dict(time=float("nan"), setting="none of the ladder", err=float("nan"))
                continue
            t, r, rt = best
            lsn[p] = dict(time=t, setting=f"rtol {rt:.0e}", err=rel_err(r["df"], refs[p]), df=r["df"],
                          rhs=r["rhs_evals"], ladder=rows)

    # ---- scipy solve_ivp ---------------------------------------------------------------------
    sp = {"DOP853": {}, "LSODA": {}}
    if not args.skip_scipy:
        for method in sp:
            for p in POINTS:
                log(f"scipy {method} {point_label(p)} ...")
                if args.tune_scipy:
                    rows, results = [], {}
                    for rt in SCIPY_LADDER:
                        r = scipy_peer.simulate(params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
                        results[rt] = r
                        rows.append((rt, rel_err(r["df"], refs[p]) if r["done"] else float("inf"), r["wall_s"]))
                        log(f"   rtol {rt:.0e}: err {rows[-1][1]:.2e}, {r['wall_s']:.2f} s")
                        if len(rows) >= 2 and rows[-1][1] <= TARGET and rows[-2][1] <= TARGET:
                            break
                    i = pick_rung(rows)
                    rt = rows[i][0] if i is not None else SCIPY_LADDER[-1]
                    r = scipy_peer.simulate(params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
                    sp[method][p] = dict(ladder=rows)
                else:
                    rt = SCIPY_RTOL.get((method, p[0]), 1e-8)
                    r = scipy_peer.simulate(params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
                    k = SCIPY_LADDER.index(rt) if rt in SCIPY_LADDER else len(SCIPY_LADDER) - 1
                    if r["done"] and rel_err(r["df"], refs[p]) > TARGET and k + 1 < len(SCIPY_LADDER):
                        rt = SCIPY_LADDER[k + 1]  # verification failed: one rung tighter
                        r = scipy_peer.simulate(params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
                    sp[method][p] = {}
                extrap = not r["done"]
                t = r["wall_s"] / r["fraction"] if extrap else r["wall_s"]
                sp[method][p].update(time=t, setting=f"rtol {rt:.0e}", extrapolated=extrap,
                                     err=rel_err(r["df"], refs[p]) if r["done"] else float("nan"), df=r["df"],
                                     steps=r["steps"], rhs=r["rhs_evals"], events=r["events"])

    # the parallel sweep needs both cores: when another process held one (CPU utilisation of the
    # p-thread sweep < 90 %), measure the sweep once more at the end
    def sweep_util(rows):
        u = [float(r["cpu_utilisation"]) for r in rows if r["section"] == "sweep" and
             r["solver"].endswith(f"threads {args.threads}") and r.get("cpu_utilisation")]
        return u[0] if u else None
    sweep_retry = None
    if cpp_rows and args.threads > 1 and (sweep_util(cpp_rows) or 1.0) < 0.9:
        log("sweep again (the first parallel sweep did not get all cores) ...")
        rt = next(float(r["rtol"]) for r in cpp_rows if r["section"] == "sweep")
        with tempfile.TemporaryDirectory() as td:
            try:
                subprocess.run([str(binary), "--no-points", "--sweep", "300", "--sweep-rtol", repr(rt),
                                "--sweep-threads", f"1,{args.threads}", "--csv", f"{td}/s.csv", "--md", f"{td}/s.md",
                                "--quiet"], check=True, timeout=600, capture_output=True, text=True)
                retry_rows = list(csv.DictReader(open(f"{td}/s.csv")))
                sweep_retry = dict(md=Path(f"{td}/s.md").read_text(), util=sweep_util(retry_rows),
                                   first_util=sweep_util(cpp_rows), load=os.getloadavg())
                if (sweep_retry["util"] or 0) > (sweep_retry["first_util"] or 0):
                    cpp_rows = [r for r in cpp_rows if r["section"] != "sweep"] + retry_rows
                    sweep_retry["used"] = True
            except (subprocess.SubprocessError, OSError) as e:
                sweep_retry = dict(error=str(e)[-300:])
    cpp_point = {}
    for r in cpp_rows:
        if r["section"] == "point":
            cpp_point[r["point"]] = r
    sweep_rows = [r for r in cpp_rows if r["section"] == "sweep"]

    # ---- reproduce ---------------------------------------------------------------------------
    log("gearcore reproduce ...")
    exe = Path(sys.executable).parent / "gearcore"
    repro = dict(status="not available yet", time=None)
    try:
        h = subprocess.run([str(exe), "reproduce", "--help"], capture_output=True, text=True, timeout=120)
        if h.returncode == 0:
            with tempfile.TemporaryDirectory() as td:
                t0 = time.perf_counter()
                try:
                    rr = subprocess.run([str(exe), "reproduce", "--out", td], capture_output=True, text=True,
                                        timeout=args.reproduce_timeout)
                    dt = time.perf_counter() - t0
                    last = (rr.stderr.strip().splitlines() or [""])[-1][-300:]
                    repro = dict(status="ok" if rr.returncode == 0 else f"failed (exit {rr.returncode}): `{last}`",
                                 time=dt)
                except subprocess.TimeoutExpired:
                    repro = dict(status=f"timed out after {args.reproduce_timeout:.0f} s", time=float("inf"))
        else:
            repro["detail"] = (h.stderr or h.stdout).strip().splitlines()[-1:] or [""]
    except (OSError, subprocess.SubprocessError) as e:
        repro["detail"] = [str(e)]

    # ---- sweep memory ------------------------------------------------------------------------
    log("sweep memory ...")
    sweep_rtol = min((gc_py[p].get("rtol", 1e-8) for p in POINTS), default=1e-8)
    mem = sweep_memory(args.threads, sweep_rtol)

    # ---- report ------------------------------------------------------------------------------
    total = time.perf_counter() - t_start
    write_report(rep, args, machine, load0, os.getloadavg(), total, refs, refs_13, refs_exact, G, xval, gc_py,
                 cpp_point, rk4, lsn, sp, nbl_status, jit_rk4, jit_lsoda, sweep_rows, cpp_md, cpp_err, repro, mem,
                 sweep_rtol, cpp_rows, sweep_retry)
    Path(args.out).write_text(rep.md.getvalue())
    with open(csv_path, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        wr.writeheader()
        for row in rep.rows:
            wr.writerow({k: row.get(k, "") for k in CSV_FIELDS})
    log(f"wrote {args.out} and {csv_path} in {total:.0f} s")


MEM_CHILD = r"""
import json, resource, sys, time
import numpy as np
import gearcore
from gearcore import _core
mode, threads, rtol = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
model = gearcore.load_model()
opts = _core.SimulationOptions()
opts.rtol, opts.atol = rtol, rtol * 1e-2
out = dict(mode=mode)
if mode == "sweep":
    rpm = [float(v) for v in np.linspace(50.0, 3000.0, 300)]
    t0 = time.perf_counter()
    res = _core.simulate_many([model.config] * len(rpm), rpm, [5000.0] * len(rpm), opts, threads)
    out["wall_s"] = time.perf_counter() - t0
    out["failed"] = sum(isinstance(r, str) for r in res)
    out["kept_points"] = len(res)
# VmHWM: this process image's peak RSS (ru_maxrss would carry the parent's size across exec)
with open("/proc/self/status") as f:
    out["maxrss_kb"] = next(int(l.split()[1]) for l in f if l.startswith("VmHWM:"))
out["ru_maxrss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps(out))
"""


def sweep_memory(threads, rtol):
    res = {}
    for mode in ("baseline", "sweep"):
        try:
            r = subprocess.run([sys.executable, "-c", MEM_CHILD, mode, str(threads), repr(rtol)], capture_output=True,
                               text=True, timeout=900, check=True)
            res[mode] = json.loads(r.stdout.strip().splitlines()[-1])
        except (subprocess.SubprocessError, ValueError, IndexError) as e:
            res[mode] = dict(error=str(e)[-300:])
    return res


def target_line(name, figure, met):
    return (name, figure, "**met**" if met is True else ("**not met**" if met is False else "n/a"))


def write_report(rep, args, machine, load0, load1, total, refs, refs_13, refs_exact, G, xval, gc_py, cpp_point, rk4,
                 lsn, sp, nbl_status, jit_rk4, jit_lsoda, sweep_rows, cpp_md, cpp_err, repro, mem, sweep_rtol,
                 cpp_rows, sweep_retry=None):
    w = rep.w
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    w("# gearcore benchmarks")
    w()
    w(f"Generated by `bench/run_bench.py` (`make bench`) on {now}, in {total:.0f} s. Every figure below was "
      "measured in this one run on this machine, side by side. Times are wall-clock medians of >= 3 runs "
      "(>= 0.3 s) for gearcore and the compiled peers, one run for the scipy peers; JIT compilation is excluded "
      f"(numba compilation or cache load, measured separately: RK4 {jit_rk4:.1f} s, LSODA driver "
      f"{jit_lsoda:.1f} s).")
    if CPU_WALL:
        cw = statistics.median(CPU_WALL)
        w()
        w(f"Contention check: over the timed single-threaded runs, process CPU time / wall time has median "
          f"{cw:.2f} (min {min(CPU_WALL):.2f})" + (" — close to 1, so the runs had a core to themselves."
                                                   if cw > 0.9 else
                                                   " — another process competed for the cores during this run, "
                                                   "so absolute times are inflated; the ratios, measured side by "
                                                   "side, are less affected."))
    w()
    w("## Machine")
    w()
    rep.table(["", ""], machine + [("load average (1, 5, 15 min) at start / end",
                                    f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} / {load1[0]:.2f} {load1[1]:.2f} "
                                    f"{load1[2]:.2f}")])

    # ---- cpp per point
    def cpp_for(p):
        r = cpp_point.get(f"{p[0]:g} rpm / {p[1]:g} N m / n {p[2]:g}")
        if not r or r.get("ok") != "1":
            return None
        return dict(time=float(r["time_s"]), setting=f"rtol {float(r['rtol']):.0e}", err=float(r["df_rel_err"]),
                    df=float(r["df"]), steps=int(float(r["steps"])), rhs=int(float(r["rhs_evals"])))

    cpp = {p: cpp_for(p) for p in POINTS}

    # ---- targets
    ratios_scipy, ratios_comp, ratios_scipy_cpp, ratios_comp_cpp = [], [], [], []
    for p in POINTS:
        g = gc_py[p]["time"]
        sc = [sp[m][p]["time"] for m in sp if p in sp[m]]
        co = [d[p]["time"] for d in (rk4, lsn) if p in d and d[p]["time"] == d[p]["time"]]
        if sc and g == g:
            ratios_scipy.append(min(sc) / g)
        if co and g == g:
            ratios_comp.append(min(co) / g)
        if cpp[p]:
            if sc:
                ratios_scipy_cpp.append(min(sc) / cpp[p]["time"])
            if co:
                ratios_comp_cpp.append(min(co) / cpp[p]["time"])
    eff = util = None
    for r in sweep_rows:
        if r["solver"].endswith(f"threads {args.threads}") and args.threads > 1:
            eff = float(r["extra"]) if r["extra"] not in ("", "nan") else None
            util = float(r["cpu_utilisation"]) if r.get("cpu_utilisation") else None
    mem_mb = None
    if "maxrss_kb" in mem.get("sweep", {}) and "maxrss_kb" in mem.get("baseline", {}):
        mem_mb = (mem["sweep"]["maxrss_kb"] - mem["baseline"]["maxrss_kb"]) / 1024.0
    w("## Targets")
    w()
    tl = []
    if ratios_scipy:
        tl.append(target_line("gearcore (Python API) >= 100x faster than the scipy peer (faster of DOP853/LSODA) "
                              "at every point", "min " + f"{min(ratios_scipy):.1f}x (per point: "
                              + ", ".join(f"{x:.1f}x" for x in ratios_scipy) + ")", min(ratios_scipy) >= 100))
    if ratios_scipy_cpp:
        tl.append(target_line("the same, gearcore C++ binary", f"min {min(ratios_scipy_cpp):.1f}x (per point: "
                              + ", ".join(f"{x:.1f}x" for x in ratios_scipy_cpp) + ")", min(ratios_scipy_cpp) >= 100))
    if ratios_comp:
        tl.append(target_line("gearcore (Python API) >= 3x faster than the best compiled peer at every point",
                              f"min {min(ratios_comp):.2f}x (per point: " + ", ".join(f"{x:.2f}x" for x in ratios_comp)
                              + ")", min(ratios_comp) >= 3))
    if ratios_comp_cpp:
        tl.append(target_line("the same, gearcore C++ binary", f"min {min(ratios_comp_cpp):.2f}x (per point: "
                              + ", ".join(f"{x:.2f}x" for x in ratios_comp_cpp) + ")", min(ratios_comp_cpp) >= 3))
    eff_txt = "not measured"
    if eff is not None:
        eff_txt = f"{100 * eff:.1f} %"
        if util is not None:
            eff_txt += f" (CPU time / (p x wall) {100 * util:.0f} %" + (
                ": another process held a core, so this figure measures the machine, not gearcore)" if util < 0.9
                else ")")
    tl.append(target_line(f"300-speed C++ sweep: parallel efficiency >= 85 % on {args.threads} cores", eff_txt,
                          (eff >= 0.85) if eff is not None else None))
    rt = repro.get("time")
    tl.append(target_line("`gearcore reproduce` (the full study) < 60 s",
                          repro["status"] if (rt is None or rt == float("inf")) else f"{rt:.1f} s ({repro['status']})",
                          None if rt is None else (rt < 60 and repro["status"] == "ok")))
    tl.append(target_line("300-point sweep peak memory beyond the interpreter < 200 MB",
                          f"{mem_mb:.1f} MB" if mem_mb is not None else "not measured",
                          None if mem_mb is None else mem_mb < 200))
    rep.table(["target", "measured", "verdict"], tl)

    # ---- time per point
    w("## Time per point at matched accuracy (DF error <= 1e-6 relative)")
    w()
    w(f"DF error: relative to gearcore's converged reference (rtol {REF_RTOL:g}, atol {REF_ATOL:g}). Each cell: "
      "time per point, then the setting used and the DF error reached. Setting = fastest rung of a ladder "
      "whose DF error, and the next tighter rung's, are <= 1e-6 (atol = rtol/100 throughout; RK4: steps per "
      "undamped natural period T_n = 2 pi / wn).")
    w()
    cols = ["gearcore Python API", "gearcore C++", "scipy DOP853", "scipy LSODA", "RK4 numba", "LSODA numbalsoda"]
    data = [gc_py, cpp, sp["DOP853"], sp["LSODA"], rk4, lsn]

    def cell(d, p):
        v = d.get(p) if d else None
        if not v or v.get("time") is None:
            return "n/a"
        t = v["time"]
        ts = (f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s") if t == t else "n/a"
        if v.get("extrapolated"):
            ts += " (extrapolated)"
        e = v.get("err", float("nan"))
        return f"{ts} ({v['setting']}, err {e:.1e})"

    rep.table(["point"] + cols, [[point_label(p)] + [cell(d, p) for d in data] for p in POINTS])
    w("Ratios peer time / gearcore time (> 1: gearcore faster):")
    w()
    rows = []
    for p in POINTS:
        g, c = gc_py[p]["time"], (cpp[p]["time"] if cpp[p] else float("nan"))
        row = [point_label(p), f"{c / g:.2f}" if c == c else "n/a"]
        for d in data[2:]:
            v = d.get(p) if d else None
            if v and v.get("time") == v.get("time") and v.get("time") is not None:
                row.append(f"{v['time'] / g:.1f} / {v['time'] / c:.1f}" if c == c else f"{v['time'] / g:.1f}")
            else:
                row.append("n/a")
        rows.append(row)
    rep.table(["point", "C++ / Python API"] + [f"{n} (vs Python API / vs C++)" for n in cols[2:]], rows)
    if not nbl_status:
        w("LSODA with a compiled RHS: `pip install numbalsoda` failed on this machine, so that peer is missing.")
        w()
    for name, d in zip(cols, data):
        for p in POINTS:
            v = (d or {}).get(p)
            if v and v.get("time") is not None:
                rep.csv_row(section="point", point=point_label(p), solver=name, setting=v.get("setting", ""),
                            time_s=v["time"], df=v.get("df", ""), df_ref=refs[p], df_rel_err=v.get("err", ""),
                            steps=v.get("steps", ""), rhs_evals=v.get("rhs", ""),
                            ratio_to_gearcore=v["time"] / gc_py[p]["time"] if gc_py[p]["time"] == gc_py[p]["time"] else "",
                            note="extrapolated" if v.get("extrapolated") else "")
    w("Work at the chosen settings (steps / RHS evaluations):")
    w()
    rows = []
    for p in POINTS:
        row = [point_label(p)]
        for d in data:
            v = (d or {}).get(p)
            row.append(f"{v.get('steps', '-')} / {v.get('rhs', '-')}" if v and "rhs" in v else "n/a")
        rows.append(row)
    rep.table(["point"] + cols, rows)

    # ---- cross-validation
    w("## Cross-validation: peers at tight settings against gearcore")
    w()
    w(f"gearcore's reference: rtol {REF_RTOL:g}, atol {REF_ATOL:g}, the preset as shipped. Its own convergence: "
      "change to rtol 1e-13, atol 1e-15 in the third column."
      + (" gearcore continues the damping product h(|v|) sign(v) linearly below "
         "`contact.rate_regularization_m_per_s` (1e-5 m/s by default); the peers implement the exact law, so "
         "the fourth column gives gearcore with that key set to 0 (the exact law), and the peers' deviations are "
         "given against both." if G.exact_key else ""))
    w()
    hdr = ["point", "gearcore ref DF", "ref change at 1e-13"]
    if G.exact_key:
        hdr += ["gearcore exact law DF", "regularisation effect"]
    names = list(next(iter(xval.values())).keys()) if xval else []
    hdr += [f"{n}: DF (dev. vs ref" + (" / vs exact)" if G.exact_key else ")") for n in names]
    rows = []
    for p in POINTS:
        row = [point_label(p), f"{refs[p]:.10f}", f"{refs_13[p] / refs[p] - 1:.1e}"]
        if G.exact_key:
            row += [f"{refs_exact[p]:.10f}", f"{refs_exact[p] / refs[p] - 1:.1e}"]
        for n in names:
            v = xval[p][n]
            s = f"{v:.10f} ({v / refs[p] - 1:+.1e}" + (f" / {v / refs_exact[p] - 1:+.1e})" if G.exact_key else ")")
            row.append(s if v == v else "n/a (timed out)")
            rep.csv_row(section="cross_validation", point=point_label(p), solver=n, df=v, df_ref=refs[p],
                        df_rel_err=rel_err(v, refs[p]), note=f"vs exact law: {rel_err(v, refs_exact[p]):.2e}"
                        if G.exact_key else "")
        rows.append(row)
    rep.table(hdr, rows)

    # ---- ladders
    w("### Tuning ladders (DF error per setting; the chosen rung in bold)")
    w()
    gc_name = ("gearcore (rtol; ladder walked by the C++ binary with single runs, C++ times; the Python API "
               "runs at the binary's pick)" if any((gc_py.get(p) or {}).get("picked_by") for p in POINTS)
               else "gearcore Python API (rtol)")
    for name, d, fmt_set in ((gc_name, gc_py, lambda s: f"{s:.0e}"),
                             ("RK4 numba (steps per T_n)", rk4, lambda s: f"{s}"),
                             ("LSODA numbalsoda (rtol)", lsn, lambda s: f"{s:.0e}"),
                             ("scipy DOP853 (rtol)", sp["DOP853"], lambda s: f"{s:.0e}"),
                             ("scipy LSODA (rtol)", sp["LSODA"], lambda s: f"{s:.0e}")):
        if not d or not any("ladder" in (d.get(p) or {}) for p in POINTS):
            continue
        w(f"{name}:")
        w()
        for p in POINTS:
            v = d.get(p) or {}
            if "ladder" not in v:
                continue
            items = []
            for s, e, t in v["ladder"]:
                txt = f"{fmt_set(s)}: {e:.1e} ({t * 1e3:.0f} ms)"
                items.append(f"**{txt}**" if v.get("setting", "").endswith(fmt_set(s)) else txt)
            w(f"- {point_label(p)}: " + ", ".join(items))
        w()
    if not args.tune_scipy and not args.skip_scipy:
        w("scipy peers: run once at the rungs stored in `SCIPY_RTOL` (found with `run_bench.py --tune-scipy`, same "
          "rule) and verified above; a failing verification moves one rung tighter.")
        w()

    # ---- C++
    w("## gearcore C++ binary (bench/gearcore_bench)")
    w()
    if cpp_err:
        w(f"Not run: {cpp_err}")
        w()
    elif cpp_md:
        w("`gearcore_bench --tune --compare --sweep 300 --sweep-threads 1," + str(args.threads) + "`:")
        w()
        for line in cpp_md.splitlines():
            if line.startswith("## "):
                continue
            w(line.replace("### ", "### C++: "))
        if sweep_retry:
            if "error" in sweep_retry:
                w(f"(A second sweep, run because the first parallel sweep did not get all cores, failed: "
                  f"{sweep_retry['error']})")
            else:
                w(f"The first {args.threads}-thread sweep got {100 * (sweep_retry['first_util'] or 0):.0f} % of "
                  f"{args.threads} cores (another process was running), so the sweep was measured once more at the end "
                  f"(load average then {sweep_retry['load'][0]:.2f}): {100 * (sweep_retry['util'] or 0):.0f} % of the "
                  f"cores; the {'second' if sweep_retry.get('used') else 'first'} measurement is used above and in "
                  "the targets. The second one:")
                w()
                for line in sweep_retry["md"].splitlines():
                    if line.startswith("## ") or line.startswith("Reference DF"):
                        continue
                    w(line.replace("### ", "### C++ (second run): "))
        for r in cpp_rows:
            rep.csv_row(section="cpp_" + r["section"], point=r["point"], solver=r["solver"],
                        setting=f"rtol {float(r['rtol']):.0e}" if r["rtol"] else "", time_s=r["time_s"], df=r["df"],
                        df_ref=r["df_ref"], df_rel_err=r["df_rel_err"], steps=r["steps"], rhs_evals=r["rhs_evals"],
                        note=(f"{r['extra_key']} {r['extra']}" if r.get("extra_key") else ""))

    # ---- reproduce, memory
    w("## `gearcore reproduce`")
    w()
    if repro.get("time") is None:
        w("not available yet (`gearcore reproduce --help` fails" + (": " + repro["detail"][0] if repro.get("detail")
                                                                     else "") + ").")
    else:
        w(f"`gearcore reproduce --out <tmpdir>`: {repro['time']:.1f} s, {repro['status']}.")
    w()
    rep.csv_row(section="reproduce", solver="gearcore reproduce", time_s=repro.get("time") or "",
                note=repro["status"])
    w("## Peak memory of a 300-point sweep")
    w()
    b, s = mem.get("baseline", {}), mem.get("sweep", {})
    if "maxrss_kb" in b and "maxrss_kb" in s:
        w(f"Subprocess running `gearcore._core.simulate_many` over 300 speeds (50..3000 rpm, 5000 N m, rtol "
          f"{sweep_rtol:.0e}, {args.threads} threads, all 300 results kept): max RSS {s['maxrss_kb'] / 1024:.1f} MB; "
          f"baseline subprocess that only imports gearcore and loads the model: {b['maxrss_kb'] / 1024:.1f} MB; "
          f"**peak beyond the interpreter: {(s['maxrss_kb'] - b['maxrss_kb']) / 1024:.1f} MB**. "
          f"The sweep took {s['wall_s']:.1f} s there ({s['failed']} failed points).")
        rep.csv_row(section="sweep_memory", solver="gearcore._core.simulate_many", time_s=s["wall_s"],
                    note=f"peak RSS beyond baseline MB {(s['maxrss_kb'] - b['maxrss_kb']) / 1024:.1f}")
    else:
        w(f"not measured: {b.get('error', '')} {s.get('error', '')}")
    w()


if __name__ == "__main__":
    main()
