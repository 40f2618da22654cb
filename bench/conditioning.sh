#!/usr/bin/env bash
# Conditioning of K near jamming and solver iterations against Z' - 2D:
# bench/results/conditioning.{csv,png} and conditioning-fit.txt (fitted exponents).
# Usage: bench/conditioning.sh BIN_DIR [--quick|--full]
#   default (make bench): 96 frictionless spheres, 2 seeds, 7 pressures P = 1e-6 ... 1e-2:
#            a few minutes (docs/robustness.md has the measured time and table)
#   --quick: 96 spheres, 1 seed, P = 1e-6 ... 1e-2 (decades): ~1 min
#   --full:  200 spheres, 2 seeds, P = 1e-7 ... 1e-2 (half decades): ~25 min CPU
# GRANULAR_CONDITIONING_ARGS overrides the bench_conditioning options (see bench/conditioning/main.cpp).
set -euo pipefail
bin=${1:-build/bin}
here=$(cd "$(dirname "$0")" && pwd)
out=$here/results
mkdir -p "$out"
case "${2:-}" in
  --quick) args=(--n 96 --seeds 1 --pressures 1e-6,1e-5,1e-4,1e-3,1e-2) ;;
  --full) args=(--n 200 --seeds 2) ;;
  *) args=(--n 96 --seeds 2 --pressures 1e-6,1e-5,3e-5,1e-4,3e-4,1e-3,1e-2) ;;
esac
if [ -n "${GRANULAR_CONDITIONING_ARGS:-}" ]; then
  read -r -a args <<<"$GRANULAR_CONDITIONING_ARGS"
fi
"$bin/bench_conditioning" "${args[@]}" --out "$out/conditioning.csv.tmp"
mv "$out/conditioning.csv.tmp" "$out/conditioning.csv"
/usr/bin/python3 "$here/conditioning.py" "$out/conditioning.csv" "$out/conditioning.png"
