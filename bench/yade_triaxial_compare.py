#!/usr/bin/python3
"""Triaxial test against YADE on one packing: one packing jammed frictionless at
P by our `compact --stop-at-jamming` (so that neither code starts with tangential forces), then the
triaxial test with Coulomb friction mu at lateral stress P to --strain axial strain, by our `deform`
(quasi-static: every increment in equilibrium to --tolerance) at several strain increments, and by
YADE (bench/yade/triaxial_yade.py: PeriTriaxController, dynamic, at inertial numbers --inertial).

Accuracy is measured the same way for every run, ours and YADE's: the RMS (and max) difference of the
stress-ratio and dilatancy curves from our finest-increment run (the first of --increments), on 201
points of the axial strain. YADE's stress ratio is (sigma_zz - (sigma_xx + sigma_yy) / 2) / p, ours
(sigma_1 - sigma_3) / p: the same while the lateral stresses are equal (ours to 1e-6, YADE's within
1.6 %). Speed is CPU time (user + sys of the whole process, /usr/bin/time -v), one thread each.

Writes bench/results/yade_triaxial.csv (one row per run) and yade_triaxial.png (the curves of both
codes overlaid, and CPU time against error), and prints the speed ratio at equal or better accuracy.

Usage: yade_triaxial_compare.py --bin BUILD/bin [--n 200] [--seed 1] [--strain 0.1]
        [--increments 1e-4,1e-3,1e-2] [--inertial 1e-3,1e-4] [--keep DIR [--reuse]] [--out CSV]
Environment: GRANULAR_YADE_N overrides --n (docs/performance.md's table is N = 1000; `make bench`
runs N = 200).
With --reuse, a run whose product is in --keep with its timing sidecar (*.time for a run made here,
or *.cpu.json {"cpu_s", "wall_s", "note"} for a run measured elsewhere, e.g. by
bench/deform_tradeoff.py) is taken as it is.
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
import yade_compare  # noqa: E402  (gnu_time, the same timing as the compaction comparison)

# The cell's "mass" of PeriTriaxController's dynamic control (units of stress x time^2 per strain).
# YADE's default, the particles' total mass (4189 at 1000 spheres), lets the lateral stress swing
# between 0 and 3.3 P under compression at I = 1e-3: the cell's response time, sqrt(M / C) with the
# packing's lateral stiffness C ~ 0.3 k_n / R, is ~120 time units, while the axial strain changes the
# stress by ~P every ~30. Measured at 1000 spheres, I = 1e-3, over 1 % (p / P and lateral / P after
# the first 0.2 %): mass 640: lateral 0.45-1.54 P; 160: 0.87-1.15; 40: 0.91-1.02; 10: 0.994-1.008.
CELL_MASS = 10.0
LEGACY_STRESS_TOLERANCE = 1e-6  # runs at a stress tolerance of 1e-6 keep names without it (INC:TOL)


def default_stress_tolerance(tol):
    """deform's default --stress-tolerance for a force tolerance (DeformOptions::stress_tolerance_used)."""
    return max(1e-6, tol / 10)


def add_job_arguments(ap, n):
    """The options of the triaxial job both comparisons share (this script and yade_triaxial_ensemble.py)."""
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--n", type=int, default=n)
    ap.add_argument("--strain", type=float, default=0.10)
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--pressure", type=float, default=4e-5)
    ap.add_argument("--cell-mass", type=float, default=CELL_MASS)
    ap.add_argument("--keep", default=None, help="keep the work files in this folder")
    ap.add_argument("--reuse", action="store_true", help="with --keep: reuse finished runs found there")


def parse_setting(item, tolerance, stress_tolerance=None):
    """(increment, tolerance, stress tolerance) of one of our settings, INC[:TOL[:STRESS_TOL]]: the
    missing fields take `tolerance` and then `stress_tolerance`, else deform's default."""
    inc, tol, stol = (item.split(":") + ["", ""])[:3]
    tol = float(tol or tolerance)
    if stol:
        return float(inc), tol, float(stol)
    return float(inc), tol, stress_tolerance if stress_tolerance is not None else default_stress_tolerance(tol)


def prepare(bin_dir, work, n, seed, P, reuse):
    loose, dense = work / f"loose-{seed}.h5", work / f"dense-{seed}.h5"
    if not (reuse and dense.exists()):
        subprocess.check_call([bin_dir / "pack", "--dim", "3", "--n", str(n), "--phi", "0.30", "--seed", str(seed),
                               "--out", loose, "--force", "--log-level", "warn"])
        subprocess.check_call([bin_dir / "compact", loose, "--phi", "0.66", "--stop-at-jamming", "--pressure", str(P),
                               "--threads", "1", "--out", dense, "--force", "--log-level", "warn"])
    return dense


