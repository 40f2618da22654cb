#!/usr/bin/python3
"""Speed/accuracy trade of `deform` (issue 4): a triaxial ensemble (mu = 0.5, phi0 = dense,
sigma_2 = sigma_3 = P, to 10 % axial strain) run over a grid of strain increments x equilibrium
tolerances x linear solvers. For each setting: CPU time (user + sys of the deform process; the
machine may be shared, so wall time is recorded too but not plotted), and the error of the
ensemble-mean stress-ratio and dilatancy curves relative to the most accurate setting (smallest
increment, tightest tolerance, direct solver), RMS over the strain axis.

Writes bench/results/deform_tradeoff.csv and deform_tradeoff.png (Pareto plot).

  /usr/bin/python3 bench/deform_tradeoff.py --bin build/bin [--quick] [--sizes 48,1000]
Runs with one OpenMP and one OpenBLAS thread (--threads 1, OPENBLAS_NUM_THREADS=1).
"""
import argparse
import csv
import itertools
import os
import pathlib
import resource
import subprocess
import sys
import time

import h5py
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"

FULL = dict(
    increments=[1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2],
    tolerances=[1e-4, 1e-6, 1e-8],
    solvers=["cholmod", "ldlt", "cg", "relaxation"],
    seeds={48: [1, 2, 3], 1000: [1]},
    # Large systems: the smallest increments cost hours; they start at 1e-4 (reference there).
    min_increment={48: 1e-5, 1000: 1e-4},
)
# Quick: the tightest tolerance is deform's default 1e-6. At 1e-7 the reference run of seed 2
# (48 spheres, increments 1e-4) stopped at 6.3 % strain: Newton stalled at a residual of 1.1e-6 for 3
# increments in a row (session 7), so the curves could not be compared to 10 %.
QUICK = dict(
    increments=[1e-4, 1e-3, 1e-2],
    tolerances=[1e-4, 1e-6],
    solvers=["cholmod", "cg"],
    seeds={48: [1, 2], 1000: [1]},
    min_increment={48: 1e-4, 1000: 1e-3},
)
STRAIN = 0.10
MU = 0.5
PRESSURE = 4e-5
PHI_DENSE = 0.66  # cap of the approach: compact --stop-at-jamming writes the state jammed at P (phi ~0.62-0.64)


ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")


