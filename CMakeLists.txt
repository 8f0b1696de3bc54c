cmake_minimum_required(VERSION 3.20)
# C is enabled because PCL's VTK export needs MPI::MPI_C (Debian 12).
project(atc VERSION 0.1.0 DESCRIPTION "Active Tool Control for handheld robotic milling" LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ATC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ATC_BUILD_BENCHMARKS "Build atc_bench (Google Benchmark)" ON)
option(ATC_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (needs clang; `fuzz` preset)" OFF)
set(ATC_SANITIZE "" CACHE STRING "Semicolon list of sanitizers, e.g. address;undefined")
set(ATC_TEST_OPTIMIZE "" CACHE STRING
    "Optimization flag for the test executables' own sources (e.g. -O1); empty: the build type's")
set(ATC_LIGHT_TEST_OPTIMIZE "" CACHE STRING
    "Optimization flag for the light test executables (atc_optimize_test LIGHT); empty: ATC_TEST_OPTIMIZE")
set(ATC_SKIP_TEST_LABELS "" CACHE STRING
    "Semicolon list of test labels whose directories are not built (the asan preset: the labels its test preset excludes)")

option(ATC_USE_LLD "Link with lld when the compiler accepts -fuse-ld=lld" ON)
if(ATC_USE_LLD)
  # The suite is some 140 executables: lld links each 3-4x faster than GNU ld.
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=lld ATC_HAVE_LLD)
  if(ATC_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AtcHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)

# Modules, in dependency order. core depends on none of the others.
foreach(module core hw eval datasets experiment reports app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

if(ATC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)  # Includes tests/fuzz (replay test, and the fuzzers if enabled).
elseif(ATC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(ATC_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
