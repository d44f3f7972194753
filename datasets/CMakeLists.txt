add_library(nerf_datasets
  npy.cc image.cc camera_conventions.cc camera_set_comparison.cc scene.cc llff_loader.cc blender_loader.cc scene_loader.cc)
target_include_directories(nerf_datasets PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nerf_datasets PUBLIC nerf_util Eigen3::Eigen
                      PRIVATE OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json Threads::Threads)

# Builds the small embedded scenes from ../shared/data (run by scripts/make-embedded-data.sh).
add_executable(make_embedded_data tools/make_embedded_data.cc)
target_link_libraries(make_embedded_data PRIVATE nerf_datasets nlohmann_json::nlohmann_json)

nerf_add_test(datasets_test
  SOURCES npy_test.cc camera_conventions_test.cc camera_set_comparison_test.cc llff_loader_test.cc blender_loader_test.cc
          image_test.cc
  LIBS nerf_datasets nlohmann_json::nlohmann_json JPEG::JPEG)
