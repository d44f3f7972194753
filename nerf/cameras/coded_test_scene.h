// Test scenes whose every pixel's colour names its view and position (r = view, g = x, b = y), and
// whose view v's camera sits at x = v, so a drawn ray's target and origin say where it came from.
#ifndef NERF_CAMERAS_CODED_TEST_SCENE_H_
#define NERF_CAMERAS_CODED_TEST_SCENE_H_

#include <vector>

#include "nerf/cameras/scene_setup.h"

namespace nerf {

// One view per (width, height); the view at index held_out is a test view, the others train.
inline PreparedScene CodedTestScene(const std::vector<int>& widths, const std::vector<int>& heights, int held_out) {
  PreparedScene scene;
  for (size_t v = 0; v < widths.size(); ++v) {
    PreparedView view;
    view.split = static_cast<int>(v) == held_out ? Split::kTest : Split::kTrain;
    view.camera = {widths[v], heights[v], 10.0, 10.0, widths[v] / 2.0, heights[v] / 2.0};
    view.world_from_cam = Eigen::Matrix4d::Identity();
    view.world_from_cam(0, 3) = static_cast<double>(v);
    view.rgb = Image(widths[v], heights[v], 3);
    for (int y = 0; y < heights[v]; ++y) {
      for (int x = 0; x < widths[v]; ++x) {
        view.rgb.at(x, y, 0) = static_cast<float>(v);
        view.rgb.at(x, y, 1) = static_cast<float>(x);
        view.rgb.at(x, y, 2) = static_cast<float>(y);
      }
    }
    scene.views.push_back(std::move(view));
  }
  return scene;
}

}  // namespace nerf

#endif  // NERF_CAMERAS_CODED_TEST_SCENE_H_
