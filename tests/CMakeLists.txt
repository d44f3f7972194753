# End-to-end tests of the `nerf` executable on the embedded scenes.
nerf_add_test(cli_test SOURCES cli_test.cc LIBS nerf_util nlohmann_json::nlohmann_json)
nerf_add_test(cli_run_test SOURCES cli_run_test.cc LIBS nerf_util nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
add_dependencies(cli_test nerf)
add_dependencies(cli_run_test nerf)
target_include_directories(cli_run_test PRIVATE ${OpenCV_INCLUDE_DIRS})
nerf_add_test(cli_reliability_test SOURCES cli_reliability_test.cc
              LIBS nerf_models nerf_datasets nerf_util nlohmann_json::nlohmann_json)
add_dependencies(cli_reliability_test nerf)
nerf_add_test(cli_render_test SOURCES cli_render_test.cc LIBS nerf_util nlohmann_json::nlohmann_json)
add_dependencies(cli_render_test nerf)
nerf_add_test(cli_export_test SOURCES cli_export_test.cc
              LIBS nerf_pipeline nerf_util nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs Open3D::Open3D)
add_dependencies(cli_export_test nerf)
target_include_directories(cli_export_test PRIVATE ${OpenCV_INCLUDE_DIRS})
nerf_add_test(readme_test SOURCES readme_test.cc LIBS nerf_util)
add_dependencies(readme_test nerf)
