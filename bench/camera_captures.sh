#!/usr/bin/env bash
# Camera refinement on the pipeline's own COLMAP poses (15 minutes per training run): for each scene
# in SCENES (default: bonsai; fern also works, from its 4032x3024 photos, ~8 min more for COLMAP),
# `nerf poses` on ../shared/data/SCENE/images, then `nerf train` with --refine-cameras off and on,
# each scored by `nerf eval` with the stored test poses and with --refine-test-poses.
# Run by hand from the repository root after building; writes bench/results/camera_captures/ (or
# $OUT). Takes ~40 min per scene.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${DATA:-../shared/data}
out=${OUT:-bench/results/camera_captures}
minutes=${MINUTES:-15}
mkdir -p "$out"

for scene in ${SCENES:-bonsai}; do
  if [ ! -f "$out/$scene/poses_bounds.npy" ]; then
    build/nerf poses "$data/$scene/images" -o "$out/$scene" 2>&1 | tee "$out/$scene.poses.log" | grep -vE '^\[colmap' || true
  fi
  for refine in off on; do
    name=${scene}_$refine
    build/nerf train --data "$out/$scene" -o "$out/$name" --minutes "$minutes" --refine-cameras "$refine" 2>&1 |
      tee "$out/$name.train.log" | grep -vE '^\[train\]'
    build/nerf eval --checkpoint "$out/$name/final.ckpt" --json > "$out/$name.eval.json"
    build/nerf eval --checkpoint "$out/$name/final.ckpt" --json --refine-test-poses 2>/dev/null > "$out/$name.eval_fitted.json"
    python3 - "$out/$name.eval.json" "$out/$name.eval_fitted.json" <<'PY'
import json, sys
stored, fitted = (json.load(open(p)) for p in sys.argv[1:3])
print(f"{sys.argv[1]}: step {stored['step']}, PSNR {stored['psnr']:.2f} dB (SSIM {stored['ssim']:.4f}) with stored "
      f"test poses, {fitted['psnr']:.2f} dB (SSIM {fitted['ssim']:.4f}) with fitted test poses "
      f"({fitted['pose_fit_seconds']:.0f} s)")
PY
  done
done
