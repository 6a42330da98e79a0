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
from dataclasses import dataclass, field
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
        for line in md_table(header, rows):
            self.w(line)

    def csv_row(self, **kw):
        self.rows.append(kw)


CSV_FIELDS = ["section", "point", "solver", "setting", "time_s", "df", "df_ref", "df_rel_err", "steps", "rhs_evals",
              "ratio_to_gearcore", "note"]


def fmt_ms(t):
    return "n/a" if t is None or t != t else (f"{t * 1e3:.1f}" if t < 10 else f"{t * 1e3:.0f}")


def fmt_s(t):
    return "n/a" if t is None or t != t else f"{t:.3g}"


def parse_args(argv=None):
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
    return ap.parse_args(argv)


@dataclass
class BenchRun:
    """Everything one run measured; write_report renders it."""
    machine: list
    load0: tuple
    load1: tuple = (0.0, 0.0, 0.0)
    total: float = 0.0
    refs: dict = field(default_factory=dict)
    refs_13: dict = field(default_factory=dict)
    refs_exact: dict = field(default_factory=dict)
    G: object = None
    xval: dict = field(default_factory=dict)
    gc_py: dict = field(default_factory=dict)
    cpp_point: dict = field(default_factory=dict)
    rk4: dict = field(default_factory=dict)
    lsn: dict = field(default_factory=dict)
    sp: dict = field(default_factory=dict)
    nbl_status: object = None
    jit_rk4: float = float("nan")
    jit_lsoda: float = float("nan")
    sweep_rows: list = field(default_factory=list)
    cpp_md: str = ""
    cpp_err: object = None
    repro: dict = field(default_factory=dict)
    mem: dict = field(default_factory=dict)
    sweep_rtol: float = 1e-8
    cpp_rows: list = field(default_factory=list)
    sweep_retry: object = None


@dataclass
class Peers:
    """The compiled and scipy peers, their parameters per point and JIT times."""
    params: dict
    rk4_numba: object
    scipy_peer: object
    lsoda_numba: object = None
    jit_rk4: float = float("nan")
    jit_lsoda: float = float("nan")
    nbl_status: object = None


def compute_references(G):
    """gearcore's converged DF per point: (refs, refs_exact, refs_13)."""
    log("references ...")
    refs, refs_exact, refs_13 = {}, {}, {}
    for p in POINTS:
        refs[p] = G.run(p, REF_RTOL, REF_ATOL).df
        refs_13[p] = G.run(p, 1e-13, 1e-15).df
        if G.exact_key:
            refs_exact[p] = G.run(p, REF_RTOL, REF_ATOL, exact=True).df
    return refs, refs_exact, refs_13


def compile_peers(nbl_status):
    """Import the peers and JIT-compile the numba ones (timed apart from the runs)."""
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
    return Peers(params=params, rk4_numba=rk4_numba, scipy_peer=scipy_peer, lsoda_numba=lsoda_numba,
                 jit_rk4=jit_rk4, jit_lsoda=jit_lsoda, nbl_status=nbl_status)


def cross_validate(args, peers):
    """DF of every peer at its tight setting, per point."""
    log("cross-validation ...")
    xval = {}
    for p in POINTS:
        row = {}
        r = peers.rk4_numba.simulate(peers.params[p], TIGHT["rk4_steps"])
        row["RK4 (numba), h = T_n/%d" % TIGHT["rk4_steps"]] = r["df"]
        if peers.lsoda_numba:
            r = peers.lsoda_numba.simulate(peers.params[p], TIGHT["lsoda_rtol"])
            row["LSODA (numbalsoda), rtol %.0e" % TIGHT["lsoda_rtol"]] = r["df"]
        if not args.skip_scipy:
            r = peers.scipy_peer.simulate(peers.params[p], "DOP853", TIGHT["scipy_rtol"], max_wall_s=SCIPY_WALL_LIMIT)
            row["scipy DOP853, rtol %.0e" % TIGHT["scipy_rtol"]] = r["df"] if r["done"] else float("nan")
        xval[p] = row
    return xval


def run_cpp_binary(args):
    """The C++ binary's points, solver choice and sweep: (rows of its CSV, its markdown, error or None)."""
    cpp_rows, cpp_md, cpp_err = [], "", None
    binary = Path(args.bench_binary)
    if args.skip_binary:
        return cpp_rows, cpp_md, cpp_err
    if not binary.exists():
        return cpp_rows, cpp_md, f"binary {binary} not found (build it: see bench/README.md)"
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
    return cpp_rows, cpp_md, cpp_err


