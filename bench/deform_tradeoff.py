#!/usr/bin/python3
"""Speed/accuracy trade of `deform`: a triaxial ensemble (mu = 0.5, dense packings jammed
at P, sigma_2 = sigma_3 = P; 48 and 1000 spheres to 10 % axial strain) run over a grid
of (strain increment, equilibrium tolerance, linear solver) settings. A solver written SOLVER/WAY
also passes --equilibrate WAY (deform's default with friction is relaxation first;
"cholmod/newton" is the Newton-first loop, the paper's). For each setting: CPU time
(user + sys of the deform process; the machine may be shared, so wall time is recorded too but not
plotted), and the error of the ensemble-mean stress-ratio and dilatancy curves relative to the
reference setting (the first of the grid), RMS and max over the strain both reached. Runs that stop
early (exit 1) or hit the CPU cap are kept, counted, and compared over the strain they reached; they
are not eligible for the Pareto front. Results of the same deform binary and command are reused
from --work (--fresh reruns).

Writes bench/results/deform_tradeoff.csv and deform_tradeoff.png (Pareto plot).

  /usr/bin/python3 bench/deform_tradeoff.py --bin build/bin [--quick] [--sizes 48,1000]
Runs with one OpenMP and one OpenBLAS thread (--threads 1, OPENBLAS_NUM_THREADS=1).
"""
import argparse
import csv
import json
import os
import pathlib
import resource
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"

# The grid, per size: explicit settings (increment, tolerance, solver), the first is the reference.
# Newton first a 48-sphere run to 10 % costs ~170 s whatever the increment, and one 1000-sphere
# increment of 1e-4 ~4 CPU-minutes. With relaxation first (deform's default with friction) the
# 48-sphere reference costs ~12 s per realization and the 1000-sphere one ~2 s per increment, so both
# sizes run to 10 %. Measured totals: docs/deform.md "Speed and accuracy".
FULL = {
    48: dict(
        seeds=[1, 2, 3, 4, 5, 6], strain=0.10, mu_prep=0.1,
        cpu_cap=dict(default=1200, relaxation=300),
        settings=[  # in order of importance: the table is written after every point
            # phi0 0.598, 6 realizations, relaxation first: every point reaches 10 % with every
            # increment converged; the reference costs 12 s per realization (docs/deform.md).
            (1e-4, 1e-6, "cholmod"),
            (3e-4, 1e-6, "cholmod"),
            (1e-3, 1e-6, "cholmod"),
            (1e-3, 1e-4, "cholmod"),
            (3e-4, 1e-4, "cholmod"),
            (3e-3, 1e-6, "cholmod"),
            (1e-2, 1e-6, "cholmod"),
            (1e-2, 1e-4, "cholmod"),
            (3e-5, 1e-6, "cholmod"),
            # The solvers. Relaxation first needs a linear solve only when a sub-step is cut three
            # times, so --solver hardly acts (docs/deform.md "Relaxation first").
            (1e-3, 1e-6, "ldlt"),
            (1e-3, 1e-6, "cg"),
            (1e-3, 1e-6, "relaxation"),
            (1e-2, 1e-8, "cholmod"),
            (1e-5, 1e-6, "cholmod"),
            # Newton first (the paper's loop).
            (1e-3, 1e-6, "cholmod/newton"),
        ]),
    1000: dict(
        seeds=[1], strain=0.10, mu_prep=0.1,
        cpu_cap=dict(default=2400, reference=5400),
        settings=[
            # Relaxation first, one realization to 10 % (the 1000-sphere curves scatter less than a
            # 3-realization mean of 48; the scatter between realizations was measured with seeds 2, 3:
            # docs/deform.md). phi0 0.605: the reference takes 1919 s CPU, every increment converged;
            # (3e-4, 1e-2) 257 s, within the realization scatter, the recommended setting.
            (1e-4, 1e-6, "cholmod"),
            (3e-4, 1e-2, "cholmod"),
            (1e-4, 1e-2, "cholmod"),
            (3e-4, 1e-6, "cholmod"),
            (1e-3, 1e-4, "cholmod"),
            (1e-2, 1e-6, "cholmod"),
        ]),
}
# Quick (make bench --quick, < 5 min): 48 spheres, one realization, to 2 %; the tightest tolerance
# is deform's default 1e-6 (at 1e-7 the reference run of seed 2, 48 spheres, increments 1e-4,
# stopped at 6.3 % strain: Newton stalled at a residual of 1.1e-6 for 3 increments in a row).
QUICK = {
    48: dict(
        seeds=[1], strain=0.02, mu_prep=0.1,
        cpu_cap=dict(default=120),
        settings=[
            (1e-4, 1e-6, "cholmod"),
            (1e-3, 1e-6, "cholmod"),
            (1e-3, 1e-4, "cholmod"),
            (1e-2, 1e-4, "cg"),
            (1e-4, 1e-6, "cholmod/newton"),
            (1e-3, 1e-6, "cholmod/newton"),
        ]),
}
MU = 0.5
PRESSURE = 4e-5
PHI_DENSE = 0.66  # cap of the approach: compact --stop-at-jamming writes the state jammed at P (phi ~0.62-0.64)
# The study's packings have phi0 = 0.60, below frictionless jamming (0.61-0.63 at 48 spheres, 0.633-0.637 at
# 1000): they are jammed at P with a small preparation friction mu_prep = 0.1 (the grid's per-size mu_prep).
# Measured, seeds 1-6 at 48 spheres: 0.599 0.588 0.594 0.598 0.601 0.610 (mean 0.598; at mu_prep 0.05 the
# mean is 0.610); seeds 1-3 at 1000: 0.605 0.598 0.599 (seed 1 at 0.05: 0.607, at 0.15: 0.596).
# mu_prep <= mu, so deform's frictional consolidation (row 0) keeps the density.
# --mu-prep 0 gives frictionless-jammed packings instead (phi0 0.613-0.633).


ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")


