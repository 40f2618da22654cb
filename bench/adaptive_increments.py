#!/usr/bin/python3
"""Adaptive increments (deform --increment-tolerance) against fixed ones and against YADE, over an
ensemble of packings, and the local error study behind their estimate.

1. Front. Each of --seeds packings (jammed frictionless at P, so that neither code starts with
   tangential forces) is sheared in a triaxial test (mu 0.5, lateral stress P) to --strain by
   deform at each setting, and by YADE at inertial number 3e-4 (--yade). Every setting's
   ensemble-mean curves (q/p, eps_v, Z) are compared with the reference's (fixed 1e-4 at
   tolerance 1e-2) as the RMS over strain of the difference, beside the scatter between packings
   of the reference; CPU per packing (user + sys, one thread).
2. Local error (--local). bench_increment_error on one packing: at several strains of a fine path,
   one increment h against the same strain in increments of 2.5e-5, and the candidates for an
   estimate of its error (the stress change, the non-affine motion, the contact turnover, the
   sliding changes).

Writes bench/results/adaptive_increments.csv (the front), adaptive_increments_local.csv (the
study) and adaptive_increments.png: the front, the local error against each candidate, and one
packing's increments against strain beside its q/p.

  /usr/bin/python3 bench/adaptive_increments.py --bin build/bin [--quick] [--yade] [--local]
Cost (2 cores, --yade --local): ~25 CPU-min at 1000 spheres (YADE ~100 s per packing).
"""
import argparse
import pathlib
import sys
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from deform_tradeoff import PRESSURE, cached_run, make_input, sh  # noqa: E402  (the same packings and runner)
import yade_triaxial_compare as ytc  # noqa: E402  (YADE's triaxial job)
from deform_presets import write  # noqa: E402  (the same CSV layout)

RESULTS = HERE / "results"
REFERENCE = "fixed:1e-4:1e-2"
# Settings: fixed:INCREMENT:TOLERANCE, adaptive:TURNOVER:TOLERANCE, or a preset name.
# fixed:4e-4:2e-2 is the standard preset.
SETTINGS = [REFERENCE, "fixed:4e-4:2e-2", "fixed:2e-4:2e-2", "adaptive:0.06:2e-2", "adaptive:0.08:3e-2",
            "adaptive:0.1:2e-2"]
FULL = {1000: dict(seeds=[1, 2, 3, 4, 5, 6], strain=0.10, modes=["triaxial"]),
        48: dict(seeds=[1, 2, 3, 4, 5, 6], strain=0.10, modes=["triaxial", "simple-shear"])}
QUICK = {48: dict(seeds=[1, 2, 3], strain=0.03, modes=["triaxial"])}
YADE_INERTIAL = 3e-4
JOBS = 2  # deform runs at once (--jobs); nothing else should run beside them, or the CPU times grow


def setting_args(setting):
    kind, *v = setting.split(":")
    if kind == "fixed":
        return ["--increment", v[0], "--tolerance", v[1]]
    if kind == "adaptive":
        return ["--increment-tolerance", v[0], "--tolerance", v[1]]
    return ["--accuracy", setting]


def curves(path):
    with h5py.File(path) as f:
        o = f["observables"]
        c = {k: o[f"{k}/value"][()] for k in ("stress_ratio", "volumetric_strain", "coordination", "converged")}
        c["strain"] = o["stress_ratio/time"][()]
        c["increment"] = o["increment/value"][()] if "increment" in o else np.diff(c["strain"], prepend=0.0)
    return c


def running_median(h, half=15):
    """The median of h over a window of 2 half + 1 around each point (shorter at the ends)."""
    return np.array([np.median(h[max(0, i - half):i + half + 1]) for i in range(len(h))])


