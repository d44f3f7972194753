#!/usr/bin/env bash
# The seed NeRF (paper network, 64 + 128 samples) for 20 minutes on lego at 100x100 (the embedded
# lego_small): PSNR against wall-clock in bench/results/nerf_lego100/report/metrics.csv and .png.
set -euo pipefail
cd "$(dirname "$0")/.."
build/nerf train --data datasets/lego_small --model nerf --minutes "${MINUTES:-20}" -o bench/results/nerf_lego100 \
  2>&1 | grep -vE '^\[train\]'
build/nerf eval --checkpoint bench/results/nerf_lego100/final.ckpt --json > bench/results/nerf_lego100.eval.json
cat bench/results/nerf_lego100.eval.json | head -c 300; echo
