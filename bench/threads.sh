#!/usr/bin/env bash
# Thread speed-up of the engine: bench/results/threads.csv. A 1000-sphere packing is
# jammed by `compact` (FIRE approach) and tiled 2^3 and 3^3 (8 000, 27 000 spheres); bench_threads
# times FIRE steps and the assembly of K at 1 and 2 threads. Speed-ups need idle cores: the
# script prints the load average next to the table (docs/performance.md).
# Usage: bench/threads.sh BIN_DIR [--quick]
source "$(dirname "$0")/common/setup.sh"
jammed 1000 "$tmp/j.h5"
tiles="2 3"
[ "${2:-}" = "--quick" ] && tiles="2"
first=1
for m in $tiles; do
  OPENBLAS_NUM_THREADS=1 "$bin/bench_threads" "$tmp/j.h5" --tile "$m" --threads 1,2 --steps 500 |
    if [ $first = 1 ]; then cat; else tail -n +2; fi
  first=0
done | tee "$out/threads.csv"
echo "load average during the run: $(cut -d' ' -f1-3 /proc/loadavg) (2 cores; speed-ups need both idle)"
