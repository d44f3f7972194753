// Camera paths for novel-view videos, in the normalised frame of a PreparedScene.
//
// Spiral (forward-facing; LLFF's render_path_spiral as nerf-pytorch uses it): around the average
// pose, radii = 90th percentile of |camera centre| per axis, looking at the focus depth
// 1 / (0.25 / (0.9 min_bound) + 0.75 / (5 max_bound)), `rotations` turns with z moving at zrate.
// Circle (synthetic scenes, whose cameras sit on a sphere): at the cameras' mean distance and
// height around the point nearest to all optical axes, looking at it, up = the cameras' mean up.
// Orbit (360 captures): around the same point on the ellipse fitted (least squares, centred on
// it) to the camera centres seen from above, at their mean height, looking at it, upright for the
// up direction of CameraUpDirection, in the direction the cameras went round; a circle of their
// mean horizontal distance where no ellipse fits.
// Capture (any capture in order): along the training cameras in the scene's view order (capture
// order: file names sorted, or video frames), see CapturePath.
#ifndef NERF_CAMERAS_CAMERA_PATH_H_
#define NERF_CAMERAS_CAMERA_PATH_H_

#include <Eigen/Core>
#include <vector>

#include "nerf/cameras/scene_setup.h"

namespace nerf {

std::vector<Eigen::Matrix4d> SpiralPath(const PreparedScene& scene, int n_frames = 120,
                                        double rotations = 2, double zrate = 0.5);
std::vector<Eigen::Matrix4d> CirclePath(const PreparedScene& scene, int n_frames = 120);
std::vector<Eigen::Matrix4d> OrbitPath(const PreparedScene& scene, int n_frames = 120);

// A smooth path along the training cameras in capture order, looking where they looked (roll
// included). Their centres and rotations are first smoothed along the sequence (a Gaussian of one
// camera, or of the cameras per frame where there are more cameras than frames) so hand-held jitter
// does not shake the video, then joined by a Catmull-Rom spline (positions, and sign-aligned
// quaternions renormalised). Each step between two cameras takes a time proportional to the square
// root of its length (translation plus rotation, the rotation weighed so that a median turn counts as
// much as a median step): the path slows where the cameras bunch, without stalling where a video held
// still. Frames are spaced evenly in that time, from the first camera to the last.
std::vector<Eigen::Matrix4d> CapturePath(const PreparedScene& scene, int n_frames = 120);

// The training cameras' poses in the scene's view order.
std::vector<Eigen::Matrix4d> TrainingCameraPoses(const PreparedScene& scene);

}  // namespace nerf

#endif  // NERF_CAMERAS_CAMERA_PATH_H_
