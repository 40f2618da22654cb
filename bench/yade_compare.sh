#!/usr/bin/env bash
# Compaction against YADE: bench/results/yade_compaction.csv and a table with the speed ratio.
# Usage: bench/yade_compare.sh BIN_DIR [--quick]
#   GRANULAR_YADE_N (default 200; --quick: 100; docs/performance.md's table is GRANULAR_YADE_N=1000, which takes
#   ~20-30 min here: our compaction ~15 CPU min, YADE a few), GRANULAR_YADE_SEEDS (default 1),
#   GRANULAR_YADE_THREADS (YADE's OpenMP threads, comma list, default 1: ours runs single-threaded,
#   --threads 1 with OPENBLAS_NUM_THREADS=1).
set -euo pipefail
bin=${1:-build/bin}
root=$(cd "$(dirname "$0")/.." && pwd)
command -v yade >/dev/null || "$root/scripts/install-deps.sh" bench
exec /usr/bin/python3 "$root/bench/yade_compare.py" --bin "$bin" --seeds "${GRANULAR_YADE_SEEDS:-1}" \
  --yade-threads "${GRANULAR_YADE_THREADS:-1}" ${2:+--quick}
