#!/usr/bin/env bash
# Scaling of the frictionless compaction: bench/results/scaling_compact.{csv,png}.
# Usage: bench/scaling_compact.sh BIN_DIR [--quick]
#   GRANULAR_SCALING_N (comma list, default 100,1000,10000, the Newton approach up to 1000; --quick: 100),
#   GRANULAR_SCALING_TIMEOUT (seconds per run, default 1500: a run past it is recorded as "timeout").
set -euo pipefail
bin=${1:-build/bin}
exec /usr/bin/python3 "$(dirname "$0")/scaling_compact.py" --bin "$bin" ${2:+--quick}
