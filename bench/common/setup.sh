# Sourced by bench/threads.sh, bench/solvers.sh and bench/moduli.sh: BIN_DIR as $1, the
# results directory $out, a scratch directory $tmp removed on exit, and `jammed N OUT`, a 3D
# packing of N spheres (pack seed 1 at phi 0.30) jammed at P = 4e-5 by compact on one thread.
set -euo pipefail
bin=$1
out=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/results
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
jammed() {
  "$bin/pack" --dim 3 --n "$1" --phi 0.30 --seed 1 --out "$tmp/loose_$1.h5" --log-level warn
  OPENBLAS_NUM_THREADS=1 "$bin/compact" "$tmp/loose_$1.h5" --phi 0.70 --stop-at-jamming --pressure 4e-5 --threads 1 \
    --out "$2" --log-level warn
}
