// OUT/viewer/index.html: the exported mesh and point cloud with the training cameras as frusta, in a
// page that opens from file:// with no network. three.js (Debian's libjs-three: three.min.js,
// OrbitControls, PLYLoader) is copied beside it; the PLY files are embedded as base64 in
// viewer/data_*.js, since browsers do not let a file:// page read other files. Mouse: orbit (left),
// zoom (wheel), pan (right); checkboxes toggle mesh, points and cameras. It starts at the first
// training camera. URL hash #silhouette shows the mesh alone on a key colour (0xff00ff), with no
// panel, for the browser test's silhouette. A line at the top says what loaded, or the error.
#ifndef PIPELINE_VIEWER_PAGE_H_
#define PIPELINE_VIEWER_PAGE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "datasets/scene.h"

namespace nerf {

struct ViewerCamera {
  Eigen::Matrix4d camera_to_world;  // input world frame, OpenGL axes (as three.js's cameras)
  PinholeCamera intrinsics;
};

struct ViewerContent {
  std::string mesh_ply, points_ply;   // files to show (either may be empty)
  std::vector<ViewerCamera> cameras;  // the training cameras; the first is where the view starts
  double frustum_depth = 0.1;         // frusta drawn this deep, in world units
};

// Writes `dir`/index.html, `dir`/lib/*.js and `dir`/data_*.js (each atomically). Throws InputError
// when three.js is not installed (naming the Debian package).
void WriteViewerPage(const std::string& dir, const ViewerContent& content);

// Where Debian's libjs-three puts three.js.
std::string ThreeJsDir();

}  // namespace nerf

#endif  // PIPELINE_VIEWER_PAGE_H_
