#!/usr/bin/env python3
"""Scaling of the triaxial test, and its 2-thread speed-up: for each N, `pack` at phi 0.30,
`compact --stop-at-jamming --mu MU_PREP` at P (phi0 ~ 0.60: jammed with a preparation friction, as
bench/deform_tradeoff.py), then `deform --mode triaxial --mu 0.5` to --strain (5 %) at one fixed
setting for every N (default Delta eps = 3e-4 at tolerance 1e-2, the measured recommendation for
N >= 1000, docs/deform.md "Speed and accuracy"), single thread (--threads 1, OPENBLAS/OMP_NUM_THREADS = 1).

Per run: wall and CPU time and peak RSS (/usr/bin/time -v), CPU per increment of the test itself
(after the consolidation to P I: from the CPU clock of the run's own `increment k` log lines), FIRE
steps and Newton iterations per increment (the run file's observables), CPU per FIRE step, and the
final q/p, eps_v, phi and Z. Fits log(CPU per increment) = a + b log(N) over all N and from 10^3 to
10^4 (the goal: b <= 1.3), and the same for the compaction's CPU time.

Threads (phase `threads`, after every single-thread run; run it on an otherwise idle machine): the
largest N again with --threads 2 to --threads-strain, against the single-thread run over the same
increments (wall time between the `increment 0` and `increment K` lines). Also the largest
difference in q/p between the two over those increments: the thread count changes only the order of
floating-point sums (tests/mechanics/test_threads.cpp), but a rearranging packing amplifies it.

Usage: scaling_triaxial.py --bin BUILD/bin [--n 100,1000,10000] [--quick] [--keep DIR --reuse]
                           [--phase all|single|threads|plot]
Environment: GRANULAR_TRIAXIAL_N (comma list) overrides --n.
Writes bench/results/scaling_triaxial.{csv,png}.
"""
import argparse
import csv
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scaling_compact import fit, reference_powers, save_figure, timed  # noqa: E402  (same wrapper, fit, plots)

ROOT = Path(__file__).resolve().parent.parent
DEFORM_PROGRESS = re.compile(r"deform: increment (\d+) strain ([0-9.eE+-]+)")
COMPACT_PROGRESS = re.compile(r"compact: (approach|final|equilibrate): phi ([0-9.eE+-]+)")
COLUMNS = ["n", "stage", "threads", "status", "strain", "increments", "wall_s", "cpu_s", "peak_rss_mib",
           "rss_kib_per_particle", "cpu_per_increment_s", "wall_per_increment_s", "fire_steps_per_increment",
           "cpu_per_fire_step_ms", "newton_per_increment", "nonconverged", "phi0", "phi", "z", "q_over_p",
           "eps_v", "speedup_2_threads", "max_dq_over_p_threads", "setting", "git"]


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def read_run(path):
    """Per-increment observables of a deform run file (row 0 = the consolidated state)."""
    import h5py
    with h5py.File(path, "r") as f:
        o = f["observables"]
        return {k: o[f"{k}/value"][()] for k in ("relaxation_steps", "iterations", "stress_ratio",
                                                 "volumetric_strain", "solid_fraction", "coordination",
                                                 "converged")} | {"time": o["stress_ratio/time"][()]}


def per_increment(progress, wall, cpu):
    """(increments, CPU per increment, wall per increment) of the test itself: from the `increment 0`
    line (consolidation done) to the end of the run."""
    rows = [(int(k), w, c) for k, _, w, c in progress]
    start = [r for r in rows if r[0] == 0]
    if not start or len(rows) < 2:
        return 0, float("nan"), float("nan")
    k_end = rows[-1][0]
    _, w0, c0 = start[0]
    return k_end, (cpu - c0) / max(1, k_end), (wall - w0) / max(1, k_end)


def wall_between(progress, k):
    """Wall seconds from the `increment 0` line to the `increment k` line (nan if not reached)."""
    w = {int(kk): ww for kk, _, ww, _ in progress}
    return w[k] - w[0] if 0 in w and k in w else float("nan")


def progress_of(log):
    """The (increment, strain, wall, CPU) records a previous run left in its .progress.csv."""
    p = Path(str(log) + ".progress.csv")
    if not p.exists():
        return None
    with open(p) as fh:
        return [(r["k"], float(r["x"]), float(r["wall_s"]), float(r["cpu_s"])) for r in csv.DictReader(fh)]


