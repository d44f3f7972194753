add_library(nerf_networks dense_kernels.cc dense_kernels_avx512bf16.cc dense_kernels_amx.cc dense_kernels_amx_grad.cc
            dense_kernels_narrow.cc)
target_link_libraries(nerf_networks PUBLIC nerf_core)

nerf_add_test(nerf_networks_test SOURCES dense_kernels_test.cc nerf_mlp_test.cc LIBS nerf_networks)
