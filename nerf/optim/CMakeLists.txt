add_library(nerf_optim adam.cc)
target_link_libraries(nerf_optim PUBLIC nerf_core)

nerf_add_test(nerf_optim_test SOURCES adam_test.cc LIBS nerf_optim)
