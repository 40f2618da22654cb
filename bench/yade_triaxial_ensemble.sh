#!/usr/bin/env bash
# Triaxial test against YADE over an ensemble of packings (the goal: ours >= 10x faster with curves
# that agree within the ensemble scatter): bench/results/yade_triaxial_ensemble.{csv,png}.
# Usage: bench/yade_triaxial_ensemble.sh BIN_DIR [--quick]
#   GRANULAR_YADE_N (default 200, 4 packings: ~10 CPU-min, estimated from the per-run costs;
#   --quick: 100 spheres, 3 packings, to 2 %, 14 s measured; GRANULAR_YADE_N=1000 with 12 packings is
#   docs/performance.md's table; --first-seed 7 checks a choice on other packings).
set -euo pipefail
bin=${1:-build/bin}
root=$(cd "$(dirname "$0")/.." && pwd)
command -v yade >/dev/null || "$root/scripts/install-deps.sh" bench
if [ -n "${2:-}" ]; then
  exec /usr/bin/python3 "$root/bench/yade_triaxial_ensemble.py" --bin "$bin" --n 100 --seeds 3 --strain 0.02 \
    --increments 3e-4:1e-2,1e-3:1e-1 --inertial 1e-3 --out "$root/bench/results/yade_triaxial_ensemble_quick.csv"
fi
exec /usr/bin/python3 "$root/bench/yade_triaxial_ensemble.py" --bin "$bin" --n "${GRANULAR_YADE_N:-200}"