def timing(cmd, log, product, reuse, env=None):
    """(returncode, wall s, CPU s, peak RSS MiB, note) of cmd, or of its earlier run (--reuse)."""
    side = product.with_suffix(".cpu.json")
    if reuse and product.exists() and side.exists():
        t = json.loads(side.read_text())
        print(f"  (reusing {product}: {t.get('note', '')})", flush=True)
        return 0, t["wall_s"], t["cpu_s"], t.get("peak_rss_mib", float("nan")), t.get("note", "")
    yade_compare.REUSE = reuse
    rc, wall, cpu, rss = yade_compare.gnu_time(cmd, log, env=env, product=product)
    return rc, wall, cpu, rss, ""


def our_curves(path):
    import h5py
    with h5py.File(path, "r") as f:
        o = f["observables"]
        t = o["stress_ratio/time"][()]
        return dict(strain=t, ratio=o["stress_ratio/value"][()], ev=o["volumetric_strain/value"][()],
                    phi=o["solid_fraction/value"][()], z=o["coordination/value"][()],
                    z_nr=o["coordination_nonrattler/value"][()], conv=o["converged/value"][()])


def run_ours(bin_dir, dense, work, inc, tol, stol, a, env):
    # The stress tolerance is in the name and label only when it is not deform's default.
    extra = "" if stol == LEGACY_STRESS_TOLERANCE else f"-stol{stol:g}"
    name = f"ours-{inc:g}-tol{tol:g}{extra}"
    out = work / f"{name}.h5"
    cmd = [bin_dir / "deform", dense, "--mode", "triaxial", "--strain", a.strain, "--mu", a.mu, "--pressure",
           a.pressure, "--increment", inc, "--tolerance", tol, "--stress-tolerance", stol, "--threads", "1",
           "--log-level", "warn", "--out", out, "--force"]
    rc, wall, cpu, rss, note = timing(cmd, work / f"{name}.log", out, a.reuse, env)
    if rc != 0 or not out.exists():
        print(f"ours at {inc:g} failed (exit {rc}); see {work / f'{name}.log'}", file=sys.stderr)
        return None
    c = our_curves(out)
    label = f"Δε {inc:g} tol {tol:g}" + ("" if not extra else f" stress {stol:g}")
    return dict(code="ours", setting=label, increment=inc, tolerance=tol, stress_tolerance=stol, inertial=np.nan,
                wall_s=wall, cpu_s=cpu, peak_rss_mib=rss, steps=len(c["strain"]) - 1,
                nonconverged=int((c["conv"] == 0).sum()), note=note, curves=c)


