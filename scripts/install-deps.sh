#!/usr/bin/env bash
# Installs, non-interactively and idempotently, every Debian 12 package the project needs.
# Run as root (or with sudo available). Safe to run again: apt-get skips what is installed.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev        # Eigen: dense linear algebra, GEMM for the MLPs
  libceres-dev         # Ceres Solver: ceres::Jet forward-mode autodiff, GradientChecker
  colmap               # structure from motion (the colmap executable)
  libopencv-dev        # image resizing, SSIM, colour maps
  libopenimageio-dev   # image IO: JPEG (EXIF), PNG 8/16-bit, RGBA
  openimageio-tools    # needed by the OpenImageIO CMake config (it checks for iconvert etc.)
  libgtest-dev         # GoogleTest
  nlohmann-json3-dev   # JSON (transforms.json, configs, reports)
  libcli11-dev         # command-line parsing
  ffmpeg               # MP4 (H.264) encoding of rendered frames
  chromium             # headless browser for the report page's test
  libopen3d-dev        # Open3D: TSDF fusion, marching cubes, mesh decimation, PLY/OBJ/GLB, ray casting
  libjs-three          # three.js for the 3D viewer page (copied beside it, no network)
  libjpeg-dev          # tests: CMYK JPEGs, which no command-line tool here writes
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
