// Cameras that COLMAP registered far from every other camera of the capture.
//
// A capture is a walk around (or in front of) the subject: every photo has neighbours a step or
// two away. Now and then COLMAP registers a photo it matched poorly at a place the photographer
// never stood (bonsai: one photo of 252, 8x the typical spacing from its nearest neighbour, the next
// most isolated 1.6x). Such a photo's pose is wrong, so it costs the field if it trains on it and
// scores a render of the wrong viewpoint if it is held out. The test: a camera whose nearest other
// camera is more than `max_isolation` times the median nearest-neighbour distance.
#ifndef SFM_ISOLATED_CAMERAS_H_
#define SFM_ISOLATED_CAMERAS_H_

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "sfm/colmap_model.h"

namespace nerf {

struct IsolatedCamera {
  size_t index = 0;      // into the centres given
  double isolation = 0;  // its nearest-neighbour distance over the median one
};

// The isolated cameras among camera centres (world frame), most isolated first. None with fewer than
// kMinCamerasForIsolation cameras (the median spacing means little) or when max_isolation is 0.
constexpr size_t kMinCamerasForIsolation = 8;
std::vector<IsolatedCamera> FindIsolatedCameras(const std::vector<Eigen::Vector3d>& centres, double max_isolation);

// Cameras that jump away from both their neighbours in capture order: the steps to the previous and
// to the next camera are both more than max_jump times the median step between consecutive cameras
// (`isolation`: the smaller step over that median), and the previous and next cameras are less than
// half the shorter step apart (the walk resumes where it left off). A walk or a video moves a step per photo, so such
// a spike is a misregistration even where it lands near other cameras of the walk (bonsai, COLMAP's
// run of 2026-12-23: DSCF5845 15.6x both its steps, the next largest 1.5x, but only 1.9x the
// nearest-neighbour spacing). A single jump (a second sweep begun elsewhere) is not a spike. The first
// and last cameras, with one neighbour each, are not tested. None under kMinCamerasForIsolation
// cameras or when max_jump is 0.
std::vector<IsolatedCamera> FindCaptureOrderJumps(const std::vector<Eigen::Vector3d>& centres_in_order,
                                                  double max_jump);

struct RemovedImage {
  std::string name;
  double isolation = 0;
  bool capture_order_jump = false;  // isolation is FindCaptureOrderJumps' (else FindIsolatedCameras')
};
// Removes the images whose camera centres (world_from_cam's, from COLMAP's cam_from_world) are
// isolated from `model`, and where the photos are in capture order (their names sort in it) those
// that jump away from both neighbours (FindCaptureOrderJumps, at the same max_isolation); returns
// them, most isolated first. Their 3D points stay.
std::vector<RemovedImage> RemoveIsolatedImages(double max_isolation, bool in_capture_order, ColmapModel* model);

}  // namespace nerf

#endif  // SFM_ISOLATED_CAMERAS_H_