def run_yade(dense, work, inertial, a):
    js = work / f"yade-I{inertial:g}.json"
    cmd = ["yade", "-n", "-x", "-j1", HERE / "yade" / "triaxial_yade.py", "--in", dense, "--mu", a.mu,
           "--strain", a.strain, "--pressure", a.pressure, "--inertial", inertial, "--mass", a.cell_mass,
           "--out", js]
    rc, wall, cpu, rss, note = timing(cmd, work / f"yade-I{inertial:g}.log", js, a.reuse)
    if rc != 0 or not js.exists():
        print((work / f"yade-I{inertial:g}.log").read_text()[-2000:], file=sys.stderr)
        return None
    y = json.loads(js.read_text())
    rows = y["rows"]
    phi0 = y["phi0"]
    c = dict(strain=np.array([r["strain"] for r in rows]), ratio=np.array([r["ratio"] for r in rows]),
             ev=np.array([r["ev"] for r in rows]), z=np.array([r["z"] for r in rows]),
             z_nr=np.array([r["z_nonrattler"] for r in rows]),
             lateral=np.array([r["lateral_over_P"] for r in rows]))
    c["phi"] = phi0 * np.exp(-c["ev"])
    return dict(code="yade", setting=f"I = {inertial:g}", increment=np.nan, tolerance=np.nan, inertial=inertial,
                wall_s=wall,
                cpu_s=cpu, peak_rss_mib=rss, steps=y["steps"], nonconverged=0, note=note, curves=c,
                unbalanced_median=float(np.median([r["unbalanced"] for r in rows])),
                lateral_min=float(np.min(c["lateral"][len(rows) // 50:])),
                lateral_max=float(np.max(c["lateral"][len(rows) // 50:])))


def errors(run, ref, x):
    """RMS and max difference of run's curves from ref's on x (both interpolated)."""
    out = {}
    for key in ("ratio", "ev"):
        a = np.interp(x, run["curves"]["strain"], run["curves"][key])
        b = np.interp(x, ref["curves"]["strain"], ref["curves"][key])
        out[f"err_{key}_rms"] = float(np.sqrt(np.mean((a - b) ** 2)))
        out[f"err_{key}_max"] = float(np.max(np.abs(a - b)))
        out[f"{key}_mean_diff"] = float(np.mean(a - b))
    return out


def cheapest_as_accurate(y, runs):
    """Our cheapest run at least as accurate as run y in both curves (RMS q/p and eps_v error against
    the reference; the reference itself, error 0, always qualifies)."""
    ok = [o for o in runs if o["code"] == "ours" and o["err_ratio_rms"] <= y["err_ratio_rms"]
          and o["err_ev_rms"] <= y["err_ev_rms"]]
    return min(ok, key=lambda o: o["cpu_s"])


COLUMNS = ["code", "setting", "n", "seed", "increment", "tolerance", "stress_tolerance", "inertial", "cpu_s", "wall_s", "peak_rss_mib", "steps",
           "nonconverged", "strain_reached", "phi0", "phi_end", "z_end", "z_nonrattler_end", "ratio_end", "ev_end",
           "err_ratio_rms", "err_ratio_max", "ratio_mean_diff", "err_ev_rms", "err_ev_max", "ev_mean_diff",
           "unbalanced_median", "lateral_min", "lateral_max", "note", "git"]


def plot(runs, path, n, mu, strain):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8))
    ours = [r for r in runs if r["code"] == "ours"]
    if len(ours) > 4:  # the curves of the reference and of our runs on the (CPU, q/p error) front only
        front, best = [], np.inf
        for r in sorted(ours[1:], key=lambda r: r["cpu_s"]):
            if r["err_ratio_rms"] < best:
                front.append(r)
                best = r["err_ratio_rms"]
        ours = [ours[0]] + sorted(front, key=lambda r: -r["cpu_s"])
    yade = [r for r in runs if r["code"] == "yade"]
    blues = plt.get_cmap("Blues")
    reds = plt.get_cmap("Reds")
    for k, r in enumerate(ours):
        c = r["curves"]
        col = "k" if k == 0 else blues(0.9 - 0.55 * k / max(len(ours) - 1, 1))
        lab = f"ours, {r['setting']} ({r['cpu_s']:.0f} s)"
        ax[0].plot(100 * c["strain"], c["ratio"], color=col, lw=1.4 if k == 0 else 0.9, label=lab)
        ax[1].plot(100 * c["strain"], c["ev"], color=col, lw=1.4 if k == 0 else 0.9, label=lab)
    for k, r in enumerate(yade):
        c = r["curves"]
        col = reds(0.9 - 0.5 * k / max(len(yade) - 1, 1))
        lab = f"YADE, I = {r['inertial']:g} ({r['cpu_s']:.0f} s)"
        ax[0].plot(100 * c["strain"], c["ratio"], color=col, lw=0.8, ls="--", label=lab)
        ax[1].plot(100 * c["strain"], c["ev"], color=col, lw=0.8, ls="--", label=lab)
    ax[0].set_ylabel("stress ratio (σ1 − σ3)/p")
    ax[0].set_title("ours: the reference and the runs on the speed/error front (right)", fontsize=8)
    ax[1].set_ylabel("volumetric strain ε_v = ln V/V0")
    for a_ in ax[:2]:
        a_.set_xlabel("axial strain ε_zz [%]")
        a_.grid(alpha=0.3)
        a_.legend(fontsize=7)
    for r in runs[1:]:
        mk = "o" if r["code"] == "ours" else "s"
        col = "tab:blue" if r["code"] == "ours" else "tab:red"
        ax[2].scatter(r["cpu_s"], r["err_ratio_rms"], marker=mk, color=col)
        ax[2].annotate(r["setting"], (r["cpu_s"], r["err_ratio_rms"]), fontsize=7,
                       xytext=(3, 3), textcoords="offset points")
    ax[2].axvline(runs[0]["cpu_s"], color="k", ls="-.", lw=0.8, label=f"our reference ({runs[0]['cpu_s']:.0f} s)")
    ax[2].scatter([], [], marker="o", color="tab:blue", label="ours")
    ax[2].scatter([], [], marker="s", color="tab:red", label="YADE")
    ax[2].set_xscale("log")
    ax[2].set_yscale("log")
    ax[2].set_xlabel("CPU time [s] (one thread)")
    ax[2].set_ylabel("RMS error of q/p against our reference")
    ax[2].grid(True, which="both", alpha=0.3)
    ax[2].legend(fontsize=7)
    fig.suptitle(f"Triaxial test, {n} spheres, μ = {mu:g}, σ_xx = σ_yy = P = 4e-5, to {100 * strain:g} %: "
                 "ours (quasi-static) against YADE (dynamic, PeriTriaxController)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_job_arguments(ap, n=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tolerance", type=float, default=1e-6)
    ap.add_argument("--increments", default="1e-4,3e-4,1e-3,1e-2",
                    help="ours, INC, INC:TOL or INC:TOL:STRESS_TOL (defaults --tolerance, --stress-tolerance); "
                         "the first is the reference")
    ap.add_argument("--stress-tolerance", type=float, default=None,
                    help="deform's --stress-tolerance (lateral stresses relative to P); default deform's, "
                         "max(1e-6, tolerance / 10)")
    ap.add_argument("--inertial", default="1e-3,1e-4", help="YADE's inertial numbers")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "yade_triaxial.csv"))
    a = ap.parse_args()
    n = int(os.environ.get("GRANULAR_YADE_N", a.n))
    bin_dir = Path(a.bin).resolve()
    if shutil.which("yade") is None:
        sys.exit("yade_triaxial_compare: `yade` not found (scripts/install-deps.sh bench installs it)")
    work = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="yade-triaxial-"))
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    git = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    dense = prepare(bin_dir, work, n, a.seed, a.pressure, a.reuse)
    runs = []
    for item in a.increments.split(","):
        inc, tol, stol = parse_setting(item, a.tolerance, a.stress_tolerance)
        print(f"yade_triaxial_compare: N = {n}: ours, increment {inc:g}, tolerance {tol:g}, stress tolerance {stol:g} ...",
              flush=True)
        r = run_ours(bin_dir, dense, work, inc, tol, stol, a, env)
        if r is None and not runs:
            sys.exit("yade_triaxial_compare: our reference run failed")
        if r:
            runs.append(r)
    for inertial in [float(s) for s in a.inertial.split(",")]:
        print(f"yade_triaxial_compare: N = {n}: YADE, I = {inertial:g} ...", flush=True)
        r = run_yade(dense, work, inertial, a)
        if r:
            runs.append(r)
    ref = runs[0]
    reach = min(r["curves"]["strain"][-1] for r in runs)
    x = np.linspace(0.0, reach, 201)
    for r in runs:
        c = r["curves"]
        r.update(n=n, seed=a.seed, git=git, strain_reached=float(c["strain"][-1]), phi0=float(c["phi"][0]),
                 phi_end=float(c["phi"][-1]), z_end=float(c["z"][-1]), z_nonrattler_end=float(c["z_nr"][-1]),
                 ratio_end=float(c["ratio"][-1]), ev_end=float(c["ev"][-1]), **errors(r, ref, x))
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in runs:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items() if k in COLUMNS})
    plot(runs, out.with_suffix(".png"), n, a.mu, a.strain)
    print(f"{'run':34} {'CPU s':>8} {'steps':>8} {'phi end':>8} {'Z end':>6} {'q/p end':>8} {'ev end':>8} "
          f"{'RMS q/p':>8} {'mean dq/p':>9} {'RMS ev':>8}")
    for r in runs:
        print(f"{r['code'] + ' ' + r['setting']:34} {r['cpu_s']:8.0f} {r['steps']:8d} {r['phi_end']:8.4f} "
              f"{r['z_end']:6.2f} {r['ratio_end']:8.3f} {r['ev_end']:8.4f} {r['err_ratio_rms']:8.3f} "
              f"{r['ratio_mean_diff']:9.3f} {r['err_ev_rms']:8.1e}")
    for y in [r for r in runs if r["code"] == "yade"]:
        best = cheapest_as_accurate(y, runs)
        print(f"YADE {y['setting']}: {y['cpu_s']:.0f} s CPU, RMS error q/p {y['err_ratio_rms']:.3f}, "
              f"ev {y['err_ev_rms']:.1e}; ours at equal or better accuracy: {best['setting']}, {best['cpu_s']:.0f} s: "
              f"speed ratio YADE / ours {y['cpu_s'] / best['cpu_s']:.2f}x (goal: >= 10x)")
    print(f"-> {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
