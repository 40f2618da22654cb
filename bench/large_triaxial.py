#!/usr/bin/python3
"""The standard preset at 10^4 spheres: the wall time of a triaxial test to 20 % on two threads, and
its curves against the scatter between packings and against the reference's path.

1. Packings: --seeds packings of 10^4 spheres (pack at phi 0.30, compact --stop-at-jamming at P
   without friction, the approach capped at phi 0.70).
2. Packing 1, the standard preset (deform's defaults) to 20 % on two threads, nothing beside it:
   the wall time, the increments the controller took.
3. The standard preset on the other packings to 5 %, one thread each, two at a time: with packing 1's
   first 5 % (the same increments as a run to 5 %: both land on every multiple of 1 %), the scatter
   between packings (standard deviation over the packings, RMS over strain).
4. Packing 1, the reference (fixed 1e-4 at tolerance 1e-2) to 5 %, and the same renumbered along the
   space-filling curve (--spatial-order-from 1: the same physics, other round-off), one thread
   each, side by side: how far the standard run's path is from the reference's, beside how far two
   equally valid reference paths of one packing drift apart (the path floor).

Writes bench/results/large_triaxial.csv and large_triaxial.png (q/p and Z against strain, the
increments beside q/p over the 20 %). Runs are cached in --work while the deform binary is the same.

  /usr/bin/python3 bench/large_triaxial.py --bin build/bin [--seeds 1,2,3,4] [--quick]
Cost (2 cores): ~1 h (4 compactions of ~4 min, the 20 % run ~10-15 min, two references ~10-17 min
each, three runs to 5 % of ~3 min).
"""
import argparse
import pathlib
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from deform_tradeoff import cached_run, make_input  # noqa: E402  (the packings and the runner)
from adaptive_increments import curves, running_median  # noqa: E402  (a run's curves and increments)
from deform_presets import write  # noqa: E402  (the CSV layout)

RESULTS = HERE / "results"
N = 10000
PHI_CAP = 0.70
LONG, SHORT = 0.20, 0.05  # the timed run's strain; the ensemble's and the references'
REFERENCE = ["--increment", 1e-4, "--tolerance", 1e-2]
KEYS = (("ratio", "stress_ratio"), ("ev", "volumetric_strain"), ("z", "coordination"))
EARLY = 0.01  # the bias also over the first 1 %, where the deviator builds up


def run(bin_dir, work, dense, name, args, strain, threads, log):
    """One deform run, cached in work (with its CPU and wall time) while the binary is unchanged."""
    out = work / f"{name}.h5"
    cmd = [bin_dir / "deform", dense, "--mode", "triaxial", "--mu", 0.5, "--strain", strain, "--snapshot-strain",
           0.01, "--threads", threads, *args, "--log-level", "warn", "--out", out, "--force"]
    key = f"{(bin_dir / 'deform').stat().st_mtime_ns} {strain} {threads} {' '.join(map(str, args))}"
    cpu, wall = cached_run(cmd, out, key, log)
    return dict(name=name, cpu_s=cpu, wall_s=wall, threads=threads, **curves(out))


def on(c, x, name):
    return np.interp(x, c["strain"], c[name])


def differences(a, b, x):
    """RMS over x of a - b for each curve."""
    return {f"rms_{k}": float(np.sqrt(np.mean((on(a, x, n) - on(b, x, n)) ** 2))) for k, n in KEYS}


def biases(a, refs, x):
    """The signed mean over x, and over its first EARLY, of a minus the mean of the reference paths:
    the part of a's difference that the paths' drift does not average out."""
    out = {}
    for k, n in KEYS:
        d = on(a, x, n) - np.mean([on(r, x, n) for r in refs], axis=0)
        out[f"bias_{k}"] = float(np.mean(d))
        out[f"bias_{k}_early"] = float(np.mean(d[x <= EARLY]))
    return out


def timing(c):
    return dict(strain=c["strain"][-1], threads=c["threads"], wall_s=c["wall_s"], cpu_s=c["cpu_s"],
                increments=len(c["strain"]) - 1)


