#!/usr/bin/env python3
"""Compaction against YADE: the same loose packing (our `pack`)
compacted isotropically, frictionless, to P R / k_n = 4e-5 by our `compact --stop-at-jamming` and by
YADE's PeriTriaxController (bench/yade/compact_yade.py, units mapped so k_n = 1 in both).

Writes bench/results/yade_compaction.csv (one row per code and seed) and prints a table with the
speed ratio YADE / ours (wall and CPU time of the whole process; run_s is the wall time of the
compaction alone, without start-up and I/O). Final-state quality is measured the same way for both
from the final contact forces: phi, Z, Z without rattlers (< 4 force-bearing contacts, recursively),
p / P, and the force imbalance, as YADE defines it (mean |resultant| / mean contact force) and as our
engine's criterion (max |resultant| / mean contact force).

Usage: yade_compare.py --bin BUILD/bin [--n 200] [--seeds 1] [--quick] [--out CSV] [--keep DIR [--reuse]]
Environment: GRANULAR_YADE_N overrides --n. The `make bench` default is N = 200 (--quick: 100): at
N = 1000 (the table of docs/performance.md, GRANULAR_YADE_N=1000 GRANULAR_YADE_SEEDS=3
bench/yade_compare.sh build/bin) YADE takes a few CPU-minutes per packing, too long for a routine bench.
"""
import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "yade"))
import rattlers  # noqa: E402  (the rule the YADE twins use too)
LOADED_MIN = 1e-12  # contact forces below this (k_n R units) are round-off, not load


REUSE = False  # --reuse: take a finished run's files from the work folder instead of running it again


def gnu_time(cmd, log, env=None, product=None):
    """Run cmd under /usr/bin/time -v; return (returncode, wall s, user+sys s, peak RSS MiB)."""
    tfile = log.with_suffix(".time")
    if REUSE and product is not None and product.exists() and tfile.exists() and "Exit status: 0" in tfile.read_text():
        print(f"  (reusing {product})", flush=True)
        rc = 0
    else:
        with open(log, "w") as fh:
            rc = subprocess.call(["/usr/bin/time", "-v", "-o", str(tfile)] + [str(c) for c in cmd],
                                 stdout=fh, stderr=subprocess.STDOUT, env=env)
    t = tfile.read_text()

    def field(name):
        m = re.search(re.escape(name) + r":\s*(\S+)", t)
        return m.group(1) if m else None

    wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss)")
    parts = [float(x) for x in wall.split(":")]
    wall_s = sum(p * 60 ** (len(parts) - 1 - k) for k, p in enumerate(parts))
    cpu = float(field("User time (seconds)")) + float(field("System time (seconds)"))
    rss = float(field("Maximum resident set size (kbytes)")) / 1024.0
    return rc, wall_s, cpu, rss


def measure_h5(path):
    """Final-state measures of one of our state files, computed like compact_yade.py does."""
    import h5py
    with h5py.File(path, "r") as f:
        tr = f["particles/trajectory"]
        x = np.asarray(tr["position/value"][-1])
        rad = np.asarray(tr["radius"][...])
        H = np.asarray(tr["box/edges/value"][-1])  # rows = cell vectors
        c = f["connectivity/contacts"]
        off = np.asarray(c["offset"][...])
        a, b = off[-2], off[-1]
        i = np.asarray(c["i"][a:b])
        j = np.asarray(c["j"][a:b])
        sh = np.asarray(c["shift"][a:b], dtype=float)
        fn = np.asarray(c["normal_force"][a:b])
        params = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in f["parameters"].attrs.items()}
    n, dim = x.shape
    vol = abs(np.linalg.det(H))
    phi = np.sum(4.0 / 3.0 * np.pi * rad ** 3) / vol
    l = x[j] + sh @ H - x[i]
    dist = np.linalg.norm(l, axis=1)
    nrm = l / dist[:, None]
    loaded = fn > LOADED_MIN
    res = np.zeros_like(x)
    fvec = fn[:, None] * nrm  # force on j
    np.add.at(res, j, fvec)
    np.add.at(res, i, -fvec)
    stress = (fvec[:, :, None] * l[:, None, :]).sum(axis=0) / vol
    z, z_nonrattler, n_rattlers = rattlers.coordination(np.stack([i[loaded], j[loaded]], axis=1), n, dim)
    mean_f = float(fn[loaded].mean()) if loaded.any() else float("nan")
    overlap = rad[i] + rad[j] - dist
    return {
        "n": n,
        "phi": float(phi),
        "pressure": float(np.trace(stress) / dim),
        "contacts": int(loaded.sum()),
        "z": z,
        "z_nonrattler": z_nonrattler,
        "rattlers": n_rattlers,
        "mean_overlap": float(overlap[loaded].mean()) if loaded.any() else 0.0,
        "unbalanced_mean": float(np.linalg.norm(res, axis=1).mean() / mean_f),
        "unbalanced_max": float(np.linalg.norm(res, axis=1).max() / mean_f),
        "params": params,
    }


