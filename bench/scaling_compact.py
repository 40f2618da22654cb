#!/usr/bin/env python3
"""Scaling of the frictionless compaction, and of its solvers: `pack` N spheres at phi 0.30, then `compact --stop-at-jamming --pressure 4e-5` (no
shear cycles), with the default approach (row "fire": FIRE relaxation at fixed cell, O(N) per step,
then the barostat down to P) side by side with the paper's equilibrated Newton approach
(`--approach newton`, rows named by the solver: cholmod and cg, and relaxation, the paper's
Southwell method, for small N only; `--newton-max-n`, default 1000), single thread
(--threads 1 and OPENBLAS_NUM_THREADS = OMP_NUM_THREADS = 1: CHOLMOD's BLAS otherwise spins one thread
per core, which on this shared 2-core machine costs 5-6x; see docs/performance.md).

Per run: wall and CPU time (/usr/bin/time -v), peak RSS, increments, Newton iterations, time per
increment, solver share (the engine's own timer of factorize + solves, over its run time), final
phi and Z. A run that exceeds --timeout is killed and recorded as such (status "timeout").
Fits log(time) = a + b log(N) per solver over the completed runs (b = the exponent), for the whole
run and per increment, and plots both against N.

Usage: scaling_compact.py --bin BUILD/bin [--n 100,1000] [--quick] [--timeout 1500]
Environment: GRANULAR_SCALING_N (comma list) overrides --n; GRANULAR_SCALING_TIMEOUT (s).
The `make bench` default is N = 100, 1000, 10000 (--quick: 100); the Newton approach only up to
--newton-max-n (at N = 1000 it does not finish in an hour: docs/performance.md). A run past the
timeout is recorded with how far it got: phi reached, CPU time to phi 0.45 / 0.55 / 0.6.
Writes bench/results/scaling_compact.{csv,png}.
"""
import argparse
import csv
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PHI_MARKS = (0.45, 0.55, 0.6)  # CPU time to reach these phi in the approach: comparable across N even
# for runs stopped at the timeout
COLUMNS = ["n", "solver", "status", "timeout_s", "phi_reached", "increments_done",
           "cpu_to_phi_0.45", "increments_to_phi_0.45", "cpu_to_phi_0.55", "increments_to_phi_0.55",
           "cpu_to_phi_0.6", "increments_to_phi_0.6", "wall_s", "cpu_s", "peak_rss_mib", "rss_kib_per_particle", "increments",
           "iterations", "s_per_increment", "solver_seconds", "solver_share", "engine_seconds", "phi", "p_over_P",
           "z", "z_nonrattler", "rattlers", "blas_threads", "git"]


