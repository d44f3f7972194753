add_library(nerf_pipeline config.cc session.cc image_metrics.cc heldout_eval.cc report.cc report_page.cc run_summary.cc video.cc progress.cc
                          camera_path_file.cc frame_files.cc scene_geometry.cc density_surface.cc export_command.cc viewer_page.cc mesh_raster.cc
                          camera_export.cc presets.cc flat_curve_rule.cc options_command.cc train_command.cc eval_command.cc render_command.cc poses_command.cc run_command.cc)
target_include_directories(nerf_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nerf_pipeline PUBLIC nerf_models nerf_sfm nlohmann_json::nlohmann_json
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs Open3D::Open3D)
target_include_directories(nerf_pipeline PRIVATE ${OpenCV_INCLUDE_DIRS})

# The executable lands at build/nerf.
add_executable(nerf main.cc)
target_link_libraries(nerf PRIVATE nerf_pipeline CLI11::CLI11)
set_target_properties(nerf PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

nerf_add_test(pipeline_test SOURCES config_test.cc session_test.cc image_metrics_test.cc heldout_eval_test.cc
                                     camera_export_test.cc camera_path_file_test.cc frame_files_test.cc
                                     density_surface_test.cc presets_test.cc cli_flags_test.cc flat_curve_rule_test.cc
              LIBS nerf_pipeline CLI11::CLI11)
