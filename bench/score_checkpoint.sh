# Sourced by the camera benchmarks: score_checkpoint NAME DIR runs `nerf eval` on DIR/NAME/final.ckpt
# with the stored test poses and with --refine-test-poses, writes DIR/NAME.eval.json and
# DIR/NAME.eval_fitted.json, and prints one line with both.
score_checkpoint() {
  local name=$1 dir=$2
  build/nerf eval --checkpoint "$dir/$name/final.ckpt" --json > "$dir/$name.eval.json"
  build/nerf eval --checkpoint "$dir/$name/final.ckpt" --json --refine-test-poses 2>/dev/null > "$dir/$name.eval_fitted.json"
  python3 - "$dir/$name.eval.json" "$dir/$name.eval_fitted.json" <<'PY'
import json, sys
stored, fitted = (json.load(open(p)) for p in sys.argv[1:3])
print(f"{sys.argv[1]}: step {stored['step']}, PSNR {stored['psnr']:.2f} dB (SSIM {stored['ssim']:.4f}) with stored "
      f"test poses, {fitted['psnr']:.2f} dB (SSIM {fitted['ssim']:.4f}) with fitted test poses "
      f"({fitted['pose_fit_seconds']:.0f} s)")
PY
}
