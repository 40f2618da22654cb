#!/usr/bin/env bash
# Triaxial test against YADE on one packing: bench/results/yade_triaxial.{csv,png}, our curves and YADE's
# overlaid, and the speed ratio at equal or better accuracy.
# Usage: bench/yade_triaxial.sh BIN_DIR [--quick]
#   GRANULAR_YADE_N (default 200: ~4 CPU-min; --quick: 100 spheres to 2 %, 30 s; docs/performance.md's table is
#   GRANULAR_YADE_N=1000: our reference alone is ~50 CPU min there, docs/performance.md).
set -euo pipefail
bin=${1:-build/bin}
root=$(cd "$(dirname "$0")/.." && pwd)
command -v yade >/dev/null || "$root/scripts/install-deps.sh" bench
if [ -n "${2:-}" ]; then
  exec /usr/bin/python3 "$root/bench/yade_triaxial_compare.py" --bin "$bin" --n 100 --strain 0.02 \
    --increments 1e-4,1e-3 --inertial 1e-3 --out "$root/bench/results/yade_triaxial_quick.csv"
fi
exec /usr/bin/python3 "$root/bench/yade_triaxial_compare.py" --bin "$bin"
