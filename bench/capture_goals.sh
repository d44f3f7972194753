#!/usr/bin/env bash
# Real captures end to end on ../shared/data/bonsai (a 360 walk round a subject in a room, 252 photos):
#   1. `nerf run` with its defaults: poses, scene setup, training, orbit video; then `nerf eval` on
#      the held-out photos (every 8th) and the render time of one frame.
#   2. `nerf poses` on a copy whose files are renamed in a random order (hard links, seed 7): the
#      matcher must not depend on the file order.
# Run by hand from the repository root after building; writes bench/results/capture/. Takes ~22 min.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${DATA:-../shared/data}
out=bench/results/capture
rm -rf "$out"
mkdir -p "$out"

/usr/bin/time -v build/nerf run "$data/bonsai/images" -o "$out/bonsai" 2>&1 | tee "$out/bonsai.run.log" |
  grep -vE '^\[(train|render|colmap)' || true
build/nerf eval --checkpoint "$out/bonsai/train/final.ckpt" --json > "$out/bonsai.eval.json"
python3 - "$out/bonsai.eval.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"bonsai held-out: PSNR {r['psnr']:.2f} dB, SSIM {r['ssim']:.4f} over {len(r['views'])} views, "
      f"{r['seconds_per_view']:.2f} s per rendered view")
PY
grep -E "Elapsed|Maximum resident" "$out/bonsai.run.log"

mkdir -p "$out/shuffled_photos"
ls "$data/bonsai/images" | python3 -c "
import os, random, sys
names = sorted(line.strip() for line in sys.stdin)
order = list(range(len(names)))
random.Random(7).shuffle(order)
for name, k in zip(names, order):
    os.link(os.path.join('$data/bonsai/images', name), os.path.join('$out/shuffled_photos', 'photo_%03d.jpg' % k))
"
/usr/bin/time -v build/nerf poses "$out/shuffled_photos" -o "$out/shuffled_scene" 2>&1 | tee "$out/shuffled.poses.log" |
  grep -vE '^\[colmap' || true
