#!/usr/bin/env bash
# deform's accuracy presets on the speed/accuracy front: bench/results/deform_presets.{csv,png}.
# Usage: bench/deform_presets.sh BIN_DIR [--quick] [more deform_presets.py options, e.g. --sizes 48]
set -euo pipefail
bin=${1:-build/bin}
shift || true
exec /usr/bin/python3 "$(dirname "$0")/deform_presets.py" --bin "$bin" "$@"
