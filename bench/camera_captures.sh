#!/usr/bin/env bash
# Camera refinement on the pipeline's own COLMAP poses (15 minutes per training run): for each scene
# in SCENES (default: bonsai; fern also works, from its 4032x3024 photos, ~8 min more for COLMAP),
# `nerf poses` on ../shared/data/SCENE/images, then `nerf train` with --refine-cameras off and on,
# each scored by `nerf eval` with the stored test poses and with --refine-test-poses.
# Run by hand from the repository root after building; writes bench/results/camera_captures/ (or
# $OUT). Takes ~40 min per scene.
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/score_checkpoint.sh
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
    score_checkpoint "$name" "$out"
  done
done
