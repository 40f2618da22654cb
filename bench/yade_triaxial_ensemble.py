#!/usr/bin/python3
"""The triaxial test against YADE over an ensemble of packings (the goal: ours >= 10x faster
"with curves that agree within the ensemble scatter").

bench/yade_triaxial_compare.py compares the two codes on one packing, against our finest run: there
the differences between runs (~0.05 in q/p) are mostly the scatter between paths, and a single packing
says nothing about the scatter between packings. Here each of --seeds packings (1000 spheres, jammed
frictionless at P by `compact --stop-at-jamming`) is sheared by YADE (I = --inertial) and by ours at
each --increments setting, and the curves q/p(eps_zz) and eps_v(eps_zz) are compared as ensembles,
on 200 points of the axial strain (eps_zz = 0 excluded, where every curve is 0):

  scatter     the sample-to-sample standard deviation of a setting's curves, pooled over the two
              settings compared, RMS over the strain: how much the curve of one packing differs
              from the ensemble's;
  difference  the RMS over the strain of the difference of the two ensemble-mean curves;
  paired      the RMS over strain and seeds of ours minus YADE on the same packing;
  std. error  the standard error of the mean difference (the paired differences' sample standard
              deviation / sqrt(seeds)), RMS over the strain: the resolution of "difference".

A pair of settings "agrees within the ensemble scatter" when difference <= scatter in both curves.
YADE at a larger inertial number is cheaper and further from the quasi-static limit (its q/p rises with
I), so the speed ratio is taken on the pairing: YADE's cheapest setting that agrees with some
setting of ours, against our cheapest setting that agrees with it; CPU times summed over the seeds.
Every pair's ratio is in the table and the CSV.

With --reference INC:TOL (e.g. 1e-4:1e-2) that run of ours is taken as the quasi-static limit, and
every setting of both codes is compared with it the same way: the speed ratio at equal accuracy is
then YADE's cheapest setting that agrees with the reference against ours (the reference itself
qualifies). Those rows are in the CSV too (yade_setting = the reference).

The runs are yade_triaxial_compare.py's (the same packings, names and timing sidecars): with --reuse
in the same --keep folder a finished run is taken as it is. One thread each.

Writes bench/results/yade_triaxial_ensemble.csv (one row per pair of settings) and .png (ensemble
mean +- scatter of every setting, and CPU time against difference / scatter).
Usage: yade_triaxial_ensemble.py [--n 1000] [--seeds 4] [--increments 3e-4:1e-2,1e-3:1e-1]
        [--inertial 1e-3,3e-4,1e-4] [--keep DIR [--reuse]] [--out CSV]
Cost at 1000 spheres, 4 seeds, the defaults: ~35 CPU-min (YADE at I = 1e-4 ~5 min per packing).
"""
import argparse
import csv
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
import yade_triaxial_compare as ytc  # noqa: E402  (the runs, their names and their timing)

KEYS = ("ratio", "ev")


def sampled(run, x):
    """A run's two curves on the strain grid x."""
    c = run["curves"]
    return {k: np.interp(x, c["strain"], c[k]) for k in KEYS}


def compare(ours, yade, x):
    """The ensemble comparison of one setting of ours with YADE: ours[i] and yade[i] are runs on the
    same packing i. Returns, per curve, scatter, difference, paired and stderr (module docstring)."""
    if len(ours) != len(yade) or len(ours) < 2:
        raise ValueError("an ensemble comparison needs the same packings, at least two, in both")
    ours_x, yade_x = [sampled(r, x) for r in ours], [sampled(r, x) for r in yade]
    out = {}
    for k in KEYS:
        a = np.array([c[k] for c in ours_x])
        b = np.array([c[k] for c in yade_x])
        pooled = 0.5 * (a.var(axis=0, ddof=1) + b.var(axis=0, ddof=1))
        d = a - b
        out[f"{k}_scatter"] = float(np.sqrt(pooled.mean()))
        out[f"{k}_difference"] = float(np.sqrt((d.mean(axis=0) ** 2).mean()))
        out[f"{k}_mean_difference"] = float(d.mean())
        out[f"{k}_paired"] = float(np.sqrt((d ** 2).mean()))
        out[f"{k}_stderr"] = float(np.sqrt((d.var(axis=0, ddof=1) / len(d)).mean()))
    out["agrees"] = all(out[f"{k}_difference"] <= out[f"{k}_scatter"] for k in KEYS)
    return out


