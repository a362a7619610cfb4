#!/usr/bin/env bash
# Installs exactly the Debian packages dvio builds, tests and plots with.
# Idempotent: packages already present are skipped, so a second run is a no-op.
# Plot scripts use Debian's /usr/bin/python3 with python3-numpy and python3-matplotlib.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev            # linear algebra (graph/, everything)
  libceres-dev             # Ceres bridge, benchmarks baseline
  libsuitesparse-dev       # CHOLMOD sparse Cholesky
  liburdfdom-dev           # rig extrinsics from URDF
  libtinyxml-dev           # the URDF joint-tree check reads TinyXML directly (dvio.pc requires it)
  libyaml-cpp-dev          # EuRoC sensor.yaml, Kalibr, Options files
  libcli11-dev             # dvio command line
  libgtest-dev libgmock-dev libbenchmark-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  zlib1g-dev               # PNG inflate (io/png_decoder.h; a declared dependency of dvio)
  libdeflate-dev           # optional: faster PNG inflate (io/png_decoder.h); zlib without it
  opencv-doc               # real photographs used as synthetic-scene textures
  python3-numpy python3-matplotlib   # scripts/plot_*.py (run with /usr/bin/python3)
  python3-dev pybind11-dev python3-pybind11   # the Python module (python/)
  python3-pytest                     # its tests (python/tests, run by CTest)
  curl unzip zip           # scripts/download_euroc.sh (zip: its file:// mirror test)
  heaptrack                # scripts/alloc_profile.sh (allocations per frame)
  parallel                 # GNU parallel: dvio bench --emit-jobs sweeps on one machine (and their test)
  librosbag-storage-dev libroslz4-dev   # EuRoC ROS1 .bag files without a ROS install
  libjs-three              # three.js r111 (Debian), inlined into `dvio view` pages
  chromium                 # headless browser for the `dvio view` page test
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "install_deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
