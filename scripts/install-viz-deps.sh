#!/usr/bin/env bash
# Install what the visualisation tests and the ParaView render need, only what is missing:
# Debian 12's paraview 5.11 (legacy XDMF reader), its Python modules (pvpython), xvfb (xvfb-run for
# headless rendering), Pillow (GIF writer), ffmpeg only with --mp4.
# Fast when everything is present: one dpkg-query per package, no apt-get call.
# Usage: scripts/install-viz-deps.sh [--mp4]
set -euo pipefail

want=(paraview python3-paraview xvfb xauth python3-pil python3-matplotlib python3-h5py python3-mdanalysis hdf5-tools)
[ "${1:-}" = "--mp4" ] && want+=(ffmpeg)

missing=()
for p in "${want[@]}"; do
  status=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)
  [ "$status" = "installed" ] || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-viz-deps: installing ${missing[*]}" >&2
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
if ! $SUDO apt-get install -y --no-install-recommends "${missing[@]}"; then
  $SUDO apt-get update
  $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