def sh(cmd, log=None, cpu_cap=None):
    """Run cmd; returns (process, wall seconds, CPU seconds = user + sys of the child). cpu_cap: CPU
    seconds after which the child gets SIGXCPU (RLIMIT_CPU; SIGKILL 30 s later).

    The CPU time is the child's own (os.wait4 on its pid), so runs may go on beside each other: the
    difference of RUSAGE_CHILDREN before and after would also count every other child that ended
    meanwhile."""
    def limit():
        if cpu_cap:
            resource.setrlimit(resource.RLIMIT_CPU, (int(cpu_cap), int(cpu_cap) + 30))

    t0 = time.monotonic()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        p = subprocess.Popen([str(c) for c in cmd], stdout=out, stderr=err, text=True, env=ENV, preexec_fn=limit)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        dt = time.monotonic() - t0
        out.seek(0)
        err.seek(0)
        p.stdout, p.stderr = out.read(), err.read()
    cpu = usage.ru_utime + usage.ru_stime
    if log is not None:
        log.write(" ".join(map(str, cmd)) + f"\n  -> {p.returncode} in {dt:.2f}s wall, {cpu:.2f}s CPU\n{p.stderr}\n")
        log.flush()
    return p, dt, cpu


def cached_run(cmd, out, key, log):
    """Run cmd, which writes `out`, unless `out` and its record out.times (CPU s, wall s, key) are
    there with the same key (what the run depends on: the binary's mtime, the settings); exits when
    the run fails. Returns (CPU, wall) seconds."""
    record = out.with_suffix(".times")
    if out.exists() and record.exists():
        lines = record.read_text().split("\n")
        if lines[2:3] == [key]:
            return float(lines[0]), float(lines[1])
    p, wall, cpu = sh(cmd, log)
    if p.returncode != 0:
        sys.exit(f"{pathlib.Path(str(cmd[0])).name} failed: {' '.join(map(str, cmd))}\n{p.stderr}")
    record.write_text(f"{cpu}\n{wall}\n{key}")
    return cpu, wall


