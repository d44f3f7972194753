#!/usr/bin/env bash
# The fast model's goals on the full scenes in ../shared/data, through `nerf train` and `nerf eval`.
# Run by hand from the repository root after building; writes bench/results/. Takes ~35 min (MINUTES_30=1: +35;
# BONSAI=1: +21, `nerf poses` on the 252 photos then 15 minutes of training).
set -euo pipefail
cd "$(dirname "$0")/.."
data=${DATA:-../shared/data}
out=bench/results
mkdir -p "$out"

run() {  # name, data dir, minutes, eval split, extra args...
  local name=$1 scene=$2 minutes=$3
  shift 3
  build/nerf train --data "$scene" -o "$out/$name" --minutes "$minutes" "$@" 2>&1 | tee "$out/$name.train.log" | grep -vE '^\[train\]'
  build/nerf eval --checkpoint "$out/$name/final.ckpt" --json > "$out/$name.eval.json"
  python3 - "$out/$name.eval.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"{sys.argv[1]}: PSNR {r['psnr']:.2f} dB, SSIM {r['ssim']:.4f} over {len(r['views'])} views, "
      f"{r['seconds_per_view']:.2f} s per rendered view")
PY
}

run lego_fast_10min "$data/lego" 10
run fern_fast_15min "$data/fern" 15
if [ "${MINUTES_30:-0}" = 1 ]; then run lego_fast_30min "$data/lego" 30; fi
if [ "${BONSAI:-0}" = 1 ]; then
  build/nerf poses "$data/bonsai/images" -o "$out/bonsai_scene" 2>&1 | grep -vE '^\[colmap' | tee "$out/bonsai.poses.log"
  run bonsai_fast_15min "$out/bonsai_scene" 15
fi
