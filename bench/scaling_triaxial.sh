#!/usr/bin/env bash
# Scaling of the triaxial test: bench/results/scaling_triaxial.{csv,png}: CPU per
# increment, FIRE steps per increment, memory against N, fitted exponents, and the 2-thread speed-up
# at the largest N.
# Usage: bench/scaling_triaxial.sh BIN_DIR [--quick]
#   GRANULAR_TRIAXIAL_N (comma list, default 100,1000: ~4 CPU-min; --quick: 100 to 1 %, 10 s; the
#   tables of docs/performance.md use 100,1000,10000: about an hour more on one core).
set -euo pipefail
bin=${1:-build/bin}
export GRANULAR_TRIAXIAL_N=${GRANULAR_TRIAXIAL_N:-100,1000}
exec /usr/bin/python3 "$(dirname "$0")/scaling_triaxial.py" --bin "$bin" ${2:+--quick}
