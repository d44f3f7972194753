# nerf_model: the interface both models implement (model.h); nerf_models: both models, for the
# command line.
add_library(nerf_model INTERFACE)
target_link_libraries(nerf_model INTERFACE nerf_cameras nerf_core)
add_subdirectory(seed)
add_subdirectory(fast)
add_library(nerf_models INTERFACE)
target_link_libraries(nerf_models INTERFACE nerf_seed nerf_fast)

# Whole-step gradients of both models' objectives.
nerf_add_test(nerf_models_test SOURCES step_gradient_test.cc LIBS nerf_models)
