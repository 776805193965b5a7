cmake_minimum_required(VERSION 3.25)
project(colmap-wtmvs VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(WTMVS_BUILD_TESTS "Build the GoogleTest suite and register it in CTest" ON)
option(WTMVS_BUILD_BENCHMARKS "Build the benchmark programs in tests/bench" ON)
option(WTMVS_BUILD_FUZZERS
       "Build libFuzzer targets (needs clang); otherwise fuzz inputs are replayed by a CTest driver" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(WtmvsMacros)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(glog REQUIRED)

# Every include starts at the repository root: "colmap_bridge/sparse_model.h".
include_directories(${CMAKE_CURRENT_SOURCE_DIR})

if(WTMVS_BUILD_FUZZERS)
  # A separate clang build of the parsers and their libFuzzer targets only.
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WTMVS_BUILD_FUZZERS needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -g)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(colmap_bridge)
  add_subdirectory(model)   # only wtmvs_mvsnet_io
  add_subdirectory(fusion)  # only wtmvs_bounding_box
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(Boost REQUIRED COMPONENTS program_options)
find_package(Threads REQUIRED)
find_package(nanoflann REQUIRED)
include(WtmvsTorch)

add_subdirectory(colmap_bridge)
add_subdirectory(model)
add_subdirectory(fusion)
add_subdirectory(plugin)
if(WTMVS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
