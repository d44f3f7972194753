add_library(nerf_core checkpoint.cc step_stats.cc rendered_image.cc)
target_include_directories(nerf_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nerf_core PUBLIC nerf_datasets nerf_util Ceres::ceres Eigen3::Eigen OpenMP::OpenMP_CXX)

nerf_add_test(nerf_core_test SOURCES kernels_test.cc batch_kernels_test.cc checkpoint_test.cc step_stats_test.cc LIBS nerf_core)
