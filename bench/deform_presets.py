#!/usr/bin/python3
"""deform's fixed-increment settings on the speed/accuracy front: the draft and reference presets
and fixed 4e-4 at tolerance 2e-2 (the standard preset, adaptive increments, is measured against
them by bench/adaptive_increments.py).

For each size, an ensemble of packings jammed at P (mu_prep 0.1, as bench/deform_tradeoff.py) is
sheared in a triaxial test (mu 0.5, sigma_2 = sigma_3 = P) to 10 % axial strain with each preset,
and with any extra settings of the grid (INCREMENT/TOLERANCE by hand). For each: the CPU time per
packing (user + sys of deform, one thread), and the RMS over strain of the difference between its
ensemble-mean curves (q/p, eps_v, Z) and the reference preset's, beside the scatter between packings
of the reference (the standard deviation over packings, RMS over strain) and the standard error of
its mean. A setting "agrees" when both differences are below the scatter between packings.

Also: frictionless runs (mu 0) by relaxation and by Newton at fixed 4e-4, tolerance 2e-2, triaxial and
simple shear, which --equilibrate relaxation (deform's default) is chosen by.

Writes bench/results/deform_presets.csv and deform_presets.png (the presets on the front of
bench/results/deform_tradeoff.csv's grid when present).

  /usr/bin/python3 bench/deform_presets.py --bin build/bin [--quick] [--sizes 48,1000]
"""
import argparse
import csv
import pathlib
import signal
import sys

import h5py
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from deform_tradeoff import PRESSURE, make_input, sh  # noqa: E402  (the same packings and runner)

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
PRESETS = ["reference", "4e-4/2e-2", "draft"]  # the first is the yardstick
FULL = {
    48: dict(seeds=[1, 2, 3, 4, 5, 6], strain=0.10, extra=["1e-4/1e-6"]),
    1000: dict(seeds=[1, 2, 3, 4, 5, 6], strain=0.10, extra=[]),
}
QUICK = {48: dict(seeds=[1, 2, 3], strain=0.03, extra=[])}
# Frictionless: relaxation against Newton (size: seeds, strain); each run capped at CAP CPU seconds
# (Newton at 1000 spheres is; the table then gives its CPU as a lower bound, to the strain reached).
FRICTIONLESS = {48: ([1, 2, 3], 0.05), 1000: ([1], 0.004)}
FRICTIONLESS_QUICK = {48: ([1], 0.01)}
CAP = 300
FRICTIONLESS_SETTING = "4e-4/2e-2"


def curves(path):
    with h5py.File(path) as f:
        o = f["observables"]
        t = o["stress_ratio/time"][()]
        return t, o["stress_ratio/value"][()], o["volumetric_strain/value"][()], o["coordination/value"][()], \
            o["converged/value"][()]


def deform(bin_dir, inp, out, strain, mu, setting, mode, log, equilibrate=None, cap=None):
    """One run; setting is a preset name or INCREMENT/TOLERANCE. Cached in out (+ .cpu). cap: CPU
    seconds after which the run is stopped (its snapshots kept: one per increment then); returns
    (CPU seconds, curves, capped)."""
    every = 1 if cap else 10 ** 6
    cmd = [bin_dir / "deform", inp, "--mode", mode, "--strain", strain, "--mu", mu, "--pressure", PRESSURE,
           "--threads", 1, "--snapshot-every", every, "--log-level", "warn", "--out", out, "--force"]
    if "/" in setting:
        inc, tol = setting.split("/")
        cmd += ["--increment", inc, "--tolerance", tol]
    else:
        cmd += ["--accuracy", setting]
    if equilibrate:
        cmd += ["--equilibrate", equilibrate]
    side = out.with_suffix(".cpu")
    key = " ".join(map(str, cmd)) + f" @{(bin_dir / 'deform').stat().st_mtime_ns}"
    cached = side.read_text().split("\n", 2) if side.exists() else []
    if len(cached) == 2:  # CPU and command only: a run that was never capped
        cached = [cached[0], "0", cached[1]]
    if out.exists() and len(cached) == 3 and cached[2] == key:
        cpu, capped = float(cached[0]), cached[1] == "1"
    else:
        p, _, cpu = sh(cmd, log, cpu_cap=cap)
        capped = p.returncode in (-signal.SIGXCPU, -signal.SIGKILL) and out.exists()
        if p.returncode != 0 and not capped:
            sys.exit(f"deform failed: {' '.join(map(str, cmd))}\n{p.stderr}")
        side.write_text(f"{cpu}\n{int(capped)}\n{key}")
    return cpu, curves(out), capped


