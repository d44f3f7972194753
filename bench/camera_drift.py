#!/usr/bin/env python3
"""Where refined cameras of a Blender scene moved, averaged by elevation.

  python3 bench/camera_drift.py ../shared/data/lego/transforms_train.json OUT/cameras/transforms.json

For each training camera: its rotation correction (refined rotation times the input's inverse) and its
centre's shift, both in the input camera's own axes (x right, y up, z back; OpenGL), then the means
over bands of the camera's elevation above the scene's xy plane. On exact poses a pattern that keeps
its sign from band to band, run after run, is the data pulling the cameras one way, not noise
(docs/EVIDENCE.md, camera refinement). Standard library only.
"""
import json
import math
import statistics
import sys


def load(path, split_dir=None):
    frames = json.load(open(path))["frames"]
    out = {}
    for f in frames:
        if split_dir and f"/{split_dir}/" not in f["file_path"]:
            continue
        name = f["file_path"].split("/")[-1]
        out[name[:-4] if name.endswith(".png") else name] = f["transform_matrix"]
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    inputs, refined = load(sys.argv[1]), load(sys.argv[2], "train")
    bands = [(0, 15), (15, 25), (25, 40), (40, 60), (60, 90)]
    rows = []
    for name, a in inputs.items():
        if name not in refined:
            sys.exit(f"{sys.argv[2]}: no training frame {name}")
        b = refined[name]
        ra = [row[:3] for row in a[:3]]
        rb = [row[:3] for row in b[:3]]
        # correction = rb ra^T; its small-angle vector in world axes, then in the camera's axes.
        r = [[sum(rb[i][k] * ra[j][k] for k in range(3)) for j in range(3)] for i in range(3)]
        w = [(r[2][1] - r[1][2]) / 2, (r[0][2] - r[2][0]) / 2, (r[1][0] - r[0][1]) / 2]
        shift = [b[i][3] - a[i][3] for i in range(3)]
        w_cam = [sum(ra[i][j] * w[i] for i in range(3)) for j in range(3)]
        shift_cam = [sum(ra[i][j] * shift[i] for i in range(3)) for j in range(3)]
        c = [a[i][3] for i in range(3)]
        elevation = math.degrees(math.atan2(c[2], math.hypot(c[0], c[1])))
        rows.append((elevation, [math.degrees(x) * 1e3 for x in w_cam], [x * 1e3 for x in shift_cam]))
    print("elevation  cameras  rotation about x, y, z (mdeg)   centre shift along x, y, z (1e-3 units)")
    for lo, hi in bands:
        band = [row for row in rows if lo <= row[0] < hi]
        if not band:
            continue
        rot = [statistics.mean(row[1][k] for row in band) for k in range(3)]
        sh = [statistics.mean(row[2][k] for row in band) for k in range(3)]
        print(f"{lo:3d}-{hi:2d} deg  {len(band):7d}  {rot[0]:8.1f} {rot[1]:8.1f} {rot[2]:8.1f}"
              f"      {sh[0]:8.2f} {sh[1]:8.2f} {sh[2]:8.2f}")


if __name__ == "__main__":
    main()
