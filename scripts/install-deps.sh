#!/usr/bin/env bash
# Install the Debian packages this project needs, only those missing.
# Fast when everything is present: one dpkg-query, no apt-get call.
# Usage: scripts/install-deps.sh [core|test|figures|viz|lint|bench|all]   (default: core)
set -euo pipefail

core=(cmake g++ make pkg-config libeigen3-dev libhdf5-dev hdf5-tools libcli11-dev
      libgtest-dev libgmock-dev libsuitesparse-dev nlohmann-json3-dev
      libblas3 liblapack3)  # the reference BLAS the tests load first (Makefile TEST_ENV)
python=(python3-numpy python3-h5py python3-xarray python3-netcdf4 python3-matplotlib
        python3-scipy python3-pytest python3-yaml python3-jsonschema snakemake)
test_extra=(python3-mdanalysis python3-pil)
# ParaView (legacy XDMF reader, pvpython) and a virtual X server for the headless render tests.
viz=(paraview python3-paraview xvfb xauth)
bench_extra=(libbenchmark-dev linux-perf time valgrind yade)
lint_extra=(clang-format clang-tidy)  # make lint: the style and the static checks  # yade: bench/yade_compare.sh

want=("${core[@]}")
case "${1:-core}" in
  core) ;;
  figures) want+=("${python[@]}" "${test_extra[@]}") ;;
  test) want+=("${python[@]}" "${test_extra[@]}" "${viz[@]}") ;;
  viz) want+=("${python[@]}" "${test_extra[@]}" "${viz[@]}") ;;
  lint) want+=("${lint_extra[@]}") ;;
  bench|all) want+=("${python[@]}" "${test_extra[@]}" "${viz[@]}" "${bench_extra[@]}" "${lint_extra[@]}") ;;
  *) echo "install-deps: unknown set '$1' (core|test|figures|viz|lint|bench|all)" >&2; exit 2 ;;
esac

# One dpkg-query for all packages; anything not reported as installed is missing.
# (dpkg-query exits 1 for a package this machine has never heard of: that is "missing", not an error.)
installed=$( (dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${want[@]}" 2>/dev/null || true) | awk '$2 == "installed" {print $1}')
missing=()
for p in "${want[@]}"; do
  grep -qx "$p" <<<"$installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
if ! $SUDO apt-get install -y --no-install-recommends "${missing[@]}"; then
  $SUDO apt-get update
  $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
