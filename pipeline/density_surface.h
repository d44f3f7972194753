// A bounded subject's surface from the field's volume density (box scenes, and the unit cube around
// a 360 capture's subject), by Open3D's marching cubes.
//
// The surface is a level set of the density: the level whose surface's silhouettes from the
// training views best match the rendered ones (their pixels of opacity >= 0.5; the intersection
// over union, on up to 8 views), among ln 2 / voxel times 2^(k / 2), k = -16 .. 4 (every fourth
// k, then climbing by one from the best). ln 2 / voxel makes a
// ray crossing one voxel lose half of its light, the voxel-sized counterpart of opacity 0.5; a
// well-trained field's surfaces are sharp and every level near it gives nearly the same surface,
// while a young, foggy one needs a lower level for its silhouettes. The log density is
// interpolated along the cubes' edges (the field's density is the exponential of its MLP output,
// so its logarithm is the smooth quantity).
//
// Only where the surface can be is the fine grid evaluated: first every other voxel centre
// (a grid twice as coarse), then every voxel of the blocks (Open3D's volume units) around the
// coarse cells that the level crosses, two voxels of margin each way, so that every crossed cube
// has its eight corners. A structure thinner than two voxels that no coarse point hits is missed.
#ifndef PIPELINE_DENSITY_SURFACE_H_
#define PIPELINE_DENSITY_SURFACE_H_

#include <open3d/geometry/TriangleMesh.h>

#include <memory>
#include <string>
#include <vector>

#include "nerf/models/model.h"
#include "pipeline/scene_geometry.h"

namespace nerf {

struct DensitySurface {
  std::shared_ptr<open3d::geometry::TriangleMesh> mesh;  // the prepared scene's frame, no colours
  double level = 0;                                      // the density of the level set
  size_t evaluated = 0;                                  // points whose density was evaluated
};

struct SurfaceLevelChoice {
  double level = 0;
  double iou = 0;  // the chosen level's mean silhouette IoU
};
// The level (see above), each candidate's surface found with voxels `voxel` apart; false for a
// model that gives no densities.
bool ChooseSurfaceLevel(const TrainableModel& model, const std::vector<LiftedView>& views, const SubjectRegion& subject,
                        double voxel, SurfaceLevelChoice* choice);

// The level set `level` of `subject` (bounded) with voxels `voxel` apart (no triangles where the
// level is crossed nowhere); false (and *surface untouched) for a model that gives no densities.
bool SurfaceFromDensity(const TrainableModel& model, const SubjectRegion& subject, double voxel, double level,
                        DensitySurface* surface);

}  // namespace nerf

#endif  // PIPELINE_DENSITY_SURFACE_H_