def fastest_of_ladder(rows, run):
    """Time the (at most) two fastest qualifying rungs of rows with timed(); (time, result, setting) or None."""
    cands = sorted((j for j in range(len(rows) - 1) if rows[j][1] <= TARGET and rows[j + 1][1] <= TARGET),
                   key=lambda j: rows[j][2])[:2]
    best = None
    for j in cands:
        t, r = timed(lambda: run(rows[j][0]))
        if best is None or t < best[0]:
            best = (t, r, rows[j][0])
    return best


def time_gearcore_py(G, refs, cpp_rows):
    """gearcore's Python API per point at the binary's rtol, or at the fastest rung of its own ladder."""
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
        best = fastest_of_ladder(rows, lambda rt: G.run(p, rt))
        if best is None:  # no rung qualifies (pick_rung(rows) is None) exactly when best is None
            gc_py[p] = dict(time=float("nan"), setting="none of the ladder", err=float("nan"))
            continue
        t, r, rt = best
        gc_py[p] = dict(time=t, setting=f"rtol {rt:.0e}", rtol=rt, err=rel_err(r.df, refs[p]), df=r.df,
                        steps=r.stats["steps"], rhs=r.stats["rhs_evals"], ladder=rows)
    return gc_py


def time_rk4(peers, refs):
    """The numba RK4 peer per point at the fewest steps per T_n that qualify."""
    log("RK4 (numba) ...")
    rk4 = {}
    for p in POINTS:
        rows = []
        for n in RK4_LADDER:
            r = peers.rk4_numba.simulate(peers.params[p], n)
            rows.append((n, rel_err(r["df"], refs[p]), r["wall_s"]))
            if len(rows) >= 2 and rows[-1][1] <= TARGET and rows[-2][1] <= TARGET:
                break  # cost grows with n: the first qualifying rung is the fastest
        i = pick_rung(rows)
        if i is None:
            rk4[p] = dict(time=float("nan"), setting=f"none up to T_n/{RK4_LADDER[-1]}", err=rows[-1][1])
            continue
        n = rows[i][0]
        t, r = timed(lambda: peers.rk4_numba.simulate(peers.params[p], n))
        rk4[p] = dict(time=t, setting=f"h = T_n/{n}", err=rel_err(r["df"], refs[p]), df=r["df"], steps=r["steps"],
                      rhs=r["rhs_evals"], ladder=rows)
    return rk4


def time_lsoda_numba(peers, refs):
    """The numbalsoda peer per point at the fastest qualifying rtol ({} when it is missing)."""
    lsn = {}
    if not peers.lsoda_numba:
        return lsn
    log("LSODA (numbalsoda) ...")
    for p in POINTS:
        rows = []
        for rt in RTOL_LADDER:
            r = peers.lsoda_numba.simulate(peers.params[p], rt)
            rows.append((rt, rel_err(r["df"], refs[p]), r["wall_s"]))
        best = fastest_of_ladder(rows, lambda rt: peers.lsoda_numba.simulate(peers.params[p], rt))
        if best is None:
            lsn[p] = dict(time=float("nan"), setting="none of the ladder", err=float("nan"))
            continue
        t, r, rt = best
        lsn[p] = dict(time=t, setting=f"rtol {rt:.0e}", err=rel_err(r["df"], refs[p]), df=r["df"],
                      rhs=r["rhs_evals"], ladder=rows)
    return lsn


