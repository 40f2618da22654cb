#!/usr/bin/env bash
# Adaptive increments against fixed ones and YADE, and the local error study behind their estimate:
# bench/results/adaptive_increments{,_local}.csv and adaptive_increments.png.
# Usage: bench/adaptive_increments.sh BIN_DIR [--quick]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-build/bin}
shift || true
if [ "${1:-}" = "--quick" ]; then
  exec /usr/bin/python3 "$root/bench/adaptive_increments.py" --bin "$bin" --quick --local
fi
command -v yade >/dev/null || "$root/scripts/install-deps.sh" bench
exec /usr/bin/python3 "$root/bench/adaptive_increments.py" --bin "$bin" --yade --local "$@"
