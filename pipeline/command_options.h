// The subcommands' own options, stated once in the registry's form (nerf/core/options.h) beside
// the training options: each key becomes a flag (sift_size -> --sift-size) whose help, range or
// choices and default come from here (pipeline/cli_flags.h), and `nerf options` lists them by
// subcommand. The training options that `nerf train` and `nerf run` take are pipeline/config.h's.
#ifndef PIPELINE_COMMAND_OPTIONS_H_
#define PIPELINE_COMMAND_OPTIONS_H_

#include "pipeline/commands.h"

namespace nerf {

// The pose step's options, which `nerf poses` and `nerf run` share.
template <typename V>
void VisitPoseOptions(V& v, PosesArgs* a) {
  v.Number("sift_size", &a->sift_size, 100, 10000, "longest image side for SIFT");
  v.Number("max_features", &a->max_features, 100, 100000, "SIFT features per image");
  v.Choice("matcher", &a->matcher, {"auto", "exhaustive", "sequential", "vocab_tree"},
           "how photos are paired: auto (exhaustive up to 40 photos, else sequential for photos in capture order and "
           "vocab_tree for others), exhaustive, sequential or vocab_tree");
  v.Number("max_camera_isolation", &a->max_camera_isolation, 0, 1e6,
           "leave out a photo whose camera COLMAP put more than this many times the typical spacing from every "
           "other camera or, for photos in capture order, from both the photos before and after it (a "
           "misregistration); 0 keeps every photo");
}

template <typename V>
void VisitOptions(V& v, PosesArgs* a) {
  v.Text("images", &a->images_dir, "folder of photos, or a video file");
  v.Text("out", &a->scene_dir, "scene folder to write");
  VisitPoseOptions(v, a);
}

template <typename V>
void VisitOptions(V& v, TrainArgs* a) {
  v.Text("data", &a->data_dir, "scene folder (LLFF or Blender)");
  v.Text("out", &a->out_dir, "output folder");
  v.Flag("resume", &a->resume, "continue from OUT/last.ckpt (only --minutes or --steps may change)");
}

template <typename V>
void VisitOptions(V& v, EvalArgs* a) {
  v.Text("checkpoint", &a->checkpoint, "checkpoint file");
  v.Text("data", &a->data_dir, "scene folder (none: the one trained on)");
  v.Choice("split", &a->split, {"test", "train", "val"}, "the views to score");
  v.Flag("json", &a->json, "print one JSON object");
  v.Text("out", &a->out_dir, "also write the rendered views here");
  v.Flag("refine_test_poses", &a->refine_test_poses,
         "fit each held-out camera's pose to its photo (model frozen) before scoring it");
  v.Number("pose_fit_steps", &a->pose_fit_steps, 0, 1e6,
           "steps of --refine-test-poses' fit (0: the checkpoint's fast.pose_fit_steps)");
  v.Flag("allow_other_scene", &a->allow_other_scene,
         "evaluate on a scene of another kind, format or resolution than the one trained on");
}

template <typename V>
void VisitOptions(V& v, RenderArgs* a) {
  v.Text("checkpoint", &a->checkpoint, "checkpoint file (not needed with --assemble)");
  v.Text("path", &a->path,
         "auto (spiral for forward-facing scenes, circle for synthetic ones; for 360 captures the orbit where it "
         "stays near the cameras, else capture), capture (along the training cameras in capture order), spiral, "
         "orbit, circle, test, or a camera_path.json file (nerfstudio's format)");
  v.Text("out", &a->out_dir, "output folder (not needed with --write-path)");
  v.Number("frames", &a->frames, 1, 10000, "frames on a generated path (a path file has its own)");
  v.Number("scale", &a->scale, 0.05, 4, "resolution relative to training, or to a path file's size");
  v.Number("fps", &a->fps, 1, 240, "frames per second of the videos");
  v.Flag("png", &a->png, "also write every frame to OUT/frames/ (rgb_NNNNN.png, disparity_NNNNN.tif)");
  v.Text("write_path", &a->write_path,
         "write the camera path to this camera_path.json (nerfstudio's format) and render nothing");
  v.Text("frames_range", &a->frames_range,
         "A:B: render frames A to B-1 of the path into OUT/frames/ and no video (a shard for a render farm)");
  v.Text("assemble", &a->assemble_dir,
         "encode the frames in this folder (from --frames-range shards or --png) into OUT's videos");
  v.Text("data", &a->data_dir, "scene folder (none: the one trained on)");
  v.Flag("allow_other_scene", &a->allow_other_scene,
         "render with the cameras of a scene other than the one trained on");
}

template <typename V>
void VisitOptions(V& v, GeometryExportOptions* g) {
  v.Number("resolution", &g->resolution, 0, 2048,
           "mesh: voxels across the subject, 32 to 2048 (0: a density surface as fine as --triangles allows, depth "
           "fusion 512)");
  v.Number("triangles", &g->triangles, 1000, 20000000, "mesh: at most this many triangles, decimated");
  v.Number("points", &g->points, 1000, 50000000, "points: at most this many");
  v.Number("view_pixels", &g->max_view_pixels, 1000, 100000000,
           "render the views for the geometry at most this large, downscaled by an integer");
  v.Number("views", &g->max_views, 0, 1000000,
           "at most this many training views, evenly spread, to render for the geometry (0: all)");
  v.Flag("with_background", &g->with_background, "360 captures: keep the background beyond the unit cube");
}

template <typename V>
void VisitOptions(V& v, ExportArgs* a) {
  v.Choice("what", &a->what, {"mesh", "points", "cameras", "viewer", "all"},
           "mesh (.ply, .obj, .glb), points (.ply), cameras (a folder), viewer (a folder: the page showing --mesh "
           "and --points-file), or all (OUT/export/ with the three, and OUT/viewer/)");
  v.Text("checkpoint", &a->checkpoint, "checkpoint file");
  v.Text("out", &a->out, "the file to write (cameras, viewer, all: the folder)");
  v.Text("data", &a->data_dir, "scene folder (none: the one trained on)");
  VisitOptions(v, &a->geometry);
  v.Text("mesh", &a->viewer_mesh, "viewer: the mesh to show (.ply)");
  v.Text("points_file", &a->viewer_points, "viewer: the point cloud to show (.ply)");
}

// `nerf run`'s options but the training ones: its own, then the pose step's.
template <typename V>
void VisitOptions(V& v, RunArgs* a) {
  v.Text("images", &a->images_dir, "folder of photos, or a video file");
  v.Text("out", &a->out_dir, "output folder");
  v.Number("frames", &a->frames, 1, 10000, "video frames");
  v.Number("video_scale", &a->video_scale, 0.05, 4, "video resolution relative to training");
  v.Number("mesh_resolution", &a->geometry.resolution, 0, 2048,
           "3D export: voxels across the subject, 32 to 2048 (0: as fine as the triangle budget allows)");
  v.Number("export_views", &a->geometry.max_views, 0, 1000000,
           "3D export: at most this many training views, evenly spread (0: all)");
  v.Choice("path", &a->video_path, {"auto", "capture", "spiral", "orbit", "circle"},
           "the video's camera path, as nerf render's --path (auto: the choice and its reason are printed and in "
           "the report)");
  VisitPoseOptions(v, &a->poses);
}

template <typename V>
void VisitOptions(V& v, OptionsArgs* a) {
  v.Flag("markdown", &a->markdown, "as docs/OPTIONS.md's generated tables");
}

}  // namespace nerf

#endif  // PIPELINE_COMMAND_OPTIONS_H_