def make_input(bin_dir, work, n, seed, mu_prep, log, phi=PHI_DENSE):
    loose = work / f"loose_{n}_{seed}.h5"
    dense = work / (f"dense_{n}_{seed}.h5" if mu_prep == 0 else f"dense_{n}_{seed}_mp{mu_prep:g}.h5")
    if dense.exists():
        return dense
    sh([bin_dir / "pack", "--dim", 3, "--n", n, "--phi", 0.3, "--seed", seed, "--out", loose, "--force"], log)
    # Jammed at P by compact's default (FIRE) approach. A target beyond reach with shear cycles, as
    # before, now makes compact exit 1 ("target phi not reached") and write nothing. The FIRE approach
    # can reach the cap unjammed (48 spheres, seed 2: phi 0.66 with p = 2.8e-12, exit 0, "NOT
    # JAMMED"); the paper's Newton approach then jams it (phi 0.6125).
    cmd = [bin_dir / "compact", loose, "--phi", phi, "--stop-at-jamming", "--pressure", PRESSURE,
           "--mu", mu_prep, "--threads", 1, "--out", dense, "--force"]
    p, _, _ = sh(cmd, log)
    if p.returncode == 0 and "NOT JAMMED" in p.stderr and mu_prep == 0:
        p, _, _ = sh(cmd + ["--approach", "newton"], log)
    if p.returncode != 0 or not dense.exists() or "NOT JAMMED" in p.stderr:
        dense.unlink(missing_ok=True)
        sys.exit(f"compact failed for n={n} seed={seed}: {p.stderr.strip()}")
    return dense


def solid_fraction(path):
    """phi of the packing deform starts from: the last value compact recorded."""
    with h5py.File(path) as f:
        return float(f["observables/compaction_solid_fraction/value"][-1])


def curves(path):
    with h5py.File(path) as f:
        t = f["observables/stress_ratio/time"][()]
        q = f["observables/stress_ratio/value"][()]
        ev = f["observables/volumetric_strain/value"][()]
        conv = f["observables/converged/value"][()]
        it = f["observables/iterations/value"][()]
    return t, q, ev, conv, it


def parse_settings(text):
    """'1e-3:1e-6:cholmod,1e-2:1e-4:cg' -> [(1e-3, 1e-6, 'cholmod'), ...]"""
    out = []
    for item in text.split(","):
        inc, tol, sol = item.split(":")
        out.append((float(inc), float(tol), sol))
    return out


def binary_stamp(path):
    st = pathlib.Path(path).stat()
    return f"{st.st_size}:{st.st_mtime_ns}"


