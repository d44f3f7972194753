add_library(nerf_rendering sampling.cc occupancy_grid.cc ray_marching.cc ray_marching_batch.cc)
target_link_libraries(nerf_rendering PUBLIC nerf_cameras)

nerf_add_test(nerf_rendering_test
  SOURCES scene_contraction_test.cc sampling_test.cc volume_rendering_test.cc distortion_loss_test.cc
          occupancy_grid_test.cc ray_marching_test.cc
  LIBS nerf_rendering)