def child_hwm_kib(pid):
    """Peak resident memory (VmHWM, KiB) of the process under /usr/bin/time, or nan."""
    try:
        kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
        for line in Path(f"/proc/{kids[0]}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1])
    except (OSError, IndexError, ValueError):
        pass
    return float("nan")


def child_cpu(pid):
    """CPU seconds (user + sys) of the process under /usr/bin/time (its only child), or nan."""
    try:
        kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
        st = Path(f"/proc/{kids[0]}/stat").read_text()
        f = st[st.rindex(")") + 2:].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


PROGRESS = re.compile(r"compact: (approach|final|equilibrate): phi ([0-9.eE+-]+)")


def timed(cmd, log, timeout, env=None, progress_re=PROGRESS):
    """Run cmd (with --log-level debug) under /usr/bin/time -v. Returns status, wall, CPU, peak RSS (KiB)
    and the progress: (stage, phi, wall s, CPU s) at every increment line the tool logs (the two groups
    of `progress_re`: for deform, increment and strain), so a run killed at the timeout still says how
    far it got and how fast."""
    tfile = Path(str(log) + ".time")
    t0 = time.time()
    progress = []
    with open(log, "w") as fh:
        p = subprocess.Popen(["/usr/bin/time", "-v", "-o", str(tfile)] + [str(c) for c in cmd],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
                             start_new_session=True, env=env)
        import selectors
        sel = selectors.DefaultSelector()
        sel.register(p.stdout, selectors.EVENT_READ)
        timed_out = False
        while True:
            left = timeout - (time.time() - t0)
            if left <= 0:
                timed_out = True
                break
            if not sel.select(timeout=min(left, 5.0)):
                continue
            line = p.stdout.readline()
            if not line:
                break
            fh.write(line)
            fh.flush()  # a live log: `tail -f` shows how far a long run is
            m = progress_re.search(line)
            if m:
                progress.append((m.group(1), float(m.group(2)), time.time() - t0, child_cpu(p.pid)))
        if timed_out:
            cpu, hwm = child_cpu(p.pid), child_hwm_kib(p.pid)
            os.killpg(p.pid, signal.SIGTERM)  # our own process group only
            p.wait()
            return "timeout", time.time() - t0, cpu, hwm, progress
        rc = p.wait()
    t = tfile.read_text() if tfile.exists() else ""
    if "Elapsed (wall clock)" not in t:  # /usr/bin/time itself was killed: no record, only the wall clock
        return f"exit {rc}", time.time() - t0, float("nan"), float("nan"), progress

    def field(name):
        m = re.search(re.escape(name) + r":\s*(\S+)", t)
        return m.group(1) if m else None

    parts = [float(x) for x in field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")]
    wall = sum(v * 60 ** (len(parts) - 1 - k) for k, v in enumerate(parts))
    cpu = float(field("User time (seconds)")) + float(field("System time (seconds)"))
    rss = float(field("Maximum resident set size (kbytes)"))
    return ("ok" if rc == 0 else f"exit {rc}"), wall, cpu, rss, progress


def at_phi(progress, phi):
    """CPU seconds and increments until the approach first reached phi (nan if it did not)."""
    for k, (stage, ph, w, c) in enumerate(progress):
        if ph >= phi:
            return c, k + 1
    return float("nan"), float("nan")


def params(path):
    import h5py
    with h5py.File(path, "r") as f:
        return {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in f["parameters"].attrs.items()}


def fit(ns, ts):
    ns, ts = np.asarray(ns, float), np.asarray(ts, float)
    ok = np.isfinite(ts) & (ts > 0)
    if ok.sum() < 2:
        return float("nan"), float("nan")
    b, a = np.polyfit(np.log(ns[ok]), np.log(ts[ok]), 1)
    return b, a


def reference_powers(ax, powers, goal=1.3, goal_label="N^1.3 (goal)"):
    """Dotted guide lines N^b from N = 100 to 10^4 (b in `powers`), anchored at twice the lower y
    limit, without changing the axis limits."""
    styles = {1.0: "k:", goal: "k--", 2.0: "k-."}
    nref = np.array([100.0, 1e4])
    lo, hi = ax.get_ylim()
    for b in powers:
        ax.loglog(nref, lo * 2 * (nref / 100) ** b, styles.get(b, "k-"), lw=0.8,
                  label=goal_label if b == goal else f"N^{b:g}")
    ax.set_ylim(lo, hi)


def save_figure(fig, axes, out):
    """Grid and legend on every panel, then OUT.png beside the CSV."""
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    png = out.with_suffix(".png")
    fig.savefig(png, dpi=110)
    print(f"-> {out}, {png}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--n", default="100,1000,10000")
    ap.add_argument("--solvers", default="fire,cholmod,cg,relaxation",
                    help="fire = the default FIRE approach; the others: --approach newton with that solver")
    ap.add_argument("--newton-max-n", type=int, default=1000)
    ap.add_argument("--only", default=None, help="run only these N:solver pairs, e.g. 100:relaxation,1000:cg")
    ap.add_argument("--relaxation-max-n", type=int, default=100)
    ap.add_argument("--pressure", type=float, default=4e-5)
    ap.add_argument("--timeout", type=float, default=float(os.environ.get("GRANULAR_SCALING_TIMEOUT", 1500)))
    ap.add_argument("--timeout-relaxation", type=float, default=600.0,
                    help="wall limit of a relaxation run (it does not finish a compaction, see docs/performance.md)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "scaling_compact.csv"))
    ap.add_argument("--append", action="store_true", help="add rows to an existing CSV (replacing same n/solver)")
    ap.add_argument("--plot-only", action="store_true")
    ap.add_argument("--keep", default=None)
    ap.add_argument("--blas-threads", default="1",
                    help="OPENBLAS_NUM_THREADS / OMP_NUM_THREADS of the runs ('default': leave the environment)")
    a = ap.parse_args()
    env = dict(os.environ)
    if a.blas_threads != "default":
        env["OPENBLAS_NUM_THREADS"] = env["OMP_NUM_THREADS"] = a.blas_threads
    ns = [int(float(x)) for x in os.environ.get("GRANULAR_SCALING_N", "100" if a.quick else a.n).split(",")]
    out = Path(a.out)
    rows = []
    if (a.append or a.plot_only) and out.exists():
        with open(out) as fh:
            rows = list(csv.DictReader(fh))
    if not a.plot_only:
        bin_dir = Path(a.bin).resolve()
        work = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="scaling-compact-"))
        work.mkdir(parents=True, exist_ok=True)
        git = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                             text=True).stdout.strip()
        for n in ns:
            loose = work / f"loose-{n}.h5"
            subprocess.check_call([bin_dir / "pack", "--dim", "3", "--n", str(n), "--phi", "0.30", "--seed", "1",
                                   "--out", loose, "--force", "--log-level", "warn"])
            for solver in a.solvers.split(","):
                if solver == "relaxation" and n > a.relaxation_max_n:
                    continue
                if solver != "fire" and n > a.newton_max_n:
                    continue
                if a.only and f"{n}:{solver}" not in a.only.split(","):
                    continue
                if a.quick and solver == "relaxation":
                    continue
                dense = work / f"dense-{n}-{solver}.h5"
                print(f"scaling_compact: N = {n}, {solver} ...", flush=True)
                timeout = a.timeout_relaxation if solver == "relaxation" else a.timeout
                status, wall, cpu, rss, progress = timed(
                    [bin_dir / "compact", loose, "--phi", "0.70", "--stop-at-jamming", "--pressure", a.pressure,
                     *(["--approach", "relaxation", "--solver", "cholmod"] if solver == "fire"
                       else ["--approach", "newton", "--solver", solver]),
                     "--threads", "1", "--out", dense, "--force", "--log-level", "debug"],
                    work / f"compact-{n}-{solver}.log", timeout, env)
                r = {"n": n, "solver": solver, "status": status, "wall_s": wall, "cpu_s": cpu,
                     "peak_rss_mib": rss / 1024.0, "rss_kib_per_particle": rss / n, "git": git,
                     "blas_threads": a.blas_threads, "timeout_s": timeout,
                     "phi_reached": progress[-1][1] if progress else float("nan"),
                     "increments_done": len(progress)}
                for ph in PHI_MARKS:
                    r[f"cpu_to_phi_{ph}"], r[f"increments_to_phi_{ph}"] = at_phi(progress, ph)
                # Every logged increment (stage, phi, wall, CPU) of every run: the per-increment
                # cost at equal phi across N, also for runs stopped at the timeout.
                prog = out.with_name(out.stem + "_progress.csv")
                old = []
                if prog.exists():
                    with open(prog) as fh:
                        old = [x for x in csv.DictReader(fh)
                               if not (int(float(x["n"])) == n and x["solver"] == solver)]
                with open(prog, "w", newline="") as fh:
                    w = csv.DictWriter(fh, fieldnames=["n", "solver", "k", "stage", "phi", "wall_s", "cpu_s"])
                    w.writeheader()
                    w.writerows(old)
                    w.writerows({"n": n, "solver": solver, "k": k + 1, "stage": st, "phi": ph, "wall_s": round(wt, 3),
                                 "cpu_s": c} for k, (st, ph, wt, c) in enumerate(progress))
                if status == "ok":
                    p = params(dense)
                    inc = int(p["increments"])
                    eng = float(p["seconds"])
                    r.update(increments=inc, iterations=int(p.get("iterations", "0")),
                             s_per_increment=eng / max(1, inc), engine_seconds=eng,
                             solver_seconds=float(p.get("solver_seconds", "nan")),
                             solver_share=float(p.get("solver_seconds", "nan")) / eng if eng > 0 else float("nan"),
                             phi=float(p["solid_fraction"]),
                             p_over_P=float(p["pressure_carried"]) / float(p["pressure"]),
                             z=float(p["coordination"]), z_nonrattler=float(p["coordination_nonrattler"]),
                             rattlers=int(p["rattlers"]))
                else:
                    print((work / f"compact-{n}-{solver}.log").read_text()[-1500:], file=sys.stderr)
                print("  " + ", ".join(f"{k} {r[k]:.4g}" if isinstance(r[k], float) else f"{k} {r[k]}"
                                       for k in COLUMNS if k in r), flush=True)
                rows = [x for x in rows if not (int(float(x["n"])) == n and x["solver"] == solver)] + [r]
                out.parent.mkdir(parents=True, exist_ok=True)
                with open(out, "w", newline="") as fh:  # after every run: a killed bench keeps what it measured
                    w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
                    w.writeheader()
                    w.writerows(sorted(rows, key=lambda x: (x["solver"], int(float(x["n"])))))
    # Fits and plot.
    def num(x):
        try:
            return float(x)
        except (TypeError, ValueError):
            return float("nan")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.4))
    print(f"{'solver':11} {'N':>7} {'status':>8} {'wall s':>8} {'CPU s':>8} {'incr':>5} {'CPU/inc':>8} "
          f"{'solver %':>8} {'RSS MiB':>8} {'KiB/part':>8} {'phi':>7} {'Z nr':>6}")
    for r in sorted(rows, key=lambda x: (x["solver"], int(float(x["n"])))):
        print(f"{r['solver']:11} {int(float(r['n'])):>7} {r['status']:>8} {num(r['wall_s']):8.1f} {num(r['cpu_s']):8.1f} "
              f"{num(r.get('increments')):5.0f} {num(r['cpu_s']) / max(1.0, num(r.get('increments'))):8.3f} "
              f"{100 * num(r.get('solver_share')):8.1f} {num(r['peak_rss_mib']):8.1f} "
              f"{num(r['rss_kib_per_particle']):8.2f} {num(r.get('phi')):7.4f} {num(r.get('z_nonrattler')):6.3f}")
    markers = {"fire": "D", "cholmod": "o", "cg": "s", "ldlt": "^", "relaxation": "x"}
    colors = {"fire": "C4", "cholmod": "C0", "cg": "C1", "ldlt": "C2", "relaxation": "C3"}
    prog_rows = []
    prog = out.with_name(out.stem + "_progress.csv")
    if prog.exists():
        with open(prog) as fh:
            prog_rows = list(csv.DictReader(fh))
    # The phi range every run covered, also those stopped at the timeout: the first K increments.
    done = [int(float(r["increments_done"])) for r in rows if num(r.get("increments_done")) > 0]
    K = min(done) if done else 0
    for solver in sorted({r["solver"] for r in rows}):
        allr = sorted([r for r in rows if r["solver"] == solver], key=lambda x: int(float(x["n"])))
        mk, col = markers.get(solver, "o"), colors.get(solver, "k")
        sel = [r for r in allr if r["status"] == "ok"]
        if sel:
            n_ = [int(float(r["n"])) for r in sel]
            cpu = [num(r["cpu_s"]) for r in sel]
            b, _ = fit(n_, cpu)
            print(f"fit {solver}: CPU time ~ N^{b:.2f} over N = {n_} (finished runs)")
            axes[0].loglog(n_, cpu, marker=mk, color=col, label=solver + (f" (N^{b:.2f})" if np.isfinite(b) else ""))
            axes[3].loglog(n_, [num(r["peak_rss_mib"]) for r in sel], marker=mk, color=col, label=solver)
        to = [r for r in allr if r["status"] == "timeout"]
        if to:
            axes[0].loglog([int(float(r["n"])) for r in to], [num(r["cpu_s"]) for r in to], "^", mfc="none",
                           color=col, ms=9, label=f"{solver}: stopped at timeout (lower bound)")
            rs = [(int(float(r["n"])), num(r["peak_rss_mib"])) for r in to]
            rs = [(x, y) for x, y in rs if np.isfinite(y)]
            if rs:
                axes[3].loglog(*zip(*rs), "^", mfc="none", color=col, ms=9, label=f"{solver}: at timeout")
        # CPU time to reach phi = 0.45 (21 increments from 0.30), also from runs stopped at the timeout.
        ph = [(int(float(r["n"])), num(r.get("cpu_to_phi_0.45"))) for r in allr]
        ph = [(x, y) for x, y in ph if np.isfinite(y) and y > 0]
        if ph:
            bp, _ = fit(*zip(*ph))
            print(f"fit {solver}: CPU time to phi 0.45 ~ N^{bp:.2f} over N = {[x for x, _ in ph]}")
            axes[1].loglog(*zip(*ph), marker=mk, color=col, label=solver + (f" (N^{bp:.2f})" if np.isfinite(bp) else ""))
        # CPU time per increment over the first K increments (the phi range all runs covered):
        # from the progress file where it has the run, else CPU used / increments done for a run
        # stopped at the timeout (an upper bound: it includes the unfinished increment).
        pts, ub = [], []
        for r in allr:
            n = int(float(r["n"]))
            pr = [x for x in prog_rows if int(float(x["n"])) == n and x["solver"] == solver and int(x["k"]) == K]
            if pr:
                pts.append((n, num(pr[0]["cpu_s"]) / K))
            elif r["status"] == "timeout" and 0 < num(r.get("increments_done")) <= K + 1:
                ub.append((n, num(r["cpu_s"]) / num(r["increments_done"])))
        if pts or ub:
            allp = sorted(pts + ub)
            bk, _ = fit(*zip(*allp)) if len(allp) > 1 else (float("nan"), 0)
            print(f"fit {solver}: CPU per increment (first {K} increments) ~ N^{bk:.2f} over N = {[x for x, _ in allp]}"
                  f" ({len(ub)} of them upper bounds)")
            axes[2].loglog(*zip(*allp), "-", color=col, lw=0.8)
            if pts:
                axes[2].loglog(*zip(*pts), mk, color=col, label=solver + (f" (N^{bk:.2f})" if np.isfinite(bk) else ""))
            if ub:
                axes[2].loglog(*zip(*ub), "v", mfc="none", color=col, ms=9, label=f"{solver}: upper bound")
    for ax in axes[:3]:
        reference_powers(ax, (1.0, 1.3, 2.0))
    axes[0].set(xlabel="N spheres", ylabel="CPU time of compact [s]", title="whole compaction to P = 4e-5")
    axes[1].set(xlabel="N spheres", ylabel="CPU time [s]", title="approach phi 0.30 -> 0.45 (21 increments)")
    axes[2].set(xlabel="N spheres", ylabel="CPU time per increment [s]",
                title=f"per increment, first {K} increments (all of a FIRE run)")
    axes[3].set(xlabel="N spheres", ylabel="peak RSS [MiB] (~20 MiB: binary + libraries)", title="memory")
    save_figure(fig, axes, out)


if __name__ == "__main__":
    main()