def tune_scipy_point(peers, refs, method, p):
    """--tune-scipy: walk SCIPY_LADDER; (rtol, result at it, {ladder})."""
    rows = []
    for rt in SCIPY_LADDER:
        r = peers.scipy_peer.simulate(peers.params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
        rows.append((rt, rel_err(r["df"], refs[p]) if r["done"] else float("inf"), r["wall_s"]))
        log(f"   rtol {rt:.0e}: err {rows[-1][1]:.2e}, {r['wall_s']:.2f} s")
        if len(rows) >= 2 and rows[-1][1] <= TARGET and rows[-2][1] <= TARGET:
            break
    i = pick_rung(rows)
    rt = rows[i][0] if i is not None else SCIPY_LADDER[-1]
    r = peers.scipy_peer.simulate(peers.params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
    return rt, r, dict(ladder=rows)


def verify_scipy_point(peers, refs, method, p):
    """One run at the stored SCIPY_RTOL rung, one rung tighter if it misses; (rtol, result, {})."""
    rt = SCIPY_RTOL.get((method, p[0]), 1e-8)
    r = peers.scipy_peer.simulate(peers.params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
    k = SCIPY_LADDER.index(rt) if rt in SCIPY_LADDER else len(SCIPY_LADDER) - 1
    if r["done"] and rel_err(r["df"], refs[p]) > TARGET and k + 1 < len(SCIPY_LADDER):
        rt = SCIPY_LADDER[k + 1]  # verification failed: one rung tighter
        r = peers.scipy_peer.simulate(peers.params[p], method, rt, max_wall_s=SCIPY_WALL_LIMIT)
    return rt, r, {}


def time_scipy(args, peers, refs):
    """scipy solve_ivp DOP853 and LSODA per point (one run each; extrapolated past SCIPY_WALL_LIMIT)."""
    sp = {"DOP853": {}, "LSODA": {}}
    if args.skip_scipy:
        return sp
    for method in sp:
        for p in POINTS:
            log(f"scipy {method} {point_label(p)} ...")
            tune = tune_scipy_point if args.tune_scipy else verify_scipy_point
            rt, r, sp[method][p] = tune(peers, refs, method, p)
            extrap = not r["done"]
            t = r["wall_s"] / r["fraction"] if extrap else r["wall_s"]
            sp[method][p].update(time=t, setting=f"rtol {rt:.0e}", extrapolated=extrap,
                                 err=rel_err(r["df"], refs[p]) if r["done"] else float("nan"), df=r["df"],
                                 steps=r["steps"], rhs=r["rhs_evals"], events=r["events"])
    return sp


def sweep_util(rows, threads):
    """CPU utilisation of the binary's `threads`-thread sweep in its CSV rows, or None."""
    u = [float(r["cpu_utilisation"]) for r in rows if r["section"] == "sweep" and
         r["solver"].endswith(f"threads {threads}") and r.get("cpu_utilisation")]
    return u[0] if u else None


def retry_sweep(args, cpp_rows):
    """The parallel sweep needs both cores: when another process held one (CPU utilisation of the
    p-thread sweep < 90 %), measure the sweep once more. (cpp_rows, possibly with the new sweep, retry info)."""
    sweep_retry = None
    if not (cpp_rows and args.threads > 1 and (sweep_util(cpp_rows, args.threads) or 1.0) < 0.9):
        return cpp_rows, sweep_retry
    log("sweep again (the first parallel sweep did not get all cores) ...")
    rt = next(float(r["rtol"]) for r in cpp_rows if r["section"] == "sweep")
    with tempfile.TemporaryDirectory() as td:
        try:
            subprocess.run([str(Path(args.bench_binary)), "--no-points", "--sweep", "300", "--sweep-rtol", repr(rt),
                            "--sweep-threads", f"1,{args.threads}", "--csv", f"{td}/s.csv", "--md", f"{td}/s.md",
                            "--quiet"], check=True, timeout=600, capture_output=True, text=True)
            retry_rows = list(csv.DictReader(open(f"{td}/s.csv")))
            sweep_retry = dict(md=Path(f"{td}/s.md").read_text(), util=sweep_util(retry_rows, args.threads),
                               first_util=sweep_util(cpp_rows, args.threads), load=os.getloadavg())
            if (sweep_retry["util"] or 0) > (sweep_retry["first_util"] or 0):
                cpp_rows = [r for r in cpp_rows if r["section"] != "sweep"] + retry_rows
                sweep_retry["used"] = True
        except (subprocess.SubprocessError, OSError) as e:
            sweep_retry = dict(error=str(e)[-300:])
    return cpp_rows, sweep_retry


def run_reproduce(args):
    """Wall time of `gearcore reproduce` when the CLI has it: dict(status, time[, detail])."""
    log("gearcore reproduce ...")
    exe = Path(sys.executable).parent / "gearcore"
    repro = dict(status="not available yet", time=None)
    try:
        h = subprocess.run([str(exe), "reproduce", "--help"], capture_output=True, text=True, timeout=120)
        if h.returncode != 0:
            repro["detail"] = (h.stderr or h.stdout).strip().splitlines()[-1:] or [""]
            return repro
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
    except (OSError, subprocess.SubprocessError) as e:
        repro["detail"] = [str(e)]
    return repro


def write_csv(csv_path, rows):
    with open(csv_path, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        wr.writeheader()
        for row in rows:
            wr.writerow({k: row.get(k, "") for k in CSV_FIELDS})


def measure(args):
    """Run every stage of the benchmark; the BenchRun that write_report renders."""
    t_start = time.perf_counter()
    run = BenchRun(machine=[], load0=os.getloadavg())
    nbl_status = ensure_numbalsoda()
    log("numbalsoda:", nbl_status)
    run.machine = machine_info()
    run.G = G = Gearcore()
    run.refs, run.refs_exact, run.refs_13 = compute_references(G)
    peers = compile_peers(nbl_status)
    run.nbl_status, run.jit_rk4, run.jit_lsoda = peers.nbl_status, peers.jit_rk4, peers.jit_lsoda
    run.xval = cross_validate(args, peers)
    cpp_rows, run.cpp_md, run.cpp_err = run_cpp_binary(args)
    run.gc_py = time_gearcore_py(G, run.refs, cpp_rows)
    run.rk4 = time_rk4(peers, run.refs)
    run.lsn = time_lsoda_numba(peers, run.refs)
    run.sp = time_scipy(args, peers, run.refs)
    run.cpp_rows, run.sweep_retry = retry_sweep(args, cpp_rows)
    run.cpp_point = {r["point"]: r for r in run.cpp_rows if r["section"] == "point"}
    run.sweep_rows = [r for r in run.cpp_rows if r["section"] == "sweep"]
    run.repro = run_reproduce(args)
    log("sweep memory ...")
    run.sweep_rtol = min((run.gc_py[p].get("rtol", 1e-8) for p in POINTS), default=1e-8)
    run.mem = sweep_memory(args.threads, run.sweep_rtol)
    run.total = time.perf_counter() - t_start
    run.load1 = os.getloadavg()
    return run


GENERATED_MARKER = "<!-- bench/run_bench.py (make bench) writes everything below this line; the notes above it are kept -->"


def with_kept_notes(generated: str, out: Path) -> str:
    """The report to write to ``out``: where ``out`` holds notes above GENERATED_MARKER (the speed
    work's hand-written record), those are kept and this run's report replaces what follows the
    marker, its headings one level down; otherwise the report alone."""
    old = out.read_text() if out.exists() else ""
    if GENERATED_MARKER not in old:
        return generated
    lines = generated.splitlines()
    body = ["#" + ln if ln.startswith("#") else ln for ln in lines[1:]]   # lines[0]: the report's own title
    return old[:old.index(GENERATED_MARKER)] + GENERATED_MARKER + "\n\n## `make bench`\n" + "\n".join(body) + "\n"


def main(argv=None):
    args = parse_args(argv)
    csv_path = Path(args.csv) if args.csv else Path(args.out).with_suffix(".csv")
    warnings.simplefilter("ignore")
    run = measure(args)
    rep = Report()
    write_report(rep, args, run)
    from gearcore.io_atomic import write_text_atomic

    write_text_atomic(args.out, with_kept_notes(rep.md.getvalue(), Path(args.out)))
    write_csv(csv_path, rep.rows)
    log(f"wrote {args.out} and {csv_path} in {run.total:.0f} s")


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


def md_table(header, rows):
    """A markdown table and the blank line after it, as lines."""
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows] + [""])


def header_lines(run):
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    lines = ["# gearcore benchmarks", "",
             f"Generated by `bench/run_bench.py` (`make bench`) on {now}, in {run.total:.0f} s. Every figure below was "
             "measured in this one run on this machine, side by side. Times are wall-clock medians of >= 3 runs "
             "(>= 0.3 s) for gearcore and the compiled peers, one run for the scipy peers; JIT compilation is excluded "
             f"(numba compilation or cache load, measured separately: RK4 {run.jit_rk4:.1f} s, LSODA driver "
             f"{run.jit_lsoda:.1f} s)."]
    if CPU_WALL:
        cw = statistics.median(CPU_WALL)
        lines += ["", f"Contention check: over the timed single-threaded runs, process CPU time / wall time has median "
                  f"{cw:.2f} (min {min(CPU_WALL):.2f})" + (" — close to 1, so the runs had a core to themselves."
                                                           if cw > 0.9 else
                                                           " — another process competed for the cores during this "
                                                           "run, so absolute times are inflated; the ratios, "
                                                           "measured side by side, are less affected.")]
    return lines + [""]


def machine_lines(run):
    l0, l1 = run.load0, run.load1
    return ["## Machine", ""] + md_table(["", ""], run.machine + [(
        "load average (1, 5, 15 min) at start / end",
        f"{l0[0]:.2f} {l0[1]:.2f} {l0[2]:.2f} / {l1[0]:.2f} {l1[1]:.2f} {l1[2]:.2f}")])


def cpp_per_point(run):
    """The C++ binary's result per point as the peers' dicts (None where it did not run or failed)."""
    def cpp_for(p):
        r = run.cpp_point.get(f"{p[0]:g} rpm / {p[1]:g} N m / n {p[2]:g}")
        if not r or r.get("ok") != "1":
            return None
        return dict(time=float(r["time_s"]), setting=f"rtol {float(r['rtol']):.0e}", err=float(r["df_rel_err"]),
                    df=float(r["df"]), steps=int(float(r["steps"])), rhs=int(float(r["rhs_evals"])))
    return {p: cpp_for(p) for p in POINTS}


def speed_ratios(run, cpp):
    """Per point: fastest scipy / compiled peer over gearcore (Python API, C++ binary)."""
    ratios_scipy, ratios_comp, ratios_scipy_cpp, ratios_comp_cpp = [], [], [], []
    for p in POINTS:
        g = run.gc_py[p]["time"]
        sc = [run.sp[m][p]["time"] for m in run.sp if p in run.sp[m]]
        co = [d[p]["time"] for d in (run.rk4, run.lsn) if p in d and d[p]["time"] == d[p]["time"]]
        if sc and g == g:
            ratios_scipy.append(min(sc) / g)
        if co and g == g:
            ratios_comp.append(min(co) / g)
        if cpp[p]:
            if sc:
                ratios_scipy_cpp.append(min(sc) / cpp[p]["time"])
            if co:
                ratios_comp_cpp.append(min(co) / cpp[p]["time"])
    return ratios_scipy, ratios_comp, ratios_scipy_cpp, ratios_comp_cpp


def ratio_target(name, ratios, digits, goal):
    per_point = ", ".join(f"{x:.{digits}f}x" for x in ratios)
    return target_line(name, f"min {min(ratios):.{digits}f}x (per point: {per_point})", min(ratios) >= goal)


def sweep_target(args, run):
    eff = util = None
    for r in run.sweep_rows:
        if r["solver"].endswith(f"threads {args.threads}") and args.threads > 1:
            eff = float(r["extra"]) if r["extra"] not in ("", "nan") else None
            util = float(r["cpu_utilisation"]) if r.get("cpu_utilisation") else None
    eff_txt = "not measured"
    if eff is not None:
        eff_txt = f"{100 * eff:.1f} %"
        if util is not None:
            eff_txt += f" (CPU time / (p x wall) {100 * util:.0f} %" + (
                ": another process held a core, so this figure measures the machine, not gearcore)" if util < 0.9
                else ")")
    return target_line(f"300-speed C++ sweep: parallel efficiency >= 85 % on {args.threads} cores", eff_txt,
                       (eff >= 0.85) if eff is not None else None)


def target_lines(args, run, cpp):
    ratios_scipy, ratios_comp, ratios_scipy_cpp, ratios_comp_cpp = speed_ratios(run, cpp)
    mem, repro = run.mem, run.repro
    mem_mb = None
    if "maxrss_kb" in mem.get("sweep", {}) and "maxrss_kb" in mem.get("baseline", {}):
        mem_mb = (mem["sweep"]["maxrss_kb"] - mem["baseline"]["maxrss_kb"]) / 1024.0
    tl = []
    if ratios_scipy:
        tl.append(ratio_target("gearcore (Python API) >= 100x faster than the scipy peer (faster of DOP853/LSODA) "
                               "at every point", ratios_scipy, 1, 100))
    if ratios_scipy_cpp:
        tl.append(ratio_target("the same, gearcore C++ binary", ratios_scipy_cpp, 1, 100))
    if ratios_comp:
        tl.append(ratio_target("gearcore (Python API) >= 3x faster than the best compiled peer at every point",
                               ratios_comp, 2, 3))
    if ratios_comp_cpp:
        tl.append(ratio_target("the same, gearcore C++ binary", ratios_comp_cpp, 2, 3))
    tl.append(sweep_target(args, run))
    rt = repro.get("time")
    tl.append(target_line("`gearcore reproduce` (the full study) < 60 s",
                          repro["status"] if (rt is None or rt == float("inf")) else f"{rt:.1f} s ({repro['status']})",
                          None if rt is None else (rt < 60 and repro["status"] == "ok")))
    tl.append(target_line("300-point sweep peak memory beyond the interpreter < 200 MB",
                          f"{mem_mb:.1f} MB" if mem_mb is not None else "not measured",
                          None if mem_mb is None else mem_mb < 200))
    return ["## Targets", ""] + md_table(["target", "measured", "verdict"], tl)


POINT_COLUMNS = ["gearcore Python API", "gearcore C++", "scipy DOP853", "scipy LSODA", "RK4 numba", "LSODA numbalsoda"]


def point_data(run, cpp):
    """Per-point result dicts in the order of POINT_COLUMNS."""
    return [run.gc_py, cpp, run.sp["DOP853"], run.sp["LSODA"], run.rk4, run.lsn]


def time_cell(d, p):
    v = d.get(p) if d else None
    if not v or v.get("time") is None:
        return "n/a"
    t = v["time"]
    ts = (f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s") if t == t else "n/a"
    if v.get("extrapolated"):
        ts += " (extrapolated)"
    e = v.get("err", float("nan"))
    return f"{ts} ({v['setting']}, err {e:.1e})"


def ratio_rows(run, cpp, data):
    rows = []
    for p in POINTS:
        g, c = run.gc_py[p]["time"], (cpp[p]["time"] if cpp[p] else float("nan"))
        row = [point_label(p), f"{c / g:.2f}" if c == c else "n/a"]
        for d in data[2:]:
            v = d.get(p) if d else None
            if v and v.get("time") == v.get("time") and v.get("time") is not None:
                row.append(f"{v['time'] / g:.1f} / {v['time'] / c:.1f}" if c == c else f"{v['time'] / g:.1f}")
            else:
                row.append("n/a")
        rows.append(row)
    return rows


def time_per_point_lines(run, cpp):
    cols, data = POINT_COLUMNS, point_data(run, cpp)
    lines = ["## Time per point at matched accuracy (DF error <= 1e-6 relative)", "",
             f"DF error: relative to gearcore's converged reference (rtol {REF_RTOL:g}, atol {REF_ATOL:g}). Each cell: "
             "time per point, then the setting used and the DF error reached. Setting = fastest rung of a ladder "
             "whose DF error, and the next tighter rung's, are <= 1e-6 (atol = rtol/100 throughout; RK4: steps per "
             "undamped natural period T_n = 2 pi / wn).", ""]
    lines += md_table(["point"] + cols, [[point_label(p)] + [time_cell(d, p) for d in data] for p in POINTS])
    lines += ["Ratios peer time / gearcore time (> 1: gearcore faster):", ""]
    lines += md_table(["point", "C++ / Python API"] + [f"{n} (vs Python API / vs C++)" for n in cols[2:]],
                      ratio_rows(run, cpp, data))
    if not run.nbl_status:
        lines += ["LSODA with a compiled RHS: `pip install numbalsoda` failed on this machine, so that peer is missing.",
                  ""]
    work = [[point_label(p)] + [f"{v.get('steps', '-')} / {v.get('rhs', '-')}" if v and "rhs" in v else "n/a"
                                for v in ((d or {}).get(p) for d in data)] for p in POINTS]
    return lines + ["Work at the chosen settings (steps / RHS evaluations):", ""] + md_table(["point"] + cols, work)


def point_csv_rows(run, cpp):
    rows = []
    for name, d in zip(POINT_COLUMNS, point_data(run, cpp)):
        for p in POINTS:
            v = (d or {}).get(p)
            g = run.gc_py[p]["time"]
            if v and v.get("time") is not None:
                rows.append(dict(section="point", point=point_label(p), solver=name, setting=v.get("setting", ""),
                                 time_s=v["time"], df=v.get("df", ""), df_ref=run.refs[p], df_rel_err=v.get("err", ""),
                                 steps=v.get("steps", ""), rhs_evals=v.get("rhs", ""),
                                 ratio_to_gearcore=v["time"] / g if g == g else "",
                                 note="extrapolated" if v.get("extrapolated") else ""))
    return rows


def cross_validation_lines(run):
    exact = run.G.exact_key
    refs, refs_exact = run.refs, run.refs_exact
    lines = ["## Cross-validation: peers at tight settings against gearcore", "",
             f"gearcore's reference: rtol {REF_RTOL:g}, atol {REF_ATOL:g}, the preset as shipped. Its own convergence: "
             "change to rtol 1e-13, atol 1e-15 in the third column."
             + (" gearcore continues the damping product h(|v|) sign(v) linearly below "
                "`contact.rate_regularization_m_per_s` (1e-5 m/s by default); the peers implement the exact law, so "
                "the fourth column gives gearcore with that key set to 0 (the exact law), and the peers' deviations "
                "are given against both." if exact else ""), ""]
    hdr = ["point", "gearcore ref DF", "ref change at 1e-13"]
    if exact:
        hdr += ["gearcore exact law DF", "regularisation effect"]
    names = list(next(iter(run.xval.values())).keys()) if run.xval else []
    hdr += [f"{n}: DF (dev. vs ref" + (" / vs exact)" if exact else ")") for n in names]
    rows = []
    for p in POINTS:
        row = [point_label(p), f"{refs[p]:.10f}", f"{run.refs_13[p] / refs[p] - 1:.1e}"]
        if exact:
            row += [f"{refs_exact[p]:.10f}", f"{refs_exact[p] / refs[p] - 1:.1e}"]
        for n in names:
            v = run.xval[p][n]
            s = f"{v:.10f} ({v / refs[p] - 1:+.1e}" + (f" / {v / refs_exact[p] - 1:+.1e})" if exact else ")")
            row.append(s if v == v else "n/a (timed out)")
        rows.append(row)
    return lines + md_table(hdr, rows)


def cross_validation_csv_rows(run):
    exact = run.G.exact_key
    names = list(next(iter(run.xval.values())).keys()) if run.xval else []
    return [dict(section="cross_validation", point=point_label(p), solver=n, df=run.xval[p][n], df_ref=run.refs[p],
                 df_rel_err=rel_err(run.xval[p][n], run.refs[p]),
                 note=f"vs exact law: {rel_err(run.xval[p][n], run.refs_exact[p]):.2e}" if exact else "")
            for p in POINTS for n in names]


def ladder_lines(args, run):
    lines = ["### Tuning ladders (DF error per setting; the chosen rung in bold)", ""]
    gc_name = ("gearcore (rtol; ladder walked by the C++ binary with single runs, C++ times; the Python API "
               "runs at the binary's pick)" if any((run.gc_py.get(p) or {}).get("picked_by") for p in POINTS)
               else "gearcore Python API (rtol)")
    for name, d, fmt_set in ((gc_name, run.gc_py, lambda s: f"{s:.0e}"),
                             ("RK4 numba (steps per T_n)", run.rk4, lambda s: f"{s}"),
                             ("LSODA numbalsoda (rtol)", run.lsn, lambda s: f"{s:.0e}"),
                             ("scipy DOP853 (rtol)", run.sp["DOP853"], lambda s: f"{s:.0e}"),
                             ("scipy LSODA (rtol)", run.sp["LSODA"], lambda s: f"{s:.0e}")):
        if not d or not any("ladder" in (d.get(p) or {}) for p in POINTS):
            continue
        lines += [f"{name}:", ""]
        for p in POINTS:
            v = d.get(p) or {}
            if "ladder" not in v:
                continue
            items = []
            for s, e, t in v["ladder"]:
                txt = f"{fmt_set(s)}: {e:.1e} ({t * 1e3:.0f} ms)"
                items.append(f"**{txt}**" if v.get("setting", "").endswith(fmt_set(s)) else txt)
            lines.append(f"- {point_label(p)}: " + ", ".join(items))
        lines.append("")
    if not args.tune_scipy and not args.skip_scipy:
        lines += ["scipy peers: run once at the rungs stored in `SCIPY_RTOL` (found with `run_bench.py --tune-scipy`, "
                  "same rule) and verified above; a failing verification moves one rung tighter.", ""]
    return lines


def sweep_retry_lines(args, sweep_retry):
    if "error" in sweep_retry:
        return [f"(A second sweep, run because the first parallel sweep did not get all cores, failed: "
                f"{sweep_retry['error']})"]
    lines = [f"The first {args.threads}-thread sweep got {100 * (sweep_retry['first_util'] or 0):.0f} % of "
             f"{args.threads} cores (another process was running), so the sweep was measured once more at the end "
             f"(load average then {sweep_retry['load'][0]:.2f}): {100 * (sweep_retry['util'] or 0):.0f} % of the "
             f"cores; the {'second' if sweep_retry.get('used') else 'first'} measurement is used above and in "
             "the targets. The second one:", ""]
    return lines + [line.replace("### ", "### C++ (second run): ") for line in sweep_retry["md"].splitlines()
                    if not (line.startswith("## ") or line.startswith("Reference DF"))]


def cpp_lines(args, run):
    lines = ["## gearcore C++ binary (bench/gearcore_bench)", ""]
    if run.cpp_err:
        return lines + [f"Not run: {run.cpp_err}", ""]
    if not run.cpp_md:
        return lines
    lines += ["`gearcore_bench --tune --compare --sweep 300 --sweep-threads 1," + str(args.threads) + "`:", ""]
    lines += [line.replace("### ", "### C++: ") for line in run.cpp_md.splitlines() if not line.startswith("## ")]
    if run.sweep_retry:
        lines += sweep_retry_lines(args, run.sweep_retry)
    return lines


def cpp_csv_rows(run):
    if run.cpp_err or not run.cpp_md:
        return []
    return [dict(section="cpp_" + r["section"], point=r["point"], solver=r["solver"],
                 setting=f"rtol {float(r['rtol']):.0e}" if r["rtol"] else "", time_s=r["time_s"], df=r["df"],
                 df_ref=r["df_ref"], df_rel_err=r["df_rel_err"], steps=r["steps"], rhs_evals=r["rhs_evals"],
                 note=(f"{r['extra_key']} {r['extra']}" if r.get("extra_key") else "")) for r in run.cpp_rows]


def reproduce_lines(run):
    repro = run.repro
    if repro.get("time") is None:
        text = "not available yet (`gearcore reproduce --help` fails" + (
            ": " + repro["detail"][0] if repro.get("detail") else "") + ")."
    else:
        text = f"`gearcore reproduce --out <tmpdir>`: {repro['time']:.1f} s, {repro['status']}."
    return ["## `gearcore reproduce`", "", text, ""]


def memory_lines(args, run):
    b, s = run.mem.get("baseline", {}), run.mem.get("sweep", {})
    if "maxrss_kb" in b and "maxrss_kb" in s:
        text = (f"Subprocess running `gearcore._core.simulate_many` over 300 speeds (50..3000 rpm, 5000 N m, rtol "
                f"{run.sweep_rtol:.0e}, {args.threads} threads, all 300 results kept): max RSS "
                f"{s['maxrss_kb'] / 1024:.1f} MB; baseline subprocess that only imports gearcore and loads the "
                f"model: {b['maxrss_kb'] / 1024:.1f} MB; **peak beyond the interpreter: "
                f"{(s['maxrss_kb'] - b['maxrss_kb']) / 1024:.1f} MB**. "
                f"The sweep took {s['wall_s']:.1f} s there ({s['failed']} failed points).")
    else:
        text = f"not measured: {b.get('error', '')} {s.get('error', '')}"
    return ["## Peak memory of a 300-point sweep", "", text, ""]


def reproduce_memory_csv_rows(run):
    rows = [dict(section="reproduce", solver="gearcore reproduce", time_s=run.repro.get("time") or "",
                 note=run.repro["status"])]
    b, s = run.mem.get("baseline", {}), run.mem.get("sweep", {})
    if "maxrss_kb" in b and "maxrss_kb" in s:
        rows.append(dict(section="sweep_memory", solver="gearcore._core.simulate_many", time_s=s["wall_s"],
                         note=f"peak RSS beyond baseline MB {(s['maxrss_kb'] - b['maxrss_kb']) / 1024:.1f}"))
    return rows


def write_report(rep, args, run):
    """Render run into rep: the markdown report section by section, and the CSV rows."""
    cpp = cpp_per_point(run)
    for lines in (header_lines(run), machine_lines(run), target_lines(args, run, cpp),
                  time_per_point_lines(run, cpp), cross_validation_lines(run), ladder_lines(args, run),
                  cpp_lines(args, run), reproduce_lines(run), memory_lines(args, run)):
        for line in lines:
            rep.w(line)
    rep.rows += (point_csv_rows(run, cpp) + cross_validation_csv_rows(run) + cpp_csv_rows(run)
                 + reproduce_memory_csv_rows(run))


if __name__ == "__main__":
    main()