def run_one(bin_dir, inp, out, n, seed, setting, strain, mu, cap, reuse, log):
    """One deform run, or its cached result (same binary, same command). Returns a dict with the
    status ('done', 'stopped': exit 1 with a file, 'capped': killed at the CPU cap with a checkpoint,
    'failed'), CPU and wall seconds, and the curves."""
    inc, tol, sol = setting
    sol, _, way = sol.partition("/")
    # Checkpoints every 0.5 % strain (every 1/20 of a shorter run): a run killed at the CPU cap keeps
    # its rows up to there.
    every = max(1, int(round(min(0.005, strain / 20) / inc)))
    cmd = [bin_dir / "deform", inp, "--mode", "triaxial", "--strain", strain, "--mu", mu, "--pressure", PRESSURE,
           "--increment", inc, "--tolerance", tol, "--solver", sol, "--snapshot-every", every, "--threads", 1,
           "--log-level", "warn", "--out", out, "--force"] + (["--equilibrate", way] if way else [])
    side = out.with_suffix(".json")
    key = dict(cmd=" ".join(map(str, cmd)), binary=binary_stamp(bin_dir / "deform"), cap=cap)
    meta = None
    if reuse and side.exists() and (out.exists() or json.loads(side.read_text()).get("status") == "failed"):
        old = json.loads(side.read_text())
        if all(old.get(k) == v for k, v in key.items()):
            meta = old
    if meta is None:
        p, dt, dc = sh(cmd, log, cpu_cap=cap)
        if p.returncode == 0:
            status = "done"
        elif p.returncode == 1 and out.exists():
            status = "stopped"  # no progress in 3 increments: the file holds the rows up to there
        elif p.returncode in (-signal.SIGXCPU, -signal.SIGKILL) and out.exists():
            status = "capped"
        else:
            status = "failed"
        msg = p.stderr.strip().splitlines()[-1][:200] if p.stderr.strip() else ""
        meta = dict(key, status=status, returncode=p.returncode, cpu_s=dc, wall_s=dt, message=msg)
        side.write_text(json.dumps(meta))
    if meta["status"] != "failed":
        meta["curves"] = curves(out)
    if meta["status"] != "done":
        print(f"  n={n} seed={seed} {inc:g} {tol:g} {sol}: {meta['status']} (exit {meta['returncode']}, "
              f"{meta['cpu_s']:.0f} s CPU): {meta['message']}", flush=True)
    return meta


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--quick", action="store_true", help="fewer grid points and realizations (< 5 min)")
    ap.add_argument("--sizes", help="comma-separated sizes of the grid (default: all of it)")
    ap.add_argument("--settings", help="replace the grid: INC:TOL:SOLVER,... (the first is the reference)")
    ap.add_argument("--seeds", help="replace the realizations: 1,2,...")
    ap.add_argument("--mu", type=float, default=MU, help="friction (the study's: 0.5)")
    ap.add_argument("--mu-prep", type=float, default=None, help="preparation friction of the packings (default: "
                    "the grid's per size, phi0 ~0.60; 0: frictionless jamming, phi0 0.61-0.64)")
    ap.add_argument("--work", default=os.environ.get("TMPDIR", "/tmp") + "/granular_deform_tradeoff")
    ap.add_argument("--fresh", action="store_true", help="rerun every point (default: reuse the results in "
                    "--work of the same deform binary and command)")
    ap.add_argument("--out", help="table path (default bench/results/deform_tradeoff.csv, with --quick "
                    "deform_tradeoff_quick.csv: a quick run does not overwrite the full study's committed results)")
    a = ap.parse_args()
    a.out = a.out or str(RESULTS / ("deform_tradeoff_quick.csv" if a.quick else "deform_tradeoff.csv"))
    grid = QUICK if a.quick else FULL
    bin_dir = pathlib.Path(a.bin)
    work = pathlib.Path(a.work) / ("quick" if a.quick else "")  # run files are named without the strain
    work.mkdir(parents=True, exist_ok=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    log = open(work / "log.txt", "a")
    sizes = [int(s) for s in a.sizes.split(",")] if a.sizes else sorted(grid)
    if any(n not in grid for n in sizes):
        sys.exit(f"--sizes: the grid has {sorted(grid)}")
    rows = []
    for n in sizes:
        g = grid[n]
        seeds = [int(s) for s in a.seeds.split(",")] if a.seeds else g["seeds"]
        settings = parse_settings(a.settings) if a.settings else list(g["settings"])
        ref_setting = settings[0]
        strain = g["strain"]
        x = np.linspace(0.0, strain, 201)  # common strain axis of the error
        mu_prep = g["mu_prep"] if a.mu_prep is None else a.mu_prep
        inputs = {s: make_input(bin_dir, work, n, s, mu_prep, log) for s in seeds}
        phi0 = float(np.mean([solid_fraction(inputs[s]) for s in seeds]))
        per_seed_ref = None
        means = {}
        for setting in settings:
            inc, tol, sol = setting
            cap = g["cpu_cap"].get("reference" if setting == ref_setting else sol.partition("/")[0], g["cpu_cap"]["default"])
            q_all, ev_all, wall, cpu, incs, iters, nonconv = [], [], 0.0, 0.0, 0, 0, 0
            status = dict(done=0, stopped=0, capped=0, failed=0)
            reached = strain
            for s in seeds:
                prep = "" if mu_prep == 0 else f"_mp{mu_prep:g}"
                out = work / f"run_{n}_{s}{prep}_{inc:g}_{tol:g}_{sol.replace('/', '-')}.h5"
                m = run_one(bin_dir, inputs[s], out, n, s, setting, strain, a.mu, cap, not a.fresh, log)
                status[m["status"]] += 1
                wall += m["wall_s"]
                cpu += m["cpu_s"]
                if m["status"] == "failed":
                    reached = 0.0
                    continue
                t, q, ev, conv, it = m["curves"]
                reached = min(reached, float(t[-1]))
                qi, ei = np.interp(x, t, q), np.interp(x, t, ev)
                qi[x > t[-1] + 1e-12] = np.nan
                ei[x > t[-1] + 1e-12] = np.nan
                q_all.append(qi)
                ev_all.append(ei)
                incs += len(t) - 1
                iters += int(it.sum())
                nonconv += int((conv == 0).sum())
            row = dict(n=n, realizations=len(seeds), mu_prep=mu_prep, phi0=phi0, increment=inc, tolerance=tol, solver=sol,
                       cpu_s=cpu / len(seeds), wall_s=wall / len(seeds), cpu_cap_s=cap,
                       ms_per_increment=1e3 * cpu / max(incs, 1), newton_per_increment=iters / max(incs, 1),
                       increments=incs, nonconverged=nonconv, stopped=status["stopped"], capped=status["capped"],
                       failed=status["failed"], strain_reached=reached)
            if status["failed"] == 0:
                means[setting] = (np.mean(q_all, axis=0), np.mean(ev_all, axis=0))
                if setting == ref_setting:
                    per_seed_ref = (np.array(q_all), np.array(ev_all))
            if ref_setting not in means:
                sys.exit(f"the reference setting {ref_setting} did not run (n = {n})")
            if setting in means:
                qr, er = means[ref_setting]
                qm, em = means[setting]
                both = ~np.isnan(qr) & ~np.isnan(qm)
                qr, er, qm, em = qr[both], er[both], qm[both], em[both]
                row.update(strain_compared=float(x[both].max()) if both.any() else 0.0,
                           err_ratio_rms=float(np.sqrt(np.mean((qm - qr) ** 2))),
                           err_ev_rms=float(np.sqrt(np.mean((em - er) ** 2))),
                           err_ratio_max=float(np.max(np.abs(qm - qr))), err_ev_max=float(np.max(np.abs(em - er))),
                           ratio_end=float(qm[-1]), ev_end=float(em[-1]))
            else:
                row.update(strain_compared=0.0, err_ratio_rms=np.nan, err_ev_rms=np.nan, err_ratio_max=np.nan,
                           err_ev_max=np.nan, ratio_end=np.nan, ev_end=np.nan)
            # The statistical yardstick: standard error of the reference ensemble mean (RMS over strain).
            sem_q = sem_e = np.nan
            if per_seed_ref is not None and len(seeds) > 1:
                rq, re_ = per_seed_ref
                ok = ~np.isnan(rq).any(axis=0)
                sem_q = float(np.sqrt(np.mean((rq[:, ok].std(axis=0, ddof=1) / np.sqrt(len(seeds))) ** 2)))
                sem_e = float(np.sqrt(np.mean((re_[:, ok].std(axis=0, ddof=1) / np.sqrt(len(seeds))) ** 2)))
            row.update(ref_sem_ratio=sem_q, ref_sem_ev=sem_e, reference=int(setting == ref_setting))
            rows.append(row)
            print(f"n={n:5d} inc={inc:7.0e} tol={tol:7.0e} {sol:10s} CPU {row['cpu_s']:8.1f}s (wall {row['wall_s']:.0f}s) "
                  f"({row['ms_per_increment']:7.1f} ms/inc, {row['newton_per_increment']:5.1f} it) "
                  f"err q/p {row['err_ratio_rms']:.2e} ev {row['err_ev_rms']:.2e}  nonconv {nonconv} "
                  f"stopped {status['stopped']} capped {status['capped']} failed {status['failed']} "
                  f"compared to {row['strain_compared']:.4f}", flush=True)
            # Written after every point: a long study that dies leaves its table so far.
            write_csv(rows, a.out)
    write_csv(rows, a.out)
    plot(rows, pathlib.Path(a.out).with_suffix(".png"), a.mu, {n: grid[n]["strain"] for n in sizes})
    print(f"wrote {a.out} and {pathlib.Path(a.out).with_suffix('.png')}")


def write_csv(rows, path):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def complete(r):
    """A point that reached the full strain in every realization (only those can be on the front)."""
    return r["stopped"] == 0 and r["capped"] == 0 and r["failed"] == 0


def pareto(points):
    """Indices of the non-dominated points (smaller time and smaller error)."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], np.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot(rows, path, mu, strains):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted({r["n"] for r in rows})
    fig, axes = plt.subplots(len(sizes), 2, figsize=(12, 4.6 * len(sizes)), squeeze=False)
    markers = {"cholmod": "o", "ldlt": "s", "cg": "^", "relaxation": "D"}
    incs = sorted({r["increment"] for r in rows})
    cmap = plt.get_cmap("viridis")
    color = {inc: cmap(i / max(len(incs) - 1, 1)) for i, inc in enumerate(incs)}
    floor = 1e-6
    for row_ax, n in zip(axes, sizes):
        rs = [r for r in rows if r["n"] == n and not r["reference"] and np.isfinite(r["err_ratio_rms"])
              and r["strain_compared"] > 0]
        ref = [r for r in rows if r["n"] == n and r["reference"]][0]
        if not rs:
            for ax in row_ax:
                ax.axis("off")
                ax.text(0.5, 0.5, f"{n} spheres: no point to compare (the runs were capped before their first "
                        f"increment;\nthe reference reached {ref['strain_reached']:.2g} in {ref['cpu_s']:.0f} s CPU; "
                        "see the CSV)", ha="center", va="center", fontsize=9, transform=ax.transAxes)
            continue
        for ax, key, sem_key, label in [(row_ax[0], "err_ratio_rms", "ref_sem_ratio", "stress ratio (σ1−σ3)/p"),
                                        (row_ax[1], "err_ev_rms", "ref_sem_ev", "dilatancy ε_v = ln V/V0")]:
            pts = [(r["cpu_s"], max(r[key], floor)) for r in rs]
            for r, (t, e) in zip(rs, pts):
                full = complete(r)
                newton = r["solver"].endswith("/newton")
                ax.scatter(t, e, marker="P" if newton else markers.get(r["solver"].partition("/")[0], "x"),
                           facecolor=color[r["increment"]] if full else "none", edgecolor=color[r["increment"]],
                           linewidth=1.5, s=25 + 12 * -np.log10(r["tolerance"]), alpha=0.9)
                lab = f"{r['tolerance']:.0e}".replace("e-0", "e-")
                if r["strain_compared"] < strains[n] * 0.8:
                    lab += f" (to {r['strain_compared']:.2g})"
                ax.annotate(lab, (t, e), fontsize=6,
                            xytext=(3, 3), textcoords="offset points")
            ok = [i for i, r in enumerate(rs) if complete(r)]
            front = [ok[i] for i in pareto([pts[i] for i in ok])]
            fp = sorted(pts[i] for i in front)
            if fp:
                ax.plot([p[0] for p in fp], [p[1] for p in fp], "k--", lw=0.9)
            if np.isfinite(ref[sem_key]):
                ax.axhline(ref[sem_key], color="tab:red", lw=0.9, ls=":")
            ax.axvline(ref["cpu_s"], color="gray", lw=0.9, ls="-.")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("CPU time per realization [s]")
            ax.set_ylabel(f"RMS error of {label}")
            ax.set_title(f"{n} spheres, φ0 = {ref['phi0']:.3f} (μ_prep {ref['mu_prep']:g}), triaxial μ = {mu:g}, "
                         f"to {strains[n]:.3g} axial strain", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
        handles = [plt.Line2D([], [], marker=m, ls="", color="gray", label=s) for s, m in markers.items()
                   if any(r["solver"] == s for r in rs)]
        if any(r["solver"].endswith("/newton") for r in rs):
            handles.append(plt.Line2D([], [], marker="P", ls="", color="gray", label="Newton first (cholmod)"))
        handles += [plt.Line2D([], [], marker="o", ls="", color=color[i], label=f"Δε = {i:g}") for i in incs
                    if any(r["increment"] == i for r in rs)]
        handles += [plt.Line2D([], [], marker="o", ls="", mfc="none", color="gray", label="stopped/capped early"),
                    plt.Line2D([], [], ls="--", color="k", label="Pareto front (complete runs)"),
                    plt.Line2D([], [], ls="-.", color="gray",
                               label=f"reference {ref['increment']:g}/{ref['tolerance']:g}/{ref['solver']}")]
        if np.isfinite(ref["ref_sem_ratio"]):
            handles.append(plt.Line2D([], [], ls=":", color="tab:red", label="std. error of the reference mean"))
        row_ax[1].legend(handles=handles, fontsize=7, loc="best")
    fig.suptitle("deform: CPU time vs error against the reference (label: tolerance; hollow: run stopped early)",
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
