add_library(nerf_seed trainer.cc seed_model.cc render_image.cc)
target_link_libraries(nerf_seed PUBLIC nerf_model nerf_rendering nerf_networks)

nerf_add_test(nerf_seed_test SOURCES nerf_renderer_test.cc training_test.cc LIBS nerf_seed)
