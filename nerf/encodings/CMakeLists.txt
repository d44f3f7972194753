add_library(nerf_encodings hash_grid.cc)
target_link_libraries(nerf_encodings PUBLIC nerf_core)

nerf_add_test(nerf_encodings_test SOURCES positional_encoding_test.cc hash_grid_test.cc LIBS nerf_encodings)
