add_library(nerf_sfm colmap_model.cc llff_export.cc colmap_runner.cc lens_distortion.cc undistortion.cc
                     isolated_cameras.cc matcher_choice.cc video_frames.cc scene_images.cc pose_pipeline.cc)
target_include_directories(nerf_sfm PUBLIC ${PROJECT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nerf_sfm PUBLIC nerf_datasets Eigen3::Eigen opencv_core
                      PRIVATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX opencv_imgproc opencv_imgcodecs
                              opencv_videoio OpenImageIO::OpenImageIO)

nerf_add_test(sfm_test SOURCES colmap_model_test.cc undistortion_test.cc isolated_cameras_test.cc
              LIBS nerf_sfm opencv_imgproc)
nerf_add_test(sfm_synthetic_test SOURCES pose_pipeline_test.cc video_and_matcher_test.cc
              LIBS nerf_sfm nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs OpenImageIO::OpenImageIO
                   JPEG::JPEG)
nerf_add_test(sfm_fern_test SOURCES fern_accuracy_test.cc LIBS nerf_sfm LABELS slow)
