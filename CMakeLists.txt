cmake_minimum_required(VERSION 3.25)
project(facetune VERSION 0.1.0 LANGUAGES CXX)

option(FACETUNE_BUILD_TESTS "Build the GoogleTest suite (ctest)" ON)
option(FACETUNE_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
option(FACETUNE_FUZZ "Build libFuzzer targets (requires clang)" OFF)
set(FACETUNE_SANITIZE "" CACHE STRING
    "Comma-separated sanitizers for every target, e.g. address,undefined")
set(FACETUNE_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data/ict-face" CACHE PATH
    "ICT face data used by tests and benchmarks (env FACETUNE_DATA_DIR overrides)")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

if(FACETUNE_SANITIZE)
  string(REPLACE "," ";" _sanitizers "${FACETUNE_SANITIZE}")
  foreach(_s IN LISTS _sanitizers)
    add_compile_options(-fsanitize=${_s})
    add_link_options(-fsanitize=${_s})
  endforeach()
  add_compile_options(-fno-omit-frame-pointer -fno-sanitize-recover=all)
endif()
if(FACETUNE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FACETUNE_FUZZ needs clang (cmake --preset fuzz)")
  endif()
  # libFuzzer's coverage in every target, so that it sees the libraries a
  # fuzz target calls (server, core), not only the target's own file.
  add_compile_options(-fsanitize=fuzzer-no-link)
  enable_testing()  # the short fuzz runs (tests/fuzz), ctest --preset fuzz
endif()

# Every dependency is a Debian 12 package (scripts/install-deps.sh); nothing is
# downloaded at configure or build time.
find_package(absl CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(OpenMesh CONFIG REQUIRED)
find_package(Eigen3 CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(LibLZMA REQUIRED)  # bundle format 3 (core/util/compression.h)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)  # EXT_meshopt_compression
find_package(glog CONFIG REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(Torch CONFIG REQUIRED)
find_package(Threads REQUIRED)

# Project-wide warnings for our own targets (not for imported ones). Every
# target takes the same flags, libtorch's users too: Debian installs its
# headers under /usr/include, so they are system headers and their warnings
# are not ours.
add_library(facetune_warnings INTERFACE)
target_compile_options(facetune_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wno-unused-parameter)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(client)
add_subdirectory(trainer)
add_subdirectory(server)

# Test-data locator shared by tests and benchmarks (no GoogleTest in it).
add_library(facetune_testing_data tests/testing/test_data.cc)
target_include_directories(facetune_testing_data PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(facetune_testing_data PUBLIC
  FACETUNE_DEFAULT_DATA_DIR="${FACETUNE_DATA_DIR}")
target_link_libraries(facetune_testing_data PUBLIC facetune_mesh)
# Loopback helpers shared by tests and benchmarks (facetune_testing_net).
add_subdirectory(tests/testing)

if(FACETUNE_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  add_subdirectory(tests)
endif()
if(FACETUNE_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
# The fuzz targets (FACETUNE_FUZZ) and the test suite's replay of their
# corpus (FACETUNE_BUILD_TESTS).
if(FACETUNE_FUZZ OR FACETUNE_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()
