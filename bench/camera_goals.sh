#!/usr/bin/env bash
# Camera refinement on fern (15 minutes per run, four runs: ~70 min). Run by hand from the
# repository root after building; writes bench/results/cameras/ (or $OUT). RUNS picks runs (below).
#   perturbed: ../shared/data/fern/poses_bounds.npy with every training view turned by 1 degree
#              about a random axis and moved by 1 % of the camera spread (fixed seed), by
#              build/bench/camera_poses perturb; refinement on, then off.
#   clean:     the reference poses; refinement on, then off.
# Each run: `nerf eval` with the stored poses and with --refine-test-poses, and the refined
# cameras against the reference (build/bench/camera_poses compare, after a similarity alignment).
# SET="KEY=VALUE ..." adds options to every run (nerf train --set), e.g.
# SET="fast.cameras.coarse_to_fine_end=0.3".
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/score_checkpoint.sh
data=${DATA:-../shared/data}
out=${OUT:-bench/results/cameras}
minutes=${MINUTES:-15}
mkdir -p "$out"
build/bench/camera_poses perturb "$data/fern" "$out/fern_perturbed"
echo '{"fast": {"refine_cameras": "off"}}' > "$out/off.json"
echo '{"fast": {"refine_cameras": "on"}}' > "$out/on.json"

settings=()
for setting in ${SET:-}; do settings+=(--set "$setting"); done

run() {  # name, scene dir, on|off
  local name=$1 scene=$2 refine=$3
  build/nerf train --data "$scene" -o "$out/$name" --minutes "$minutes" --config "$out/$refine.json" \
    ${settings[@]+"${settings[@]}"} 2>&1 |
    tee "$out/$name.train.log" | grep -vE '^\[train\]'
  score_checkpoint "$name" "$out"
  if [ -f "$out/$name/cameras/poses_bounds.npy" ]; then
    echo "$name refined cameras against the reference: $(build/bench/camera_poses compare "$out/$name/cameras/poses_bounds.npy" "$data/fern/poses_bounds.npy")"
  fi
}

echo "perturbed poses against the reference: $(build/bench/camera_poses compare "$out/fern_perturbed/poses_bounds.npy" "$data/fern/poses_bounds.npy")"
# RUNS picks some of the four (default: all), e.g. RUNS="perturbed_on clean_on".
for name in ${RUNS:-perturbed_on perturbed_off clean_on clean_off}; do
  case $name in
    perturbed_on) run perturbed_on "$out/fern_perturbed" on ;;
    perturbed_off) run perturbed_off "$out/fern_perturbed" off ;;
    clean_on) run clean_on "$data/fern" on ;;
    clean_off) run clean_off "$data/fern" off ;;
    *) echo "unknown run $name" >&2; exit 1 ;;
  esac
done
