#!/usr/bin/env bash
# Camera refinement across perturbations (run by hand from the repository root after building;
# MINUTES per run, default 15). For each seed of SEEDS (default "2 3 4 5 6"; the bench's own
# perturbation, camera_goals.sh, is seed 1): fern's reference poses with every training view turned
# by 1 degree about a random axis and moved by 1 % of the camera spread (build/bench/camera_poses
# perturb), `nerf train` with refinement on, `nerf eval` with the stored and with fitted test poses,
# and the refined cameras against the reference in figures no choice of frame changes (pairwise
# relative rotation, centres after a similarity alignment), and the part of the rotation error that
# is the rig's toe-in (build/bench/camera_poses compare: a near-gauge of forward-facing captures).
# Writes $OUT (default bench/results/camera_seeds); prints one line per seed, then the worst of
# each figure.
# SET="KEY=VALUE ..." adds options to every run (nerf train --set).
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/score_checkpoint.sh
data=${DATA:-../shared/data}
out=${OUT:-bench/results/camera_seeds}
minutes=${MINUTES:-15}
mkdir -p "$out"
settings=()
for setting in ${SET:-}; do settings+=(--set "$setting"); done

for seed in ${SEEDS:-2 3 4 5 6}; do
  scene="$out/fern_seed$seed"
  build/bench/camera_poses perturb "$data/fern" "$scene" 1 0.01 "$seed" > /dev/null
  name="seed$seed"
  build/nerf train --data "$scene" -o "$out/$name" --minutes "$minutes" --refine-cameras on \
    ${settings[@]+"${settings[@]}"} > "$out/$name.train.log" 2>&1
  score_checkpoint "$name" "$out" > "$out/$name.score.txt"
  build/bench/camera_poses compare "$scene/poses_bounds.npy" "$data/fern/poses_bounds.npy" > "$out/$name.before.json"
  build/bench/camera_poses compare "$out/$name/cameras/poses_bounds.npy" "$data/fern/poses_bounds.npy" \
    > "$out/$name.after.json"
  echo "seed $seed: $(cat "$out/$name.score.txt")"
done

python3 - "$out" ${SEEDS:-2 3 4 5 6} <<'PY'
import json, re, sys
out, seeds = sys.argv[1], sys.argv[2:]
def load(name):
    return json.load(open(f"{out}/{name}"))
rows = []
for s in seeds:
    restart = re.findall(r"field started over at step \d+", open(f"{out}/seed{s}.train.log").read())
    rows.append({"seed": s, "before": load(f"seed{s}.before.json"), "after": load(f"seed{s}.after.json"),
                 "stored": load(f"seed{s}.eval.json")["psnr"], "fitted": load(f"seed{s}.eval_fitted.json")["psnr"],
                 "restart": restart[-1] if restart else ""})
print("seed | pairwise rotation before -> after (deg; max) | centres before -> after (% of spread; max) | "
      "rotation rms after, without the toe-in (deg) | toe-in pan, tilt slopes before -> after (deg per spread) | "
      "held-out PSNR stored / fitted | restart")
for r in rows:
    b, a = r["before"], r["after"]
    print(f"{r['seed']} | {b['mean_pairwise_rotation_deg']:.3f} -> {a['mean_pairwise_rotation_deg']:.4f} "
          f"({a['max_pairwise_rotation_deg']:.4f}) | {100 * b['mean_centre_offset_of_spread']:.3f} -> "
          f"{100 * a['mean_centre_offset_of_spread']:.3f} ({100 * a['max_centre_offset_of_spread']:.3f}) | "
          f"{a['rotation_rms_deg']:.3f}, {a['rotation_rms_without_toe_in_deg']:.3f} | "
          f"{b['toe_in_pan_per_right_deg']:+.2f}, {b['toe_in_tilt_per_up_deg']:+.2f} -> "
          f"{a['toe_in_pan_per_right_deg']:+.2f}, {a['toe_in_tilt_per_up_deg']:+.2f} | "
          f"{r['stored']:.2f} / {r['fitted']:.2f} | {r['restart'] or 'none'}")
worst = lambda key: max(r["after"][key] for r in rows)
print(f"worst: pairwise rotation {worst('mean_pairwise_rotation_deg'):.4f} deg, centres "
      f"{100 * worst('mean_centre_offset_of_spread'):.3f} % of the spread, fitted PSNR "
      f"{min(r['fitted'] for r in rows):.2f} dB")
PY
