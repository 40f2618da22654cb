#!/usr/bin/python3
"""Plot and fit bench/results/conditioning.csv (written by build/bin/bench_conditioning).

Left: lambda_min, lambda_max and cond(K') = lambda_max / lambda_min of the non-rattler stiffness
matrix (rigid translations excluded) against Z' - 2D, with a least-squares power-law fit
cond ~ (Z' - 2D)^-a. Right: iterations of cg (block-Jacobi) and Southwell relaxation to the
relative residual of the CSV, with their own power-law fits. The fits use the points with
Z' - 2D > 0 (an isostatic point, Z' - 2D <= 0 by a few contacts in a small system, cannot go on a
log axis; it is listed in the printed table).

Usage: bench/conditioning.py [CSV] [PNG]   (defaults: bench/results/conditioning.{csv,png})
Prints the fitted exponents; also writes them to the PNG's title and to conditioning-fit.txt."""
import csv
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent


def load(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = {}
    for k in rows[0]:
        try:
            out[k] = np.array([float(r[k]) for r in rows])
        except ValueError:  # text columns (compact_note): kept as strings
            out[k] = np.array([r[k] for r in rows])
    return out


def fit(x, y):
    """Exponent a and prefactor c of y = c x^-a (least squares in log-log), and its std error."""
    ok = (x > 0) & (y > 0) & np.isfinite(y)
    if ok.sum() < 3:
        return np.nan, np.nan, np.nan
    A = np.vstack([np.log(x[ok]), np.ones(ok.sum())]).T
    coef, res, *_ = np.linalg.lstsq(A, np.log(y[ok]), rcond=None)
    n = ok.sum()
    dof = max(n - 2, 1)
    s2 = (res[0] / dof) if res.size else 0.0
    cov = s2 * np.linalg.inv(A.T @ A)
    return -coef[0], np.exp(coef[1]), np.sqrt(cov[0, 0])


def main():
    src = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "results" / "conditioning.csv"
    png = pathlib.Path(sys.argv[2]) if len(sys.argv) > 2 else src.with_suffix(".png")
    d = load(src)
    dz = d["dz"]
    lines = []
    a_cond, c_cond, e_cond = fit(dz, d["cond"])
    a_lmin, c_lmin, e_lmin = fit(dz, 1.0 / d["lambda_min"])
    a_cg, c_cg, e_cg = fit(dz, d["cg_iterations"])
    rx_ok = d["relaxation_ok"] > 0
    a_rx, c_rx, e_rx = fit(dz[rx_ok], d["relaxation_iterations"][rx_ok])
    lines.append(f"cond(K') ~ (Z'-2D)^-{a_cond:.2f} +- {e_cond:.2f}")
    lines.append(f"1/lambda_min ~ (Z'-2D)^-{a_lmin:.2f} +- {e_lmin:.2f}")
    lines.append(f"cg iterations ~ (Z'-2D)^-{a_cg:.2f} +- {e_cg:.2f}")
    lines.append(f"relaxation iterations ~ (Z'-2D)^-{a_rx:.2f} +- {e_rx:.2f}")
    print("  seed  P        Z'-2D    excess  rattlers  lambda_min  cond      cg_its  relax_its   relax_ok")
    for k in np.argsort(-dz):
        print(f"  {int(d['seed'][k]):4d}  {d['pressure'][k]:.0e}  {dz[k]:7.4f}  {int(d['excess_contacts'][k]):6d}"
              f"  {int(d['rattlers'][k]):8d}  {d['lambda_min'][k]:.3e}   {d['cond'][k]:.3e}  {int(d['cg_iterations'][k]):6d}"
              f"  {int(d['relaxation_iterations'][k]):10d}  {int(d['relaxation_ok'][k])}")
    print("\n".join(lines))
    (png.parent / (png.stem + "-fit.txt")).write_text("\n".join(lines) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11.5, 4.6))
    pos = dz > 0
    xs = np.geomspace(dz[pos].min(), dz[pos].max(), 50) if pos.any() else np.array([])
    seeds = sorted(set(d["seed"].astype(int)))
    marks = "osd^v<>"
    for si, seed in enumerate(seeds):
        m = pos & (d["seed"].astype(int) == seed)
        mk = marks[si % len(marks)]
        lab = f" (seed {seed})" if len(seeds) > 1 else ""
        ax[0].loglog(dz[m], d["cond"][m], mk, color="C0", label="cond(K') = lambda_max/lambda_min" + lab)
        ax[0].loglog(dz[m], d["lambda_min"][m], mk, color="C1", mfc="none", label="lambda_min" + lab)
        ax[0].loglog(dz[m], d["lambda_max"][m], mk, color="C2", mfc="none", label="lambda_max" + lab)
        ax[1].loglog(dz[m], d["cg_iterations"][m], mk, color="C3", label="cg (block-Jacobi)" + lab)
        mr = m & rx_ok
        ax[1].loglog(dz[mr], d["relaxation_iterations"][mr], mk, color="C4", label="Southwell relaxation" + lab)
        mf = m & ~rx_ok
        if mf.any():
            ax[1].loglog(dz[mf], d["relaxation_iterations"][mf], "x", color="C4", label="relaxation: cap, not reached")
    if xs.size:
        if np.isfinite(a_cond):
            ax[0].loglog(xs, c_cond * xs ** -a_cond, "-", color="C0", lw=1, label=f"fit (Z'-2D)^-{a_cond:.2f}")
        if np.isfinite(a_lmin):
            ax[0].loglog(xs, 1.0 / (c_lmin * xs ** -a_lmin), "--", color="C1", lw=1,
                         label=f"fit lambda_min ~ (Z'-2D)^{a_lmin:.2f}")
        if np.isfinite(a_cg):
            ax[1].loglog(xs, c_cg * xs ** -a_cg, "-", color="C3", lw=1, label=f"fit (Z'-2D)^-{a_cg:.2f}")
        if np.isfinite(a_rx):
            ax[1].loglog(xs, c_rx * xs ** -a_rx, "-", color="C4", lw=1, label=f"fit (Z'-2D)^-{a_rx:.2f}")
    n = int(d["n"][0])
    tol = d["tol"][0]
    ax[0].set_title(f"K' near jamming: {n} frictionless spheres, rattlers removed")
    ax[1].set_title(f"iterations to relative residual {tol:g} (shift {d['shift'][0]:g} x mean diag)")
    ax[0].set_ylabel("eigenvalue (k_n = 1) / condition number")
    ax[1].set_ylabel("solver iterations")
    for x in ax:
        x.set_xlabel("Z' - 2D (rattlers excluded)")
        x.grid(True, which="both", alpha=0.3)
        x.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print(f"-> {png}")


if __name__ == "__main__":
    main()
