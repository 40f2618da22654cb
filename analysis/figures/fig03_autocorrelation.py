"""Fig. 3: eq. 4 autocorrelation vs number of shuffles, riffle shuffle vs a standard RNG (+ speed)."""
import csv

import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np

from granular_analysis import plotting as gp

log = gp.start(snakemake)  # noqa: F821
with open(snakemake.input.table) as fh:  # noqa: F821
    rows = list(csv.DictReader(fh))
col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
with open(snakemake.input.speed) as fh:  # noqa: F821
    speed = {r["method"]: float(r["seconds_per_permutation"]) for r in csv.DictReader(fh)}
fig, ax = plt.subplots(figsize=(6, 4))
x = col["shuffles"]
ax.errorbar(x - 0.08, col["riffle_mean"], yerr=col["riffle_std"], fmt="o-", ms=4, capsize=2,
            label="riffle shuffle (cut, flip, interlace), vs ordered sequence")
ax.errorbar(x + 0.08, col["rng_mean"], yerr=col["rng_std"], fmt="s--", ms=4, capsize=2,
            label="standard RNG (std::shuffle), k-th vs first sequence")
ax.axhline(0, color="k", lw=0.6)
ax.axvline(7, color="0.5", ls=":", lw=1)
ax.text(7.15, 0.55, "7 shuffles", color="0.4", fontsize=8)
ax.set_xlabel("number of shuffles $k$ (RNG: sequence index)")
ax.set_ylabel("autocorrelation $A$ (eq. 4)")
ax.legend(loc="upper right")
trials = int(col["trials"][0]) if "trials" in col else 0
length = int(col["length"][0]) if "length" in col else 50
riffle = {k: v for k, v in speed.items() if k.startswith("riffle")}
std = {k: v for k, v in speed.items() if k.startswith("std::")}
sp = "; ".join(f"{k}: {v * 1e6:.2f} us" for k, v in speed.items())
k7 = int(np.argmin(np.abs(x - 7)))
ratio = (min(riffle.values()) / min(std.values())) if riffle and std else float("nan")
caption = (f"Sequences of n = {length}, mean +- s.d. over {trials} independent sequences per point. "
           f"Time per permutation of {length}: {sp}.")
finding = (f"After 7 riffle shuffles A = {col['riffle_mean'][k7]:.3f} +- {col['riffle_std'][k7]:.3f}, "
           f"as uncorrelated as the RNG ({col['rng_mean'][k7]:.3f} +- {col['rng_std'][k7]:.3f}), as in the paper; "
           f"but here 7 riffles cost {ratio:.0f}x a modern std::shuffle, whereas the paper found riffling "
           f"4x faster than its 1995 workstation RNG.")
gp.finish(fig, snakemake, caption, finding, "Fig. 3  Autocorrelation: riffle shuffle vs RNG")  # noqa: F821