def run_ours(bin_dir, work, dense, n, seed, mode, strain, setting, log):
    """One deform run, cached in work (with its CPU time) while the binary is unchanged."""
    out = work / f"{mode}_{n}_{seed}_{setting.replace(':', '_')}.h5"
    cmd = [bin_dir / "deform", dense, "--mode", mode, "--strain", strain, "--mu", 0.5, "--pressure", PRESSURE,
           "--threads", 1, "--snapshot-strain", strain, "--log-level", "warn", "--out", out, "--force",
           *setting_args(setting)]
    cpu, _ = cached_run(cmd, out, f"{(bin_dir / 'deform').stat().st_mtime_ns} {strain}", log)
    return cpu, curves(out)


def run_yade(work, dense, strain, log):
    a = argparse.Namespace(mu=0.5, strain=strain, pressure=float(PRESSURE), cell_mass=ytc.CELL_MASS, reuse=True)
    sub = work / f"yade_{dense.stem}"
    sub.mkdir(exist_ok=True)
    r = ytc.run_yade(dense, sub, YADE_INERTIAL, a)
    if r is None:
        sys.exit(f"YADE failed on {dense}")
    c = r["curves"]
    return r["cpu_s"], dict(strain=c["strain"], stress_ratio=c["ratio"], volumetric_strain=c["ev"],
                            coordination=c["z"], converged=np.ones_like(c["strain"]))


KEYS = (("ratio", "stress_ratio"), ("ev", "volumetric_strain"), ("z", "coordination"))


def front_rows(bin_dir, work, grid, yade, log):
    rows, examples = [], {}
    for n, g in grid.items():
        inputs = {s: make_input(bin_dir, work, n, s, 0.0, log) for s in g["seeds"]}
        x = np.linspace(g["strain"] / 200, g["strain"], 200)
        for mode in g["modes"]:
            jobs = [(s, st) for st in SETTINGS for s in g["seeds"]]
            with ThreadPoolExecutor(JOBS) as ex:
                done = list(ex.map(lambda j: run_ours(bin_dir, work, inputs[j[0]], n, j[0], mode, g["strain"], j[1],
                                                      log), jobs))
            per = {}
            for (s, st), (cpu, c) in zip(jobs, done):
                per.setdefault(st, []).append((cpu, c))
            if yade and mode == "triaxial" and n >= 1000:
                per[f"YADE I={YADE_INERTIAL:g}"] = [run_yade(work, inputs[s], g["strain"], log) for s in g["seeds"]]
            examples[(n, mode)] = {st: v[0][1] for st, v in per.items()}
            on = {st: {k: np.array([np.interp(x, c["strain"], c[name]) for _, c in v]) for k, name in KEYS}
                  for st, v in per.items()}
            ref = on[REFERENCE]
            scatter = {k: float(np.sqrt(np.mean(ref[k].std(axis=0, ddof=1) ** 2))) for k, _ in KEYS}
            for st, v in per.items():
                d = {k: float(np.sqrt(np.mean((on[st][k].mean(0) - ref[k].mean(0)) ** 2))) for k, _ in KEYS}
                cpu = float(np.mean([c for c, _ in v]))
                incs = float(np.mean([len(c["strain"]) - 1 for _, c in v]))
                nc = int(sum((c["converged"] == 0).sum() for _, c in v))
                rows.append(dict(n=n, mode=mode, packings=len(v), strain=g["strain"], setting=st, cpu_s=cpu,
                                 increments=incs, nonconverged=nc, rms_ratio=d["ratio"], rms_ev=d["ev"],
                                 rms_z=d["z"], scatter_ratio=scatter["ratio"], scatter_ev=scatter["ev"],
                                 scatter_z=scatter["z"],
                                 agrees=int(all(d[k] <= scatter[k] for k in ("ratio", "ev", "z")))))
                print(f"n={n} {mode} {st}: {cpu:.1f} s CPU per packing, {incs:.0f} increments; differences "
                      f"q/p {d['ratio']:.3f} ev {d['ev']:.2e} Z {d['z']:.3f} (scatter {scatter['ratio']:.3f} "
                      f"{scatter['ev']:.2e} {scatter['z']:.3f})", flush=True)
    return rows, examples


