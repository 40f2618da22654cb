#!/usr/bin/env bash
# The standard preset at 10^4 spheres: a triaxial test to 20 % on two threads (wall time), its curves
# against the scatter between 4 packings and against the reference's path on packing 1:
# bench/results/large_triaxial.csv and large_triaxial.png (~1 h on 2 cores; --quick: 1000 spheres).
# Usage: bench/large_triaxial.sh BIN_DIR [--quick]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-build/bin}
shift || true
exec /usr/bin/python3 "$root/bench/large_triaxial.py" --bin "$bin" "$@"