def plot(long_run, others, ref, ref2, rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(17, 5.2))
    summary = {r["run"]: r for r in rows}
    for a, (name, label) in zip(ax[:2], (("stress_ratio", "q/p"), ("coordination", "Z"))):
        for k, c in enumerate(others):
            m = c["strain"] <= SHORT + 1e-12
            a.plot(c["strain"][m], c[name][m], color="tab:blue", lw=0.6, alpha=0.6,
                   label="standard preset, packings 2 ..." if k == 0 else None)
        m = long_run["strain"] <= SHORT + 1e-12
        a.plot(long_run["strain"][m], long_run[name][m], color="tab:blue", lw=1.4, label="standard preset, packing 1")
        a.plot(ref["strain"], ref[name], color="k", lw=1.0, label="reference (1e-4 at 1e-2), packing 1")
        a.plot(ref2["strain"], ref2[name], color="0.5", lw=1.0, ls="--",
               label="the reference renumbered (other round-off)")
        a.set_xlabel("axial strain")
        a.set_ylabel(label)
        a.set_xlim(0, SHORT)
        # The flow, not the first 0.5 % (the rise of q/p, the drop of Z from the packing's): there
        # the curves' differences are what the table measures.
        flow = np.concatenate([c[name][c["strain"] > 0.005] for c in (long_run, ref, ref2, *others)])
        lo, hi = flow.min(), flow.max()
        a.set_ylim(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo))
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    std = summary["standard, packing 1"]
    ax[0].set_title(f"{N} spheres, triaxial μ 0.5: q/p; standard − reference {std['rms_ratio']:.3f} RMS, "
                    f"scatter {summary['scatter between packings']['rms_ratio']:.3f}, "
                    f"path floor {summary['path floor']['rms_ratio']:.3f}", fontsize=8)
    ax[1].set_title(f"Z; standard − reference {std['rms_z']:.3f} RMS, scatter "
                    f"{summary['scatter between packings']['rms_z']:.3f}, "
                    f"path floor {summary['path floor']['rms_z']:.3f}", fontsize=8)
    a = ax[2]
    a.plot(long_run["strain"], long_run["stress_ratio"], color="tab:blue", lw=1.0)
    a.set_xlabel("axial strain")
    a.set_ylabel("q/p", color="tab:blue")
    a.set_title(f"packing 1 to {LONG:g} on {long_run['threads']} threads: {long_run['wall_s'] / 60:.1f} min wall, "
                f"{len(long_run['strain']) - 1} increments", fontsize=8)
    b = a.twinx()
    t, h = long_run["strain"][1:], long_run["increment"][1:]
    b.scatter(t, h, s=2, color="tab:orange", alpha=0.5)
    b.plot(t, running_median(h), color="tab:orange", lw=1.4, label="increment taken (running median of 31)")
    b.set_yscale("log")
    b.set_ylabel("increment taken", color="tab:orange")
    b.legend(fontsize=7, loc="lower right")
    a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(HERE.parent / "build" / "bin"))
    ap.add_argument("--seeds", default="1,2,3,4", help="packings (the first is timed and has the references)")
    ap.add_argument("--work", default="/tmp/granular_large_triaxial")
    ap.add_argument("--quick", action="store_true", help="1000 spheres, 2 packings (large_triaxial_quick.*)")
    a = ap.parse_args()
    if a.quick:
        globals()["N"] = 1000
        a.seeds = "1,2"
    stem = "large_triaxial_quick" if a.quick else "large_triaxial"
    seeds = [int(s) for s in a.seeds.split(",")]
    if len(seeds) < 2:
        sys.exit("--seeds: at least two packings (the scatter between them)")
    work = pathlib.Path(a.work) / str(N)
    work.mkdir(parents=True, exist_ok=True)
    log = open(work / "log.txt", "a")
    bin_dir = pathlib.Path(a.bin).resolve()
    with ThreadPoolExecutor(2) as ex:
        dense = dict(zip(seeds, ex.map(lambda s: make_input(bin_dir, work, N, s, 0.0, log, phi=PHI_CAP), seeds)))
    first = seeds[0]
    long_run = run(bin_dir, work, dense[first], f"standard_{first}_to{LONG:g}", [], LONG, 2, log)
    jobs = [(dense[s], f"standard_{s}_to{SHORT:g}", [], 1) for s in seeds[1:]]
    jobs += [(dense[first], f"reference_{first}", REFERENCE, 1),
             (dense[first], f"reference_{first}_renumbered", REFERENCE + ["--spatial-order-from", 1], 1)]
    with ThreadPoolExecutor(2) as ex:
        done = list(ex.map(lambda j: run(bin_dir, work, j[0], j[1], j[2], SHORT, j[3], log), jobs))
    others, (ref, ref2) = done[:-2], done[-2:]
    x = np.linspace(SHORT / 200, SHORT, 200)
    rows = [dict(run="standard, packing 1", **timing(long_run), **differences(long_run, ref, x),
                 **biases(long_run, (ref, ref2), x))]
    rows += [dict(run=c["name"], **timing(c)) for c in (ref, ref2, *others)]
    ens = [long_run] + others
    scatter = {f"rms_{k}": float(np.sqrt(np.mean(np.array([on(c, x, n) for c in ens]).std(axis=0, ddof=1) ** 2)))
               for k, n in KEYS}
    rows.append(dict(run="scatter between packings", packings=len(ens), **scatter))
    rows.append(dict(run="path floor", **differences(ref2, ref, x)))
    write(rows, RESULTS / f"{stem}.csv")
    plot(long_run, others, ref, ref2, rows, RESULTS / f"{stem}.png")
    s = rows[0]
    print(f"{N} spheres to {LONG:g} on 2 threads: {s['wall_s']:.1f} s wall ({s['wall_s'] / 60:.1f} min), "
          f"{s['increments']} increments; to {SHORT:g} against the reference: q/p {s['rms_ratio']:.3f}, "
          f"Z {s['rms_z']:.3f} (scatter between {len(ens)} packings {scatter['rms_ratio']:.3f}, "
          f"{scatter['rms_z']:.3f}; path floor {rows[-1]['rms_ratio']:.3f}, {rows[-1]['rms_z']:.3f}); bias from "
          f"the references' mean q/p {s['bias_ratio']:+.3f}, Z {s['bias_z']:+.3f} (to {EARLY:g}: "
          f"{s['bias_ratio_early']:+.3f}, {s['bias_z_early']:+.3f})")
    print(f"wrote {RESULTS / (stem + '.csv')} and {RESULTS / (stem + '.png')}")


if __name__ == "__main__":
    main()