COLUMNS = ["code", "setting", "yade_setting", "n", "seeds", "cpu_s", "yade_cpu_s", "speed_ratio", "agrees",
           "ratio_difference", "ratio_scatter", "ratio_stderr", "ratio_paired", "ratio_mean_difference",
           "ev_difference", "ev_scatter", "ev_stderr", "ev_paired", "ev_mean_difference",
           "nonconverged", "git"]


def worst(row):
    """The larger of the two curves' difference / scatter (agreement is worst <= 1)."""
    return max(row[f"{k}_difference"] / row[f"{k}_scatter"] for k in KEYS)


def setting_label(inc, tol, stol):
    """Our setting's name; the stress tolerance is in it when it is not the default for its tolerance
    (two settings that differ only there must not share a name: they would share their runs)."""
    extra = "" if np.isclose(stol, ytc.default_stress_tolerance(tol), rtol=1e-9, atol=0.0) else f" stress {stol:g}"
    return f"Δε {inc:g} tol {tol:g}{extra}"


def reference_pairing(rows):
    """Equal accuracy against the quasi-static limit: the cheapest setting of each code whose curves
    agree with our reference's within the ensemble scatter (the reference itself always does);
    (ours, yade) rows, yade None when no YADE setting agrees."""
    ok = [r for r in rows if r["agrees"]]
    ours = min((r for r in ok if r["code"] == "ours"), key=lambda r: r["cpu_s"])
    yade = [r for r in ok if r["code"] == "yade"]
    return ours, (min(yade, key=lambda r: r["cpu_s"]) if yade else None)


def goal_pairing(rows):
    """The goal's pairing: YADE's cheapest setting whose curves agree with some setting of ours, and
    with it our cheapest setting that agrees; None when no pair agrees."""
    ok = [r for r in rows if r["agrees"]]
    if not ok:
        return None
    yade_cpu = min(r["yade_cpu_s"] for r in ok)
    return min((r for r in ok if r["yade_cpu_s"] == yade_cpu), key=lambda r: r["cpu_s"])


