#!/usr/bin/python3
"""Conditioning of the stiffness matrix near jamming, and the linear solvers' cost against Z - 2D,
measured through the real tools. Writes bench/results/conditioning-tools.csv and
conditioning-tools.png (bench/conditioning.sh's bench_conditioning writes conditioning.csv/.png from
the library, 3D; this script is its 2D, tool-level companion, run by conditioning.sh with --quick).

Method. For each confining pressure P a dense packing is made by the real tools (pack, then
`compact --stop-at-jamming --pressure P`: compacted at P itself, since re-equilibrating one packing
made at a higher pressure at a much lower one does not converge, docs/robustness.md finding 6);
`deform --pressure P` (its row 0 is the consolidation at P, frame 0 the state) then does two small
simple-shear increments of min(1e-4, P), once per solver (relaxation = the paper's Southwell relaxation, cg, ldlt, cholmod). From frame 0 the
frictionless K is assembled independently (tests/robustness/stiffness.py: rattlers removed, the D
rigid translations projected out) and its spectrum computed densely: lambda_min, lambda_max,
condition number; Z' and the excess contacts over the isostatic count D(N'-1)+1. From the run
rows: Newton iterations and linear-solver iterations per increment, and whether the relaxation
run ends in the same state as the direct solver (stress difference).

Usage: bench/robustness_conditioning.py [--bin build/bin] [--quick] [--out bench/results]
  --quick: 2D only, P = 1e-6, 1e-4, 1e-2, solvers cholmod, cg, relaxation (~1 min)"""
import argparse
import csv
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "robustness"))
import physics as ph  # noqa: E402
import stiffness as st  # noqa: E402

SOLVERS = ["cholmod", "ldlt", "cg", "relaxation"]


def sh(bin_dir, name, *args, timeout=900):
    t0 = time.monotonic()
    p = subprocess.run([str(bin_dir / name), *map(str, args)], capture_output=True, text=True, timeout=timeout)
    return p, time.monotonic() - t0


def obs(path, name):
    with h5py.File(path) as f:
        return f[f"observables/{name}/value"][()]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=os.environ.get("GRANULAR_BIN", HERE.parent / "build" / "bin"), type=pathlib.Path)
    ap.add_argument("--out", default=HERE / "results", type=pathlib.Path)
    ap.add_argument("--quick", action="store_true", help="2D only, fewer pressures")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    pressures = [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2] if not a.quick else [1e-6, 1e-4, 1e-2]
    solvers = SOLVERS if not a.quick else ["cholmod", "cg", "relaxation"]
    dims = [(2, 64, "0.5:32,0.7:32", 0.5, 0.84), (3, 64, None, 0.3, 0.64)]
    if a.quick:
        dims = dims[:1]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        for dim, n, radii, phi0, phi in dims:
            loose = tmp / f"loose{dim}.h5"
            size = ["--radii", radii] if radii else ["--n", n]
            p, _ = sh(a.bin, "pack", "--dim", dim, *size, "--phi", phi0, "--seed", 11, "--out", loose)
            assert p.returncode == 0, p.stderr
            for P in pressures:
                dense = tmp / f"dense{dim}-{P:g}.h5"
                p, _ = sh(a.bin, "compact", loose, "--phi", 0.95, "--stop-at-jamming", "--pressure", P,
                          "--log-level", "warn", "--out", dense)
                if p.returncode != 0:
                    print(f"compact {dim}D at P = {P:g} failed: {p.stderr.strip()}", file=sys.stderr)
                    continue
                ref_stress = None
                for solver in solvers:
                    run = tmp / f"run{dim}-{P:g}-{solver}.h5"
                    inc = min(1e-4, P)  # of the order of the overlap: larger increments stall at low P
                    p, wall = sh(a.bin, "deform", dense, "--mode", "simple-shear", "--pressure", P, "--strain", 2 * inc,
                                 "--increment", inc, "--snapshot-every", 1, "--solver", solver, "--threads", 1,
                                 "--log-level", "warn", "--out", run)
                    row = dict(dim=dim, pressure=P, solver=solver, exit=p.returncode, wall_s=round(wall, 3))
                    if run.exists():
                        fr = ph.frame(run, 0)
                        row.update(st.condition(fr))
                        conv = obs(run, "converged")
                        it = obs(run, "iterations")
                        sit = obs(run, "solver_iterations")
                        s = obs(run, "stress")[-1]
                        if solver == "cholmod":
                            ref_stress = s
                        row.update(converged=int(conv.all()), newton_initial=int(it[0]),
                                   newton_per_increment=float(it[1:].mean()),
                                   solver_its_initial=int(sit[0]), solver_its_per_increment=float(sit[1:].mean()),
                                   solver_its_per_newton=float(sit[1:].sum() / max(1, it[1:].sum())),
                                   stress_diff_vs_cholmod=(float(np.abs(s - ref_stress).max() / np.abs(ref_stress).max())
                                                           if ref_stress is not None else np.nan))
                    else:
                        row.update(message=p.stderr.strip()[:200])
                    print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
                    rows.append(row)
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(a.out / "conditioning-tools.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    plot(rows, a.out / "conditioning-tools.png")
    print(f"-> {a.out / 'conditioning-tools.csv'}, {a.out / 'conditioning-tools.png'}")


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for dim, mk in [(2, "o"), (3, "s")]:
        base = [r for r in rows if r["dim"] == dim and r["solver"] == "cholmod" and "cond" in r]
        if not base:
            continue
        dz = np.array([r["dz"] for r in base])
        ax[0].loglog(np.maximum(dz, 1e-3), [r["cond"] for r in base], mk + "-", label=f"{dim}D cond(K)")
        ax[0].loglog(np.maximum(dz, 1e-3), [1 / r["lambda_min"] for r in base], mk + ":", label=f"{dim}D 1/lambda_min")
        for solver, c in [("cg", "C1"), ("relaxation", "C2"), ("cholmod", "C0")]:
            sr = [r for r in rows if r["dim"] == dim and r["solver"] == solver and "dz" in r]
            if sr:
                ax[1].loglog(np.maximum([r["dz"] for r in sr], 1e-3), [max(r["solver_its_per_newton"], 1) for r in sr],
                             mk + "-", color=c, label=f"{dim}D {solver}")
    for x in ax:
        x.set_xlabel("Z' - 2D (rattlers excluded)")
        x.grid(True, which="both", alpha=0.3)
        x.legend(fontsize=8)
    ax[0].set_ylabel("condition number of K (translations removed)")
    ax[1].set_ylabel("linear-solver iterations per Newton iteration")
    ax[0].set_title("K near jamming")
    ax[1].set_title("solver cost vs distance to isostaticity")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
