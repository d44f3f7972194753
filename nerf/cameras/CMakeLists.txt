add_library(nerf_cameras rays.cc scene_setup.cc ray_batch.cc error_map.cc camera_path.cc path_choice.cc camera_refinement.cc)
target_link_libraries(nerf_cameras PUBLIC nerf_optim nerf_encodings)

nerf_add_test(nerf_cameras_test
              SOURCES rays_test.cc ray_batch_test.cc error_map_test.cc camera_path_test.cc camera_refinement_test.cc
              LIBS nerf_cameras)