def on_grid(x, c):
    t, q, ev, z, conv = c
    return np.interp(x, t, q), np.interp(x, t, ev), np.interp(x, t, z), int((conv == 0).sum())


def preset_rows(bin_dir, work, sizes, grid, log):
    rows = []
    for n in sizes:
        g = grid[n]
        x = np.linspace(0.0, g["strain"], 201)
        inputs = {s: make_input(bin_dir, work, n, s, 0.1, log) for s in g["seeds"]}
        per = {}
        for setting in PRESETS + g["extra"]:
            cpu, qs, es, zs, nc = [], [], [], [], 0
            for s in g["seeds"]:
                out = work / f"preset_{n}_{s}_{setting.replace('/', '_')}.h5"
                c, cur, _ = deform(bin_dir, inputs[s], out, g["strain"], 0.5, setting, "triaxial", log)
                q, e, z, k = on_grid(x, cur)
                cpu.append(c)
                qs.append(q)
                es.append(e)
                zs.append(z)
                nc += k
            per[setting] = (np.array(qs), np.array(es), np.array(zs), float(np.mean(cpu)), nc)
            print(f"n={n} {setting}: {np.mean(cpu):.1f} s CPU per packing, {nc} increments not converged", flush=True)
        rq, re_, rz = per[PRESETS[0]][:3]
        scatter = {k: float(np.sqrt(np.mean(v.std(axis=0, ddof=1) ** 2))) for k, v in
                   (("ratio", rq), ("ev", re_), ("z", rz))}
        for setting, (q, e, z, cpu, nc) in per.items():
            d = {k: float(np.sqrt(np.mean((a.mean(axis=0) - r.mean(axis=0)) ** 2))) for k, a, r in
                 (("ratio", q, rq), ("ev", e, re_), ("z", z, rz))}
            rows.append(dict(
                table="preset", n=n, packings=len(g["seeds"]), mu=0.5, mode="triaxial", strain=g["strain"],
                setting=setting, equilibrate="relaxation", cpu_s=cpu, nonconverged=nc,
                rms_ratio=d["ratio"], rms_ev=d["ev"], rms_z=d["z"],
                scatter_ratio=scatter["ratio"], scatter_ev=scatter["ev"], scatter_z=scatter["z"],
                agrees=int(d["ratio"] < scatter["ratio"] and d["ev"] < scatter["ev"]),
                speedup=per[PRESETS[0]][3] / cpu))
    return rows


def frictionless_rows(bin_dir, work, table, log, cap=CAP):
    rows = []
    for n, (seeds, strain) in table.items():
        x = np.linspace(0.0, strain, 101)
        inputs = {s: make_input(bin_dir, work, n, s, 0.0, log) for s in seeds}
        for mode in ("triaxial", "simple-shear"):
            res = {}
            for way in ("relaxation", "newton"):
                cpu, qs, reached, capped = [], [], [], 0
                for s in seeds:
                    out = work / f"frictionless_{n}_{s}_{mode}_{way}.h5"
                    c, cur, k = deform(bin_dir, inputs[s], out, strain, 0.0, FRICTIONLESS_SETTING, mode, log, way,
                                       cap=cap)
                    cpu.append(c)
                    qs.append(on_grid(x, cur)[0])
                    reached.append(float(cur[0][-1]))
                    capped += k
                res[way] = (float(np.mean(cpu)), np.array(qs), min(reached), capped)
                print(f"frictionless n={n} {mode} {way}: {np.mean(cpu):.1f} s CPU to strain {min(reached):.4g}"
                      f"{f' ({capped} capped at {cap} s)' if capped else ''}", flush=True)
            upto = min(res["relaxation"][2], res["newton"][2])
            ok = x <= upto + 1e-12
            diff = float(np.sqrt(np.mean((res["relaxation"][1].mean(0)[ok] - res["newton"][1].mean(0)[ok]) ** 2)))
            for way in ("relaxation", "newton"):
                rows.append(dict(table="frictionless", n=n, packings=len(seeds), mu=0.0, mode=mode, strain=strain,
                                 setting=FRICTIONLESS_SETTING, equilibrate=way, cpu_s=res[way][0], strain_reached=res[way][2],
                                 capped=res[way][3], rms_ratio=diff if way == "relaxation" else 0.0,
                                 speedup=res["newton"][0] / res[way][0]))
    return rows


