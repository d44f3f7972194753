add_library(nerf_util atomic_file.cc child_process.cc folder_lock.cc stop_request.cc)
target_include_directories(nerf_util PUBLIC ${PROJECT_SOURCE_DIR})

nerf_add_test(util_test SOURCES atomic_file_test.cc child_process_test.cc folder_lock_test.cc LIBS nerf_util)
