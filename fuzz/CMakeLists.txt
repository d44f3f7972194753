# Fuzz targets, one per parser of the files users hand us (fuzz/README.md says how to run them).
#
# With NERF_FUZZ=ON (clang) each links libFuzzer; otherwise standalone_fuzz_driver.cc stands in.
# Either way ctest runs, from the same command line:
#   fuzz_NAME       (label unit): the corpus, regression inputs included, and 5 s of mutations;
#   fuzz_NAME_long  (labels fuzz_long, slow): 10 minutes.
# libFuzzer adds what it finds to the first folder given, the build's, never to the sources.
set(NERF_FUZZ_TARGETS npy poses_bounds transforms_json config_json checkpoint colmap_model)
set(nerf_fuzz_libs_npy nerf_datasets)
set(nerf_fuzz_libs_poses_bounds nerf_datasets)
set(nerf_fuzz_libs_transforms_json nerf_datasets)
set(nerf_fuzz_libs_config_json nerf_pipeline)
set(nerf_fuzz_libs_checkpoint nerf_pipeline)
set(nerf_fuzz_libs_colmap_model nerf_sfm)

add_custom_target(fuzz_targets)
foreach(name ${NERF_FUZZ_TARGETS})
  add_executable(${name}_fuzzer ${name}_fuzzer.cc)
  target_link_libraries(${name}_fuzzer PRIVATE ${nerf_fuzz_libs_${name}})
  target_include_directories(${name}_fuzzer PRIVATE ${PROJECT_SOURCE_DIR})
  if(NERF_FUZZ)
    target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(${name}_fuzzer PRIVATE standalone_fuzz_driver.cc)
  endif()
  add_dependencies(fuzz_targets ${name}_fuzzer)
  set(found ${CMAKE_CURRENT_BINARY_DIR}/found/${name})
  file(MAKE_DIRECTORY ${found})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  add_test(NAME fuzz_${name} COMMAND ${name}_fuzzer -max_total_time=5 -seed=1 -rss_limit_mb=4096 ${found} ${corpus}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS unit TIMEOUT 300 ENVIRONMENT "${NERF_SANITIZER_ENVIRONMENT}")
  add_test(NAME fuzz_${name}_long
           COMMAND ${name}_fuzzer -max_total_time=600 -rss_limit_mb=4096 -print_final_stats=1 ${found} ${corpus}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${name}_long PROPERTIES LABELS "fuzz_long;slow" TIMEOUT 900
                       ENVIRONMENT "${NERF_SANITIZER_ENVIRONMENT}")
endforeach()

add_executable(make_seed_corpus make_seed_corpus.cc)
target_link_libraries(make_seed_corpus PRIVATE nerf_pipeline)
