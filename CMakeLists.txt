cmake_minimum_required(VERSION 3.18)
project(nerf_cpu LANGUAGES CXX)

# Layered libraries, each folder one target, dependencies pointing down only:
#   util <- datasets <- {nerf, sfm} <- pipeline (the `nerf` executable)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(NERF_NATIVE "Optimise Release builds for the building machine (-march=native)" ON)
if(NERF_NATIVE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-march=native)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# Sanitizer build of the whole project, for running the default suite under them (README, "Tests,
# sanitizers and fuzzing"):
#   cmake -S . -B build-asan -DNERF_SANITIZE=address,undefined && cmake --build build-asan -j2
# Every undefined-behaviour report is fatal, so a test that triggers one fails. AddressSanitizer's
# use-after-scope check is left out: it poisons and unpoisons the stack around every one of Eigen's
# small temporaries and multiplies the cost of its products seven times (docs/EVIDENCE.md), which
# would put the suite's training tests at hours. Heap, stack-buffer and global overflows are still caught.
set(NERF_SANITIZE "" CACHE STRING "Build with these sanitizers (-fsanitize=...), e.g. address,undefined")
if(NERF_SANITIZE)
  add_compile_options(-fsanitize=${NERF_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer -g1)
  if(NERF_SANITIZE MATCHES "address")
    add_compile_options(-fno-sanitize-address-use-after-scope)
  endif()
  add_link_options(-fsanitize=${NERF_SANITIZE})
  # Leaks inside Debian's libraries are suppressed by name (cmake/lsan_suppressions.txt); their
  # frames are found only by the slow unwinder (the libraries have no frame pointers).
  set(NERF_SANITIZER_ENVIRONMENT
      "LSAN_OPTIONS=fast_unwind_on_malloc=0:print_suppressions=0:suppressions=${CMAKE_CURRENT_SOURCE_DIR}/cmake/lsan_suppressions.txt")
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Our symbols stay inside our executables. Otherwise an executable exports its instances of Eigen's
# templates, compiled for this CPU (AVX-512: fixed-size matrices aligned to 64 bytes), to the shared
# libraries that use the same templates (Open3D, built for any x86-64: 16 bytes), and they run ours
# on their data: UndefinedBehaviorSanitizer caught Open3D's PointCloud::CreateFromDepthImage (in
# ScalableTSDFVolume::Integrate) calling our 4x4 inverse on its matrix, 32 bytes aligned.
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

# Fuzzing build (fuzz/README.md): clang's libFuzzer, with every library instrumented for coverage
# and checked by AddressSanitizer and UndefinedBehaviorSanitizer:
#   CXX=clang++ cmake -S . -B build-fuzz -DNERF_FUZZ=ON && cmake --build build-fuzz --target fuzz_targets
option(NERF_FUZZ "Link the fuzz targets with libFuzzer (clang only)" OFF)
if(NERF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NERF_FUZZ needs clang (CXX=clang++; Debian: apt-get install clang libclang-rt-14-dev)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/RequirePackage.cmake)
nerf_require_package(Eigen3 libeigen3-dev CONFIG)
nerf_require_package(Ceres libceres-dev)
nerf_require_package(OpenImageIO libopenimageio-dev CONFIG)
nerf_require_package(OpenCV libopencv-dev COMPONENTS core imgproc imgcodecs videoio)
nerf_require_package(nlohmann_json nlohmann-json3-dev CONFIG)
nerf_require_package(CLI11 libcli11-dev CONFIG)
nerf_require_package(OpenMP "libgomp1 (part of build-essential)")
nerf_require_package(Threads "libc6-dev (part of build-essential)")
nerf_require_package(GTest libgtest-dev)
nerf_require_package(Open3D libopen3d-dev CONFIG)
nerf_require_package(JPEG libjpeg-dev)  # tests only: writing CMYK JPEGs
nerf_require_program(COLMAP_EXECUTABLE colmap colmap)
nerf_require_program(FFMPEG_EXECUTABLE ffmpeg ffmpeg)

enable_testing()
include(GoogleTest)

# Where tests find data: the embedded scenes and the shared real scenes.
set(NERF_DATASETS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/datasets")
get_filename_component(NERF_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" ABSOLUTE)

# nerf_add_test(NAME SOURCES... LIBS ... [LABELS ...]): one GoogleTest binary registered with ctest.
function(nerf_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    NERF_DATASETS_DIR="${NERF_DATASETS_DIR}" NERF_SHARED_DATA_DIR="${NERF_SHARED_DATA_DIR}"
    NERF_BINARY_DIR="${CMAKE_BINARY_DIR}" NERF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set(labels unit)
  if(ARG_LABELS)
    set(labels ${ARG_LABELS})
  endif()
  if(NERF_SANITIZE)
    gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" ENVIRONMENT "${NERF_SANITIZER_ENVIRONMENT}"
                         DISCOVERY_TIMEOUT 120)
  else()
    gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

add_subdirectory(util)
add_subdirectory(datasets)
# The library folder nerf/ builds in build/nerf_libs so that build/nerf is the executable.
add_subdirectory(nerf nerf_libs)
add_subdirectory(sfm)
add_subdirectory(pipeline)
add_subdirectory(tests)
add_subdirectory(bench)
add_subdirectory(fuzz)