def write(rows, path):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pr = [r for r in rows if r["table"] == "preset"]
    sizes = sorted({r["n"] for r in pr})
    curves = (("ratio", "stress ratio q/p"), ("ev", "volumetric strain ε_v"), ("z", "coordination Z"))
    fig, axes = plt.subplots(len(sizes), 3, figsize=(15, 4.3 * len(sizes)), squeeze=False)
    grid = []
    tradeoff = RESULTS / "deform_tradeoff.csv"
    if tradeoff.exists():
        with open(tradeoff) as f:
            grid = [r for r in csv.DictReader(f) if r["reference"] == "0"]
    for k, n in enumerate(sizes):
        rs = [r for r in pr if r["n"] == n]
        for j, (key, label) in enumerate(curves):
            ax = axes[k][j]
            g = [r for r in grid if int(r["n"]) == n and r["solver"] == "cholmod"]
            if g and key != "z":  # the grid has no Z column
                ax.scatter([float(r["cpu_s"]) for r in g], [float(r[f"err_{'ratio' if key == 'ratio' else 'ev'}_rms"])
                                                          for r in g],
                           s=12, color="0.7", label="grid (deform_tradeoff.csv; its own reference)")
            for r in rs:
                if r["setting"] == PRESETS[0]:
                    ax.axvline(r["cpu_s"], color="gray", ls="-.", lw=0.9, label=f"reference ({r['cpu_s']:.0f} s)")
                    continue
                preset = "/" not in r["setting"]
                ax.scatter(r["cpu_s"], max(r[f"rms_{key}"], 1e-6), s=70 if preset else 35,
                           marker="*" if preset else "o", color="tab:blue" if preset else "tab:green", zorder=3)
                ax.annotate(r["setting"], (r["cpu_s"], max(r[f"rms_{key}"], 1e-6)), fontsize=8,
                            xytext=(4, 4), textcoords="offset points")
            ax.axhline(rs[0][f"scatter_{key}"], color="tab:red", ls=":", lw=1,
                       label="scatter between packings (reference)")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("CPU time per packing [s]")
            ax.set_ylabel(f"RMS difference of the mean {label}")
            ax.set_title(f"{n} spheres, {rs[0]['packings']} packings, triaxial μ 0.5 to {rs[0]['strain']:g}",
                         fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "build" / "bin"))
    ap.add_argument("--quick", action="store_true", help="48 spheres, 3 packings, to 3 %% (a few minutes)")
    ap.add_argument("--sizes", help="comma-separated sizes (default: all)")
    ap.add_argument("--work", default="/tmp/granular_deform_presets")
    a = ap.parse_args()
    grid = QUICK if a.quick else FULL
    sizes = [int(s) for s in a.sizes.split(",")] if a.sizes else sorted(grid)
    work = pathlib.Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    log = open(work / "log.txt", "a")
    bin_dir = pathlib.Path(a.bin)
    rows = preset_rows(bin_dir, work, sizes, grid, log)
    fl = FRICTIONLESS_QUICK if a.quick else {n: v for n, v in FRICTIONLESS.items() if n in sizes}
    rows += frictionless_rows(bin_dir, work, fl, log)
    out = RESULTS / ("deform_presets_quick.csv" if a.quick else "deform_presets.csv")
    write(rows, out)
    plot(rows, out.with_suffix(".png"))
    print(f"wrote {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