def save_progress(log, progress):
    with open(str(log) + ".progress.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["k", "x", "wall_s", "cpu_s"])
        w.writerows(progress)


def run_timed(cmd, log, timeout, env, pattern, reuse, out_file):
    """timed(), or the record of an earlier finished run when --reuse and its output exists."""
    rec = Path(str(log) + ".result")
    if reuse and rec.exists() and Path(out_file).exists():
        status, wall, cpu, rss = rec.read_text().split()
        return status, float(wall), float(cpu), float(rss), progress_of(log) or []
    status, wall, cpu, rss, progress = timed(cmd, log, timeout, env, pattern)
    save_progress(log, progress)
    rec.write_text(f"{status.replace(' ', '_')} {wall} {cpu} {rss}\n")
    return status, wall, cpu, rss, progress


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--n", default="100,1000,10000")
    ap.add_argument("--strain", type=float, default=0.05)
    ap.add_argument("--increment", type=float, default=3e-4)
    ap.add_argument("--tolerance", type=float, default=1e-2)
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--mu-prep", type=float, default=0.1)
    ap.add_argument("--pressure", type=float, default=4e-5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads-strain", type=float, default=0.006,
                    help="strain of the 2-thread run (and of the comparison with the 1-thread run)")
    ap.add_argument("--timeout", type=float, default=4 * 3600.0)
    ap.add_argument("--phase", default="all", choices=["all", "single", "threads", "plot"])
    ap.add_argument("--quick", action="store_true", help="N = 100 to 1 %% (30 s)")
    ap.add_argument("--keep", default=None, help="work directory (kept); default a temporary one")
    ap.add_argument("--reuse", action="store_true", help="reuse finished runs in --keep")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "scaling_triaxial.csv"))
    a = ap.parse_args()
    if a.quick:
        a.strain, a.threads_strain = 0.01, 0.003
    ns = [int(float(x)) for x in os.environ.get("GRANULAR_TRIAXIAL_N", "100" if a.quick else a.n).split(",")]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = Path(a.out)
    rows = []
    if out.exists() and a.phase != "all":
        with open(out) as fh:
            rows = list(csv.DictReader(fh))
    bin_dir = Path(a.bin).resolve()
    if a.phase == "plot":  # only the table and figure (the curves panel needs --keep)
        report(rows, out, Path(a.keep) if a.keep else None)
        return
    work = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="scaling-triaxial-"))
    work.mkdir(parents=True, exist_ok=True)
    git = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    setting = f"increment {a.increment:g}, tolerance {a.tolerance:g}, mu {a.mu:g}, mu_prep {a.mu_prep:g}"

    def put(r):
        nonlocal rows
        r.update(git=git, setting=setting)
        key = (int(r["n"]), r["stage"], int(r["threads"]))
        rows = [x for x in rows if (int(float(x["n"])), x["stage"], int(float(x["threads"]))) != key] + [r]
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(out, "w", newline="") as fh:  # after every run: a killed bench keeps what it measured
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(sorted(rows, key=lambda x: (x["stage"], int(float(x["threads"])), int(float(x["n"])))))
        print("  " + ", ".join(f"{k} {r[k]:.4g}" if isinstance(r[k], float) else f"{k} {r[k]}"
                               for k in COLUMNS if k in r and k not in ("git", "setting")), flush=True)

    def deform(n, dense, threads, strain):
        tag = f"{n}-t{threads}"
        run = work / f"triaxial-{tag}.h5"
        log = work / f"triaxial-{tag}.log"
        print(f"scaling_triaxial: N = {n}, triaxial to {strain:g}, {threads} thread(s) ...", flush=True)
        status, wall, cpu, rss, progress = run_timed(
            [bin_dir / "deform", dense, "--mode", "triaxial", "--strain", strain, "--increment", a.increment,
             "--tolerance", a.tolerance, "--mu", a.mu, "--pressure", a.pressure, "--threads", threads,
             "--out", run, "--force", "--log-level", "debug"], log, a.timeout, env, DEFORM_PROGRESS, a.reuse, run)
        inc, cpu_inc, wall_inc = per_increment(progress, wall, cpu)
        r = {"n": n, "stage": "triaxial", "threads": threads, "status": status, "strain": strain, "wall_s": wall,
             "cpu_s": cpu, "peak_rss_mib": rss / 1024.0, "rss_kib_per_particle": rss / n, "increments": inc,
             "cpu_per_increment_s": cpu_inc, "wall_per_increment_s": wall_inc}
        if status == "ok":
            o = read_run(run)
            steps = float(np.sum(o["relaxation_steps"][1:]))
            r.update(fire_steps_per_increment=steps / max(1, inc),
                     cpu_per_fire_step_ms=1e3 * cpu_inc * inc / steps if steps > 0 else float("nan"),
                     newton_per_increment=float(np.sum(o["iterations"][1:])) / max(1, inc),
                     nonconverged=int(np.sum(o["converged"][1:] == 0)), phi0=float(o["solid_fraction"][0]),
                     phi=float(o["solid_fraction"][-1]), z=float(o["coordination"][-1]),
                     q_over_p=float(o["stress_ratio"][-1]), eps_v=float(o["volumetric_strain"][-1]))
        else:
            print(log.read_text()[-1500:], file=sys.stderr)
        return r, progress, run

    for n in ns if a.phase != "threads" else ns[-1:]:
        loose, dense = work / f"loose-{n}.h5", work / f"dense-{n}.h5"
        if not (a.reuse and loose.exists()):
            subprocess.check_call([bin_dir / "pack", "--dim", "3", "--n", str(n), "--phi", "0.30", "--seed",
                                   str(a.seed), "--out", loose, "--force", "--log-level", "warn"])
        print(f"scaling_triaxial: N = {n}, compact (mu_prep {a.mu_prep:g}) ...", flush=True)
        status, wall, cpu, rss, _ = run_timed(
            [bin_dir / "compact", loose, "--phi", "0.66", "--stop-at-jamming", "--pressure", a.pressure,
             "--mu", a.mu_prep, "--threads", "1", "--out", dense, "--force", "--log-level", "debug"],
            work / f"compact-{n}.log", a.timeout, env, COMPACT_PROGRESS, a.reuse, dense)
        if status != "ok":
            sys.exit(f"scaling_triaxial: compact failed at N = {n}: see {work}/compact-{n}.log")
        if a.phase != "threads":
            put({"n": n, "stage": "compact", "threads": 1, "status": status, "wall_s": wall, "cpu_s": cpu,
                 "peak_rss_mib": rss / 1024.0, "rss_kib_per_particle": rss / n})
            r1, _, _ = deform(n, dense, 1, a.strain)
            put(r1)
        if a.phase in ("all", "threads") and n == ns[-1]:
            r2, prog2, run2 = deform(n, dense, 2, a.threads_strain)
            prog1 = progress_of(work / f"triaxial-{n}-t1.log") or []
            K = max((int(k) for k, _, _, _ in prog2), default=0)
            w1, w2 = wall_between(prog1, K), wall_between(prog2, K)
            r2["speedup_2_threads"] = w1 / w2 if w2 > 0 else float("nan")
            run1 = work / f"triaxial-{n}-t1.h5"
            if r2["status"] == "ok" and run1.exists():
                q1, q2 = read_run(run1)["stress_ratio"], read_run(run2)["stress_ratio"]
                m = min(len(q1), len(q2))
                r2["max_dq_over_p_threads"] = float(np.max(np.abs(q1[:m] - q2[:m])))
            print(f"  2 threads over {K} increments: {w2:.1f} s wall against {w1:.1f} s with 1 "
                  f"(speed-up {r2['speedup_2_threads']:.2f}x)", flush=True)
            put(r2)

    report(rows, out, work)


