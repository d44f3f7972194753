# Benchmarks: run by hand (see README "Benchmarks"), never by ctest.
add_executable(fast_profile fast_profile.cc)
target_link_libraries(fast_profile PRIVATE nerf_core)
add_executable(nerf_mlp_bench nerf_mlp_bench.cc)
target_link_libraries(nerf_mlp_bench PRIVATE nerf_core)
add_executable(render_profile render_profile.cc)
target_link_libraries(render_profile PRIVATE nerf_pipeline)
add_executable(dense_kernels_bench dense_kernels_bench.cc)
target_link_libraries(dense_kernels_bench PRIVATE nerf_core)
