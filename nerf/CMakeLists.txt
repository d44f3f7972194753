add_library(nerf_core rays.cc sampling.cc adam.cc checkpoint.cc scene_setup.cc trainer.cc
                      render_image.cc ray_batch.cc hash_grid.cc fast_field.cc occupancy_grid.cc
                      fast_model.cc fast_model_state.cc fast_model_cameras.cc camera_refinement.cc fast_render.cc ray_marching.cc seed_model.cc camera_path.cc dense_kernels.cc)
target_include_directories(nerf_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nerf_core PUBLIC nerf_datasets Ceres::ceres Eigen3::Eigen OpenMP::OpenMP_CXX)

nerf_add_test(nerf_core_test
  SOURCES kernels_test.cc positional_encoding_test.cc nerf_mlp_test.cc sampling_test.cc
          volume_rendering_test.cc nerf_renderer_test.cc adam_test.cc checkpoint_test.cc
          rays_test.cc camera_path_test.cc
  LIBS nerf_core)
nerf_add_test(nerf_fast_test
  SOURCES dense_kernels_test.cc hash_grid_test.cc fast_field_test.cc fast_render_test.cc
          occupancy_grid_test.cc distortion_loss_test.cc scene_contraction_test.cc camera_refinement_test.cc
  LIBS nerf_core)
nerf_add_test(nerf_training_test SOURCES training_test.cc fast_training_test.cc fast_training_360_test.cc
                                    step_gradient_test.cc camera_gradient_test.cc camera_training_test.cc LIBS nerf_core)
