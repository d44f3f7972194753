// Which camera path `--path auto` renders, and why.
//
// Forward-facing scenes get LLFF's spiral and synthetic ones the circle: their cameras cover what
// those paths see. A 360 capture keeps the orbit only where every frame of it stays near the
// cameras: within the median spacing between neighbouring training cameras (see
// NeighbourSpacing) of the nearest photo's camera (held-out photos saw their places too). A walk that does not go all
// the way round, or goes round with a gap, fails that test where the orbit crosses what nobody photographed (which the
// field fills with fog or a ghost of the subject), and gets the capture path instead.
#ifndef NERF_CAMERAS_PATH_CHOICE_H_
#define NERF_CAMERAS_PATH_CHOICE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "nerf/cameras/scene_setup.h"

namespace nerf {

struct PathChoice {
  std::string name;    // spiral, circle, orbit or capture
  std::string reason;  // one sentence for the console and the report
};

// For each pose of `path`, the distance from its centre to the nearest centre of `cameras`.
std::vector<double> DistancesToNearestCamera(const std::vector<Eigen::Matrix4d>& path,
                                             const std::vector<Eigen::Matrix4d>& cameras);

// The typical distance between neighbouring cameras: the median, over the cameras, of the distance
// to the nearer of the cameras before and after it in capture order. (A nearest neighbour in space
// would pair the two passes of a walk that goes round twice; the capture order is the walk's own
// step.) 0 for fewer than two cameras.
double NeighbourSpacing(const std::vector<Eigen::Matrix4d>& cameras);

// The widest turn round the subject (the focus point, seen along the cameras' up direction) in
// which no photo's camera stands, in degrees: 360 / N for N cameras evenly round it, 180 for a
// half circle's walk.
double WidestUnphotographedTurn(const PreparedScene& scene);

PathChoice ChooseAutoPath(const PreparedScene& scene, int n_frames);

}  // namespace nerf

#endif  // NERF_CAMERAS_PATH_CHOICE_H_