def sh(cmd, log=None):
    """Run cmd; returns (process, wall seconds, CPU seconds = user + sys of the child)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=ENV)
    dt = time.monotonic() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if log is not None:
        log.write(" ".join(map(str, cmd)) + f"\n  -> {p.returncode} in {dt:.2f}s wall, {cpu:.2f}s CPU\n{p.stderr}\n")
        log.flush()
    return p, dt, cpu


def make_input(bin_dir, work, n, seed, log):
    loose, dense = work / f"loose_{n}_{seed}.h5", work / f"dense_{n}_{seed}.h5"
    if dense.exists():
        return dense
    sh([bin_dir / "pack", "--dim", 3, "--n", n, "--phi", 0.3, "--seed", seed, "--out", loose, "--force"], log)
    # Jammed at P by compact's default (FIRE) approach. A target beyond reach with shear cycles, as
    # before, now makes compact exit 1 ("target phi not reached") and write nothing. The FIRE approach
    # can reach the cap unjammed (48 spheres, seed 2: phi 0.66 with p = 2.8e-12, exit 0, "NOT
    # JAMMED"); the paper's Newton approach then jams it (phi 0.6125).
    cmd = [bin_dir / "compact", loose, "--phi", PHI_DENSE, "--stop-at-jamming", "--pressure", PRESSURE,
           "--out", dense, "--force"]
    p, _, _ = sh(cmd, log)
    if p.returncode == 0 and "NOT JAMMED" in p.stderr:
        p, _, _ = sh(cmd + ["--approach", "newton"], log)
    if p.returncode != 0 or not dense.exists():
        sys.exit(f"compact failed for n={n} seed={seed}: {p.stderr.strip()}")
    return dense


def curves(path):
    with h5py.File(path) as f:
        t = f["observables/stress_ratio/time"][()]
        q = f["observables/stress_ratio/value"][()]
        ev = f["observables/volumetric_strain/value"][()]
        conv = f["observables/converged/value"][()]
        it = f["observables/iterations/value"][()]
    return t, q, ev, conv, it


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--quick", action="store_true", help="fewer grid points and realizations")
    ap.add_argument("--sizes", default="48,1000")
    ap.add_argument("--mu", type=float, default=MU, help="friction (the issue's study: 0.5)")
    ap.add_argument("--work", default=os.environ.get("TMPDIR", "/tmp") + "/granular_deform_tradeoff")
    ap.add_argument("--out", default=str(RESULTS / "deform_tradeoff.csv"))
    a = ap.parse_args()
    grid = QUICK if a.quick else FULL
    bin_dir = pathlib.Path(a.bin)
    work = pathlib.Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    log = open(work / "log.txt", "a")
    sizes = [int(s) for s in a.sizes.split(",")]
    x = np.linspace(0.0, STRAIN, 201)  # common strain axis of the error
    rows = []
    for n in sizes:
        seeds = grid["seeds"][n]
        inputs = {s: make_input(bin_dir, work, n, s, log) for s in seeds}
        settings = [(inc, tol, sol) for inc, tol, sol in itertools.product(grid["increments"], grid["tolerances"],
                                                                          grid["solvers"])
                    if inc >= grid["min_increment"][n]]
        # The relaxation solver is the paper's, kept for fidelity: at 1000 spheres only at coarse points.
        if n >= 1000:
            settings = [s for s in settings if s[2] != "relaxation" or s[0] >= 1e-3]
        ref_setting = (min(s[0] for s in settings), min(s[1] for s in settings), "cholmod")
        if ref_setting not in settings:
            settings.append(ref_setting)
        settings.sort(key=lambda s: (s != ref_setting, -s[0], -s[1], s[2]))
        means = {}
        for inc, tol, sol in settings:
            q_all, ev_all, wall, cpu, incs, iters, nonconv = [], [], 0.0, 0.0, 0, 0, 0
            stopped, reached = 0, STRAIN
            for s in seeds:
                out = work / f"run_{n}_{s}_{inc:g}_{tol:g}_{sol}.h5"
                cmd = [bin_dir / "deform", inputs[s], "--mode", "triaxial", "--strain", STRAIN, "--mu", a.mu,
                       "--pressure", PRESSURE, "--increment", inc, "--tolerance", tol, "--solver", sol,
                       "--snapshot-every", 1000000, "--threads", 1, "--log-level", "warn", "--out", out, "--force"]
                p, dt, dc = sh(cmd, log)
                # Exit 1 with a run file: the run stopped early (no progress in 3 increments) and the
                # file holds its rows up to there; those are kept, and the curves compared only over
                # the strain every run reached.
                if p.returncode not in (0, 1) or not out.exists():
                    print(f"  n={n} seed={s} {inc:g} {tol:g} {sol}: exit {p.returncode}: {p.stderr.strip()[:200]}")
                    q_all = None
                    break
                t, q, ev, conv, it = curves(out)
                if p.returncode != 0:
                    print(f"  n={n} seed={s} {inc:g} {tol:g} {sol}: stopped at strain {t[-1]:.4g}: "
                          f"{p.stderr.strip().splitlines()[-1][:160]}")
                stopped += int(p.returncode != 0)
                reached = min(reached, float(t[-1]))
                qi, ei = np.interp(x, t, q), np.interp(x, t, ev)
                qi[x > t[-1] + 1e-12] = np.nan
                ei[x > t[-1] + 1e-12] = np.nan
                q_all.append(qi)
                ev_all.append(ei)
                wall += dt
                cpu += dc
                incs += len(t) - 1
                iters += int(it.sum())
                nonconv += int((conv == 0).sum())
                out.unlink()
            if q_all is None:
                continue
            means[(inc, tol, sol)] = (np.mean(q_all, axis=0), np.mean(ev_all, axis=0))
            if ref_setting not in means:
                sys.exit(f"the reference setting {ref_setting} did not run")
            qr, er = means[ref_setting]
            qm, em = means[(inc, tol, sol)]
            both = ~np.isnan(qr) & ~np.isnan(qm)
            qr, er, qm, em = qr[both], er[both], qm[both], em[both]
            row = dict(n=n, realizations=len(seeds), increment=inc, tolerance=tol, solver=sol,
                       cpu_s=cpu / len(seeds), wall_s=wall / len(seeds), ms_per_increment=1e3 * cpu / max(incs, 1),
                       newton_per_increment=iters / max(incs, 1), nonconverged=nonconv, stopped=stopped,
                       strain_reached=reached, strain_compared=float(x[both].max()) if both.any() else 0.0,
                       err_ratio_rms=float(np.sqrt(np.mean((qm - qr) ** 2))),
                       err_ev_rms=float(np.sqrt(np.mean((em - er) ** 2))),
                       err_ratio_max=float(np.max(np.abs(qm - qr))), err_ev_max=float(np.max(np.abs(em - er))),
                       ratio_end=float(qm[-1]), ev_end=float(em[-1]),
                       reference=int((inc, tol, sol) == ref_setting))
            rows.append(row)
            print(f"n={n:5d} inc={inc:7.0e} tol={tol:7.0e} {sol:10s} CPU {row['cpu_s']:8.2f}s (wall {row['wall_s']:.1f}s) "
                  f"({row['ms_per_increment']:7.2f} ms/inc, {row['newton_per_increment']:5.1f} it) "
                  f"err q/p {row['err_ratio_rms']:.2e} ev {row['err_ev_rms']:.2e}  nonconv {nonconv} "
                  f"stopped {stopped} compared to {row['strain_compared']:.3f}", flush=True)
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    plot(rows, pathlib.Path(a.out).with_suffix(".png"), a.mu)
    print(f"wrote {a.out} and {pathlib.Path(a.out).with_suffix('.png')}")


def pareto(points):
    """Indices of the non-dominated points (smaller time and smaller error)."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], np.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot(rows, path, mu):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted({r["n"] for r in rows})
    fig, axes = plt.subplots(len(sizes), 2, figsize=(11, 4.2 * len(sizes)), squeeze=False)
    markers = {"cholmod": "o", "ldlt": "s", "cg": "^", "relaxation": "D"}
    incs = sorted({r["increment"] for r in rows})
    cmap = plt.get_cmap("viridis")
    color = {inc: cmap(i / max(len(incs) - 1, 1)) for i, inc in enumerate(incs)}
    floor = 1e-7
    for row_ax, n in zip(axes, sizes):
        rs = [r for r in rows if r["n"] == n and not r["reference"]]
        for ax, key, label in [(row_ax[0], "err_ratio_rms", "stress ratio (σ1−σ3)/p"),
                               (row_ax[1], "err_ev_rms", "dilatancy ε_v = ln V/V0")]:
            pts = [(r["cpu_s"], max(r[key], floor)) for r in rs]
            for r, (t, e) in zip(rs, pts):
                ax.scatter(t, e, marker=markers.get(r["solver"], "x"), color=color[r["increment"]],
                           edgecolor="k" if r["tolerance"] <= 1e-6 else "none", s=20 + 15 * -np.log10(r["tolerance"]),
                           alpha=0.85)
            front = pareto(pts)
            fp = sorted(pts[i] for i in front)
            ax.plot([p[0] for p in fp], [p[1] for p in fp], "k--", lw=0.8, label="Pareto front")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("CPU time per realization [s]")
            ax.set_ylabel(f"RMS error of {label}")
            ax.set_title(f"{n} spheres, triaxial μ = {mu:g}, to {STRAIN:.0%}")
            ax.grid(True, which="both", alpha=0.3)
        handles = [plt.Line2D([], [], marker=m, ls="", color="gray", label=s) for s, m in markers.items()
                   if any(r["solver"] == s for r in rs)]
        handles += [plt.Line2D([], [], marker="o", ls="", color=color[i], label=f"Δε = {i:g}") for i in incs
                    if any(r["increment"] == i for r in rs)]
        row_ax[1].legend(handles=handles, fontsize=7, loc="best")
    fig.suptitle("deform: speed vs accuracy (marker size ~ −log10 tolerance, black edge: tol ≤ 1e-6)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