COLUMNS = ["code", "n", "seed", "threads", "blas_threads", "converged", "wall_s", "cpu_s", "run_s", "peak_rss_mib", "steps",
           "phi", "p_over_P", "z", "z_nonrattler", "rattlers", "mean_overlap", "unbalanced_mean",
           "unbalanced_max", "inertial_max", "solver", "tolerance", "git"]


def run_ours(bin_dir, loose, work, seed, P, solver, blas):
    """blas: OpenBLAS threads ("1", or "default": the environment as it is, OpenBLAS then starts one
    thread per core). CHOLMOD's supernodal factorisation calls BLAS; see docs/performance.md."""
    tag = f"{seed}-blas{blas}"
    out = work / f"ours-{tag}.h5"
    env = dict(os.environ)
    if blas != "default":
        env["OPENBLAS_NUM_THREADS"] = blas
        env["OMP_NUM_THREADS"] = blas
    cmd = [bin_dir / "compact", loose, "--phi", "0.70", "--stop-at-jamming", "--pressure", P,
           "--solver", solver, "--threads", "1", "--out", out, "--force"]
    rc, wall, cpu, rss = gnu_time(cmd, work / f"ours-{tag}.log", env, product=out)
    if rc != 0:
        print((work / f"ours-{tag}.log").read_text()[-2000:], file=sys.stderr)
        return None
    m = measure_h5(out)
    return {"code": "ours", "seed": seed, "threads": 1, "blas_threads": blas, "converged": int(m["params"].get("converged", "0") == "1"),
            "wall_s": wall, "cpu_s": cpu, "peak_rss_mib": rss, "steps": int(m["params"]["increments"]),
            "p_over_P": m["pressure"] / P, "inertial_max": 0.0, "solver": solver, "tolerance": 1e-6,
            "run_s": float(m["params"]["seconds"]),
            **{k: m[k] for k in ("n", "phi", "z", "z_nonrattler", "rattlers", "mean_overlap",
                                 "unbalanced_mean", "unbalanced_max")}}