def report(rows, out, work):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    print(f"{'stage':9} {'N':>6} {'thr':>3} {'status':>7} {'wall s':>8} {'CPU s':>8} {'incr':>5} {'CPU/inc':>8} "
          f"{'FIRE/inc':>8} {'ms/FIRE':>7} {'RSS MiB':>8} {'KiB/part':>8} {'phi0':>6} {'q/p':>6} {'eps_v':>8} "
          f"{'x2 thr':>6}")
    for r in sorted(rows, key=lambda x: (x["stage"], int(float(x["threads"])), int(float(x["n"])))):
        print(f"{r['stage']:9} {int(float(r['n'])):>6} {int(float(r['threads'])):>3} {r['status']:>7} "
              f"{num(r['wall_s']):8.1f} {num(r['cpu_s']):8.1f} {num(r.get('increments')):5.0f} "
              f"{num(r.get('cpu_per_increment_s')):8.3f} {num(r.get('fire_steps_per_increment')):8.0f} "
              f"{num(r.get('cpu_per_fire_step_ms')):7.3f} {num(r['peak_rss_mib']):8.1f} "
              f"{num(r['rss_kib_per_particle']):8.2f} {num(r.get('phi0')):6.3f} {num(r.get('q_over_p')):6.3f} "
              f"{num(r.get('eps_v')):8.5f} {num(r.get('speedup_2_threads')):6.2f}")
    tri_all = sorted([r for r in rows if r["stage"] == "triaxial" and int(float(r["threads"])) == 1],
                     key=lambda x: int(float(x["n"])))
    tri = [r for r in tri_all if r["status"] == "ok"]
    if work is not None:
        # The cost per increment over the strain range every single-thread run covered (also a run
        # stopped at the timeout): the first K increments.
        progs = {int(float(r["n"])): progress_of(work / f"triaxial-{int(float(r['n']))}-t1.log") or [] for r in tri_all}
        reached = [max((int(k) for k, _, _, _ in pr), default=0) for pr in progs.values()]
        K = min(reached) if reached else 0
        pts = []
        for n, pr in sorted(progs.items()):
            c = {int(k): cc for k, _, _, cc in pr}
            if K > 0 and 0 in c and K in c:
                pts.append((n, (c[K] - c[0]) / K))
        if len(pts) >= 2:
            b, _ = fit(*zip(*pts))
            big = [x for x in pts if x[0] >= 1000]
            b34 = fit(*zip(*big))[0] if len(big) >= 2 else float("nan")
            print(f"CPU per increment over the first {K} increments: " +
                  ", ".join(f"N = {n}: {v:.3f} s" for n, v in pts) + f"; N^{b:.2f} (10^3-10^4: N^{b34:.2f})")
    comp = sorted([r for r in rows if r["stage"] == "compact" and r["status"] == "ok"], key=lambda x: int(float(x["n"])))
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.4))
    nn = [int(float(r["n"])) for r in tri]
    for key, label, mk in (("cpu_per_increment_s", "CPU per increment [s]", "o"),
                           ("cpu_per_fire_step_ms", "CPU per FIRE step [ms]", "s")):
        y = [num(r.get(key)) for r in tri]
        b, _ = fit(nn, y)
        big = [(x, v) for x, v in zip(nn, y) if x >= 1000]
        b34, _ = fit(*zip(*big)) if len(big) >= 2 else (float("nan"), 0)
        print(f"fit triaxial {key}: N^{b:.2f} over N = {nn}; N^{b34:.2f} from 10^3 to 10^4")
        if nn:
            axes[0].loglog(nn, y, marker=mk, label=f"{label}: N^{b:.2f} (10^3-10^4: N^{b34:.2f})")
    y = [num(r.get("fire_steps_per_increment")) for r in tri]
    b, _ = fit(nn, y)
    print(f"fit triaxial FIRE steps per increment: N^{b:.2f} over N = {nn}")
    if nn:
        axes[1].loglog(nn, y, "D-", color="C2", label=f"FIRE steps per increment (N^{b:.2f})")
    nc = [int(float(r["n"])) for r in comp]
    yc = [num(r["cpu_s"]) for r in comp]
    bc, _ = fit(nc, yc)
    print(f"fit compact (mu_prep) CPU: N^{bc:.2f} over N = {nc}")
    if nc:
        axes[1].loglog(nc, yc, "^-", color="C3", label=f"compact to jamming, CPU [s] (N^{bc:.2f})")
    for rs, lab, mk in ((comp, "compact", "^"), (tri, "triaxial", "o")):
        if rs:
            axes[2].semilogx([int(float(r["n"])) for r in rs], [num(r["rss_kib_per_particle"]) for r in rs], mk + "-",
                             label=lab)
    for ax in axes[:2]:
        if ax.lines:
            reference_powers(ax, (1.0, 1.3), goal_label="N^1.3 (goal, per increment)")
    if work is not None:
        for r in tri:
            run = work / f"triaxial-{int(float(r['n']))}-t1.h5"
            if run.exists():
                o = read_run(run)
                axes[3].plot(100 * o["time"], o["stress_ratio"], lw=0.9, label=f"N = {int(float(r['n']))}")
    setting = tri[0]["setting"] if tri else ""
    axes[0].set(xlabel="N spheres", ylabel="CPU [s] or [ms]", title="triaxial: cost per increment and per FIRE step")
    axes[1].set(xlabel="N spheres", ylabel="steps / CPU s", title="FIRE steps per increment; compaction CPU")
    axes[2].set(xlabel="N spheres", ylabel="peak RSS per particle [KiB] (~20 MiB binary + libraries)",
                title="memory")
    axes[3].set(xlabel="axial strain [%]", ylabel="stress ratio q/p", title=f"triaxial curves ({setting})")
    save_figure(fig, axes, out)


if __name__ == "__main__":
    main()