def plot(ours, yade, x, rows, path, n, mu, strain, reference=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(17, 5))
    blues, reds = plt.get_cmap("Blues"), plt.get_cmap("Reds")
    shade = {}
    series = []
    for k, (label, runs) in enumerate(yade.items()):
        shade[label] = reds(0.9 - 0.5 * k / max(len(yade) - 1, 1))
        series.append((label, runs, shade[label], "--"))
    for k, (label, runs) in enumerate(ours.items()):
        series.append((f"ours, {label}", runs, blues(0.9 - 0.55 * k / max(len(ours) - 1, 1)), "-"))
    if reference:
        series.append((f"ours, {reference[0]} (reference)", reference[1], "k", "-"))
    for label, runs, col, ls in series:
        cpu = sum(r["cpu_s"] for r in runs)
        for j, key in enumerate(KEYS):
            a = np.array([sampled(r, x)[key] for r in runs])
            m, s = a.mean(axis=0), a.std(axis=0, ddof=1)
            ax[j].plot(100 * x, m, color=col, ls=ls, lw=1.1, label=f"{label} ({cpu:.3g} s)")
            ax[j].fill_between(100 * x, m - s, m + s, color=col, alpha=0.10, lw=0)
    ax[0].set_ylabel("stress ratio (σ1 − σ3)/p")
    ax[1].set_ylabel("volumetric strain ε_v = ln V/V0")
    for a_ in ax[:2]:
        a_.set_xlabel("axial strain ε_zz [%]")
        a_.grid(alpha=0.3)
        a_.legend(fontsize=6.5)
    ax[0].set_title(f"ensemble mean ± sample standard deviation over {len(next(iter(yade.values())))} packings", fontsize=8)
    for label in yade:
        sub = [r for r in rows if r["yade_setting"] == label]
        ax[2].plot([r["cpu_s"] for r in sub], [worst(r) for r in sub], "o", color=shade[label],
                   label=f"ours against {label}")
        ax[2].axvline(sub[0]["yade_cpu_s"], color=shade[label], lw=0.8, ls="--")
        for r in sub:
            ax[2].annotate(r["setting"], (r["cpu_s"], worst(r)), fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax[2].axhline(1.0, color="k", lw=0.8, ls=":", label="difference = scatter (below: agrees)")
    ax[2].set_xscale("log")
    ax[2].set_yscale("log")
    ax[2].set_xlabel("CPU time [s], summed over the packings, one thread (dashed: YADE's)")
    ax[2].set_ylabel("max over q/p, ε_v of |mean difference| / scatter")
    ax[2].grid(True, which="both", alpha=0.3)
    ax[2].legend(fontsize=7)
    fig.suptitle(f"Triaxial test, {n} spheres, μ = {mu:g}, σ_xx = σ_yy = P, to {100 * strain:g} %: ours (quasi-static) "
                 f"against YADE (dynamic) over an ensemble of packings", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ytc.add_job_arguments(ap, n=1000)
    ap.add_argument("--seeds", type=int, default=4,
                    help="packings: seeds FIRST .. FIRST + SEEDS - 1 (one --keep sub-folder each)")
    ap.add_argument("--first-seed", type=int, default=1,
                    help="the first packing's seed (e.g. 7: check on packings a setting was not chosen on)")
    ap.add_argument("--increments", default="3e-4:1e-2,3e-4:3e-2,4e-4:5e-2,1e-3:3e-2,1e-3:1e-1",
                    help="our settings, INC:TOL (stress tolerance deform's default, tol / 10)")
    ap.add_argument("--inertial", default="1e-3,3e-4,1e-4", help="YADE's inertial numbers")
    ap.add_argument("--reference", default=None,
                    help="INC:TOL of our run taken as the quasi-static limit (e.g. 1e-4:1e-2, ~2x the CPU of "
                         "YADE at I = 1e-3): every setting of both codes is also compared with it")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "yade_triaxial_ensemble.csv"))
    a = ap.parse_args()
    if a.seeds < 2:
        sys.exit(f"yade_triaxial_ensemble: --seeds {a.seeds}: an ensemble needs at least 2 packings")
    if shutil.which("yade") is None:
        sys.exit("yade_triaxial_ensemble: `yade` not found (scripts/install-deps.sh bench installs it)")
    bin_dir = Path(a.bin).resolve()
    keep = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="yade-triaxial-ensemble-"))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    git = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    settings = [ytc.parse_setting(item, 1e-2) for item in a.increments.split(",")]
    inertials = [float(v) for v in a.inertial.split(",")]
    labels = [setting_label(*st) for st in settings]
    if len(set(labels)) != len(labels):
        sys.exit(f"yade_triaxial_ensemble: a setting is given twice in --increments: {', '.join(labels)}")
    reference = ytc.parse_setting(a.reference, 1e-2) if a.reference else None
    ref_name = setting_label(*reference) if reference else None
    if reference and ref_name not in labels:
        settings.append(reference)  # run it too (it is one of --increments: run once)
    ours = {setting_label(*st): [] for st in settings}
    yade = {f"YADE I = {i:g}": [] for i in inertials}
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        work = keep / f"seed-{seed}"
        work.mkdir(parents=True, exist_ok=True)
        dense = ytc.prepare(bin_dir, work, a.n, seed, a.pressure, a.reuse)
        for (inc, tol, stol), runs in zip(settings, ours.values()):
            print(f"yade_triaxial_ensemble: seed {seed}: ours, {setting_label(inc, tol, stol)} ...", flush=True)
            r = ytc.run_ours(bin_dir, dense, work, inc, tol, stol, a, env)
            if r is None:
                sys.exit(f"yade_triaxial_ensemble: our run failed (seed {seed}, {inc:g}:{tol:g})")
            runs.append(r)
        for inertial, runs in zip(inertials, yade.values()):
            print(f"yade_triaxial_ensemble: seed {seed}: YADE, I = {inertial:g} ...", flush=True)
            y = ytc.run_yade(dense, work, inertial, a)
            if y is None:
                sys.exit(f"yade_triaxial_ensemble: YADE failed (seed {seed}, I = {inertial:g})")
            runs.append(y)
    ref_runs = (list(ours[ref_name]) if ref_name in labels else ours.pop(ref_name)) if reference else None
    everything = list(ours.values()) + list(yade.values()) + ([ref_runs] if ref_runs else [])
    reach = min(r["curves"]["strain"][-1] for runs in everything for r in runs)
    x = np.linspace(0.0, reach, 201)[1:]
    def row(code, label, runs, against_label, against):
        """One setting's runs compared with another's (YADE's, or our reference)."""
        cpu, against_cpu = sum(r["cpu_s"] for r in runs), sum(r["cpu_s"] for r in against)
        return dict(code=code, setting=label, yade_setting=against_label, n=a.n, seeds=a.seeds, cpu_s=cpu,
                    yade_cpu_s=against_cpu, speed_ratio=against_cpu / cpu,
                    nonconverged=sum(r["nonconverged"] for r in runs), git=git, **compare(runs, against, x))

    rows = [row("ours", label, runs, ylabel, yruns) for ylabel, yruns in yade.items() for label, runs in ours.items()]
    ref_rows = []
    if ref_runs:
        ref_label = f"ours {ref_name} (reference)"
        ref_rows = [row("ours", f"ours {label}", runs, ref_label, ref_runs) for label, runs in ours.items()]
        ref_rows += [row("yade", label, runs, ref_label, ref_runs) for label, runs in yade.items()]
        ref_rows.append(row("ours", ref_label, ref_runs, ref_label, ref_runs))
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows + ref_rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    plot(ours, yade, x, rows, out.with_suffix(".png"), a.n, a.mu, a.strain,
         (ref_name, ref_runs) if ref_runs else None)
    print(f"{'ours':20} {'against':16} {'CPU s':>7} {'YADE s':>7} {'ratio':>7} | {'q/p diff':>8} {'scatter':>8} "
          f"{'stderr':>7} | {'ε_v diff':>8} {'scatter':>8} {'stderr':>7} | agrees")
    for r in rows:
        print(f"{r['setting']:20} {r['yade_setting']:16} {r['cpu_s']:7.0f} {r['yade_cpu_s']:7.0f} "
              f"{r['speed_ratio']:6.2f}x | {r['ratio_difference']:8.3f} {r['ratio_scatter']:8.3f} "
              f"{r['ratio_stderr']:7.3f} | {r['ev_difference']:8.1e} {r['ev_scatter']:8.1e} {r['ev_stderr']:7.1e} | "
              f"{'yes' if r['agrees'] else 'no'}")
    if ref_rows:
        print(f"\nagainst our reference, {ref_rows[0]['yade_setting']} ({ref_rows[0]['yade_cpu_s']:.0f} s), "
              "the quasi-static limit:")
        print(f"{'setting':34} {'CPU s':>7} | {'q/p diff':>8} {'scatter':>8} | {'ε_v diff':>8} {'scatter':>8} | agrees")
        for r in ref_rows[:-1]:
            print(f"{r['setting']:34} {r['cpu_s']:7.0f} | {r['ratio_difference']:8.3f} {r['ratio_scatter']:8.3f} | "
                  f"{r['ev_difference']:8.1e} {r['ev_scatter']:8.1e} | {'yes' if r['agrees'] else 'no'}")
        mine, theirs = reference_pairing(ref_rows)
        if theirs:
            print(f"at equal accuracy against the reference: {theirs['setting']} ({theirs['cpu_s']:.0f} s) against "
                  f"{mine['setting']} ({mine['cpu_s']:.0f} s): {theirs['cpu_s'] / mine['cpu_s']:.2f}x faster")
        else:
            print(f"no YADE setting agrees with our reference; ours cheapest that does: {mine['setting']} "
                  f"({mine['cpu_s']:.0f} s)")
        print()
    best = goal_pairing(rows)
    if best:
        print(f"YADE's cheapest setting that agrees within the ensemble scatter: {best['yade_setting']} "
              f"({best['yade_cpu_s']:.0f} s); ours that agrees with it, cheapest: {best['setting']} "
              f"({best['cpu_s']:.0f} s): {best['speed_ratio']:.2f}x faster (goal: >= 10x)")
    else:
        print("no setting of ours agrees with any of YADE's within the ensemble scatter")
    print(f"-> {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
