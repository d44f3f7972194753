#!/usr/bin/env bash
# Camera refinement on exact poses: full-size lego (../shared/data/lego), 10 minutes per run, with
# --refine-cameras off and on for each seed in SEEDS (default "0"; each seed ~25 min), each scored
# by `nerf eval` with the stored test poses and with --refine-test-poses. The question is whether
# refinement costs PSNR where the poses need none. Run by hand from the repository root after
# building; writes bench/results/camera_lego/ (or $OUT). RUNS picks "off on" (default) or one of
# them; SET="KEY=VALUE ..." adds options to every run (nerf train --set).
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/score_checkpoint.sh
data=${DATA:-../shared/data}
out=${OUT:-bench/results/camera_lego}
minutes=${MINUTES:-10}
mkdir -p "$out"
settings=()
for setting in ${SET:-}; do settings+=(--set "$setting"); done

for seed in ${SEEDS:-0}; do
  for refine in ${RUNS:-off on}; do
    name=lego_seed${seed}_$refine
    build/nerf train --data "$data/lego" -o "$out/$name" --minutes "$minutes" --refine-cameras "$refine" \
      --seed "$seed" ${settings[@]+"${settings[@]}"} 2>&1 | tee "$out/$name.train.log" | grep -vE '^\[train\]'
    score_checkpoint "$name" "$out"
  done
done