def local_rows(bin_dir, work, quick, log):
    n, seed = (48, 1) if quick else (1000, 1)
    dense = make_input(bin_dir, work, n, seed, 0.0, log)
    strains = "5e-4,3e-3" if quick else "2e-4,5e-4,1e-3,3e-3,1e-2,3e-2,6e-2"
    p, _, _ = sh([bin_dir / "bench_increment_error", dense, "--label", seed, "--strains", strains,
                  "--increments", "1e-4,2e-4,4e-4,1e-3,2e-3"], log)
    if p.returncode != 0:
        sys.exit(f"bench_increment_error failed: {p.stderr}")
    lines = p.stdout.strip().split("\n")
    hp = sh([bin_dir / "bench_increment_error", "--header"])[0].stdout.strip().split(",")
    return [dict(zip(hp, ln.split(","))) for ln in lines]


def plot(rows, examples, local, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(16, 9.5))
    scenes = sorted({(r["n"], r["mode"]) for r in rows}, key=lambda k: (-k[0], k[1]))
    big = scenes[0]

    def color(setting):
        return "tab:red" if setting.startswith("YADE") else "tab:blue" if setting.startswith("adaptive") else "0.4"

    def front(a, scene, key, label):
        rs = [r for r in rows if (r["n"], r["mode"]) == scene and r["setting"] != REFERENCE]
        for r in rs:
            a.scatter(r["cpu_s"], max(r[f"rms_{key}"], 1e-4), color=color(r["setting"]), zorder=3)
            a.annotate(r["setting"], (r["cpu_s"], max(r[f"rms_{key}"], 1e-4)), fontsize=7, xytext=(3, 3),
                       textcoords="offset points")
        ref = [r for r in rows if (r["n"], r["mode"]) == scene and r["setting"] == REFERENCE][0]
        a.axhline(ref[f"scatter_{key}"], ls=":", lw=1, color="k", label="scatter between packings")
        a.axvline(ref["cpu_s"], ls="-.", lw=0.8, color="k", label=f"reference {REFERENCE} ({ref['cpu_s']:.0f} s)")
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel("CPU per packing [s] (one thread)")
        a.set_ylabel(f"RMS difference of the mean {label} from the reference")
        a.set_title(f"{scene[0]} spheres, {scene[1]} μ 0.5, {ref['packings']} packings, to {ref['strain']:g}: {label}",
                    fontsize=9)
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7, loc="upper center")

    front(ax[0][0], big, "ratio", "q/p")
    front(ax[0][1], big, "z", "Z")
    # The local error against the candidates.
    a = ax[0][2]
    if local:
        y = np.array([float(r["err_ratio"]) for r in local])
        for key, label, c in (("turnover", "contact turnover", "tab:blue"),
                              ("dstress", "|Δσ|/p", "tab:orange"),
                              ("nonaffine_overlap", "non-affine RMS / mean overlap / 100", "tab:green")):
            xs = np.array([float(r[key]) for r in local]) / (100.0 if key == "nonaffine_overlap" else 1.0)
            r = np.corrcoef(np.log(np.maximum(xs, 1e-9)), np.log(y))[0, 1]
            a.scatter(xs, y, s=12, color=c, label=f"{label} (log-log r = {r:.2f})")
        a.plot([1e-3, 1], [1e-3, 1], "k--", lw=0.8, label="error = estimate")
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel("estimate of one increment h (h = 1e-4 ... 2e-3)")
        a.set_ylabel("its error in q/p against increments of 2.5e-5")
        a.set_title(f"local error of one increment, {local[0]['n']} spheres, at "
                    f"{len({r['strain'] for r in local})} strains", fontsize=9)
        a.legend(fontsize=7)
        a.grid(True, which="both", alpha=0.3)
    # One packing: q/p, and the adaptive increments with their running median.
    ex = examples[big]
    for st, c in ((REFERENCE, "k"), ("fixed:4e-4:2e-2", "0.5"), ("adaptive:0.06:2e-2", "tab:blue"),
                  (f"YADE I={YADE_INERTIAL:g}", "tab:red")):
        if st in ex:
            ax[1][0].plot(ex[st]["strain"], ex[st]["stress_ratio"], color=c, lw=0.9, label=st)
    ax[1][0].set_xlabel("axial strain")
    ax[1][0].set_ylabel("q/p")
    ax[1][0].set_title(f"packing 1 of {big[0]} spheres, {big[1]} μ 0.5", fontsize=9)
    ax[1][0].legend(fontsize=7)
    a = ax[1][1]
    for st, c in (("adaptive:0.06:2e-2", "tab:blue"), ("adaptive:0.1:2e-2", "tab:cyan")):
        if st not in ex:
            continue
        t, h = ex[st]["strain"][1:], ex[st]["increment"][1:]
        a.scatter(t, h, s=3, color=c, alpha=0.5)
        a.plot(t, running_median(h), color=c, lw=1.5, label=f"{st} (running median of 31)")
    a.axhline(4e-4, color="0.5", ls="--", lw=1, label="standard preset's fixed 4e-4")
    a.set_yscale("log")
    a.set_xlabel("axial strain")
    a.set_ylabel("increment taken")
    a.set_title("adaptive increments along the test (packing 1): small while the deviator builds up",
                fontsize=9)
    a.legend(fontsize=7)
    for a in ax[1][:2]:
        a.grid(True, which="both", alpha=0.3)
    # The small scenes: every setting's q/p difference against its CPU.
    a = ax[1][2]
    for scene, marker in zip(scenes[1:], "os^"):
        rs = [r for r in rows if (r["n"], r["mode"]) == scene and r["setting"] != REFERENCE]
        for r in rs:
            a.scatter(r["cpu_s"], r["rms_ratio"], marker=marker, color=color(r["setting"]), zorder=3)
            a.annotate(r["setting"], (r["cpu_s"], r["rms_ratio"]), fontsize=6, xytext=(3, 2),
                       textcoords="offset points")
        if rs:
            a.axhline(rs[0]["scatter_ratio"], ls=":", lw=1, color="k")
            a.scatter([], [], marker=marker, color="k", label=f"{scene[0]} spheres, {scene[1]} "
                                                             f"(scatter {rs[0]['scatter_ratio']:.2f}, dotted)")
    a.set_xscale("log")
    a.set_xlabel("CPU per packing [s]")
    a.set_ylabel("RMS difference of the mean q/p from the reference")
    a.set_title("small packings: every setting within the scatter", fontsize=9)
    a.legend(fontsize=7)
    a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(HERE.parent / "build" / "bin"))
    ap.add_argument("--quick", action="store_true", help="48 spheres, 3 packings, to 3 %%")
    ap.add_argument("--yade", action="store_true", help="YADE at I = 3e-4 on the 1000-sphere packings")
    ap.add_argument("--local", action="store_true", help="the local error study (bench_increment_error)")
    ap.add_argument("--sizes", help="comma-separated sizes (default: all of the grid)")
    ap.add_argument("--work", default="/tmp/granular_adaptive_increments")
    ap.add_argument("--jobs", type=int, default=JOBS, help="deform runs at once (default 2)")
    a = ap.parse_args()
    globals()["JOBS"] = a.jobs
    grid = QUICK if a.quick else FULL
    if a.sizes:
        grid = {n: g for n, g in grid.items() if n in {int(s) for s in a.sizes.split(",")}}
    work = pathlib.Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    log = open(work / "log.txt", "a")
    bin_dir = pathlib.Path(a.bin).resolve()
    rows, examples = front_rows(bin_dir, work, grid, a.yade, log)
    stem = "adaptive_increments_quick" if a.quick else "adaptive_increments"
    write(rows, RESULTS / f"{stem}.csv")
    local = local_rows(bin_dir, work, a.quick, log) if a.local else []
    if local:
        write(local, RESULTS / f"{stem}_local.csv")
    plot(rows, examples, local, RESULTS / f"{stem}.png")
    print(f"wrote {RESULTS / (stem + '.csv')} and {RESULTS / (stem + '.png')}")


if __name__ == "__main__":
    main()