def run_yade(loose, work, seed, P, threads, unbalanced):
    js = work / f"yade-{seed}-j{threads}.json"
    cmd = ["yade", "-n", "-x", f"-j{threads}", HERE / "yade" / "compact_yade.py", "--in", loose,
           "--pressure", P, "--unbalanced", unbalanced, "--out", js]
    rc, wall, cpu, rss = gnu_time(cmd, work / f"yade-{seed}-j{threads}.log", product=js)
    if rc != 0 or not js.exists():
        print((work / f"yade-{seed}-j{threads}.log").read_text()[-2000:], file=sys.stderr)
        return None
    y = json.loads(js.read_text())
    # Wall/CPU of the whole process (YADE start-up ~2 s included, as for ours); the script's own
    # timing of the run alone is in the JSON (wall_s there).
    return {"code": "yade", "seed": seed, "threads": threads, "blas_threads": "", "converged": int(y["converged"]),
            "wall_s": wall, "cpu_s": cpu, "peak_rss_mib": rss, "steps": y["steps"],
            "p_over_P": y["p_over_P"], "inertial_max": y["inertial_max"], "solver": "DEM",
            "tolerance": unbalanced, "run_s": y["wall_s"],
            **{k: y[k] for k in ("n", "phi", "z", "z_nonrattler", "rattlers", "mean_overlap",
                                 "unbalanced_mean", "unbalanced_max")}}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--pressure", type=float, default=4e-5)
    ap.add_argument("--solver", default="cholmod")
    ap.add_argument("--yade-threads", default="1", help="comma list, e.g. 1,2")
    ap.add_argument("--ours-blas", default="1", help="OpenBLAS threads of ours, comma list: 1, default")
    ap.add_argument("--yade-unbalanced", type=float, default=1e-4)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "yade_compaction.csv"))
    ap.add_argument("--keep", default=None, help="keep the work files in this folder")
    ap.add_argument("--reuse", action="store_true", help="with --keep: reuse finished runs found there")
    a = ap.parse_args()
    global REUSE
    REUSE = a.reuse
    n = int(os.environ.get("GRANULAR_YADE_N", 100 if a.quick else a.n))
    bin_dir = Path(a.bin).resolve()
    if shutil.which("yade") is None:
        sys.exit("yade_compare: `yade` not found (scripts/install-deps.sh bench installs it)")
    work = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="yade-compare-"))
    work.mkdir(parents=True, exist_ok=True)
    git = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    rows = []
    for seed in range(1, a.seeds + 1):
        loose = work / f"loose-{seed}.h5"
        if not (a.reuse and loose.exists()):
            subprocess.check_call([bin_dir / "pack", "--dim", "3", "--n", str(n), "--phi", "0.30", "--seed",
                                   str(seed), "--out", loose, "--force", "--log-level", "warn"])
        for blas in a.ours_blas.split(","):
            print(f"yade_compare: N = {n}, seed {seed}: ours (BLAS threads {blas}) ...", flush=True)
            r = run_ours(bin_dir, loose, work, seed, a.pressure, a.solver, blas)
            if r:
                rows.append(r)
                print(f"  ours: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, phi {r['phi']:.4f}, "
                      f"Z' {r['z_nonrattler']:.3f}", flush=True)
        for th in [int(t) for t in a.yade_threads.split(",")]:
            print(f"yade_compare: N = {n}, seed {seed}: YADE -j{th} ...", flush=True)
            y = run_yade(loose, work, seed, a.pressure, th, a.yade_unbalanced)
            if y:
                rows.append(y)
                print(f"  yade: {y['wall_s']:.1f} s wall, {y['cpu_s']:.1f} s CPU, {y['steps']} steps, "
                      f"phi {y['phi']:.4f}, Z' {y['z_nonrattler']:.3f}", flush=True)
    for r in rows:
        r["git"] = git
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    # Table.
    hdr = f"{'code':6} {'thr':>3} {'blas':>7} {'seed':>4} {'N':>6} {'wall s':>8} {'CPU s':>8} {'RSS MiB':>8} {'steps':>8} " \
          f"{'phi':>7} {'p/P':>7} {'Z':>6} {'Z nr':>6} {'ratt':>5} {'unbal mean':>10} {'unbal max':>10} {'I max':>8}"
    print(hdr)
    for r in rows:
        print(f"{r['code']:6} {r['threads']:>3} {r['blas_threads']:>7} {r['seed']:>4} {r['n']:>6} {r['wall_s']:8.1f} {r['cpu_s']:8.1f} "
              f"{r['peak_rss_mib']:8.1f} {r['steps']:>8} {r['phi']:7.4f} {r['p_over_P']:7.4f} {r['z']:6.3f} "
              f"{r['z_nonrattler']:6.3f} {r['rattlers']:>5} {r['unbalanced_mean']:10.2e} {r['unbalanced_max']:10.2e} "
              f"{r['inertial_max']:8.1e}")
    for seed in range(1, a.seeds + 1):
        for o in [r for r in rows if r["code"] == "ours" and r["seed"] == seed]:
            for y in [r for r in rows if r["code"] == "yade" and r["seed"] == seed]:
                print(f"speed ratio YADE -j{y['threads']} / ours (BLAS {o['blas_threads']}, seed {seed}): "
                      f"wall {y['wall_s'] / o['wall_s']:.2f}x, CPU {y['cpu_s'] / o['cpu_s']:.2f}x  (goal: >= 20x)")
    print(f"-> {out}")


if __name__ == "__main__":
    main()
