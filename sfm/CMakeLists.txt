add_library(nerf_sfm colmap_model.cc llff_export.cc colmap_runner.cc pose_pipeline.cc)
target_include_directories(nerf_sfm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nerf_sfm PUBLIC nerf_datasets Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)

nerf_add_test(sfm_test SOURCES colmap_model_test.cc LIBS nerf_sfm)
nerf_add_test(sfm_synthetic_test SOURCES pose_pipeline_test.cc LIBS nerf_sfm nlohmann_json::nlohmann_json)
nerf_add_test(sfm_fern_test SOURCES fern_accuracy_test.cc LIBS nerf_sfm LABELS slow)
