add_library(nerf_fast fast_field.cc fast_model.cc fast_model_setup.cc fast_model_state.cc fast_model_cameras.cc
                      camera_refiner.cc baked_render_grid.cc fast_sampler.cc fast_ray_source.cc fast_render.cc
                      occluded_samples.cc)
target_link_libraries(nerf_fast PUBLIC nerf_model nerf_rendering nerf_networks)

nerf_add_test(nerf_fast_test
  SOURCES fast_field_test.cc fast_model_test.cc fast_render_test.cc camera_gradient_test.cc fast_training_test.cc
          fast_training_360_test.cc camera_training_test.cc camera_refiner_test.cc baked_render_grid_test.cc
          fast_sampler_test.cc occluded_samples_test.cc
  LIBS nerf_fast)
