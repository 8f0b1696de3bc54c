# Helpers shared by every module: warnings, sanitizers, libraries and tests.
include_guard(GLOBAL)

# Sanitizers apply to every target of the build (libraries and tests alike),
# otherwise ASan reports false positives across container boundaries.
if(ATC_SANITIZE)
  string(REPLACE ";" "," _atc_san "${ATC_SANITIZE}")
  add_compile_options(-fsanitize=${_atc_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_atc_san})
  # libFuzzer's coverage callbacks only where the fuzz targets learn from them
  # (tests/fuzz/coverage_allowlist.txt says why).
  if("fuzzer-no-link" IN_LIST ATC_SANITIZE)
    add_compile_options(
      -fsanitize-coverage-allowlist=${PROJECT_SOURCE_DIR}/tests/fuzz/coverage_allowlist.txt)
  endif()
endif()

# Project warnings, PRIVATE to each target (never global flags).
function(atc_target_warnings target)
  # -Wrestrict is off: GCC 12 at -O3 reports false positives inside
  # std::string concatenation (GCC bug 105329). Clang has no such warning.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror
                                           $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()

# atc_add_library(<module> DEPS <targets...>)
# Builds atc_<module> from <module>/src/**/*.cc with public headers in
# <module>/include, and the alias atc::<module>.
function(atc_add_library module)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
  if(NOT _srcs)
    message(STATUS "atc_${module}: no sources yet, target not created")
    return()
  endif()
  add_library(atc_${module} STATIC ${_srcs})
  add_library(atc::${module} ALIAS atc_${module})
  target_include_directories(atc_${module}
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(atc_${module} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(atc_${module} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  atc_target_warnings(atc_${module})
endfunction()

# atc_optimize_test(<target> [LIGHT])
# The optimization of a test executable's own sources (assertions, fixtures):
# ATC_TEST_OPTIMIZE, or for a LIGHT test ATC_LIGHT_TEST_OPTIMIZE when it is set.
# The libraries and the shared oracles of tests/utils keep the build type's
# flags; the last -O flag wins. The release preset compiles tests at -O1 (about
# a quarter less compile time than -O3, the same checks of -O3 libraries). The
# asan preset compiles LIGHT tests at -O0: clang's optimizer and back end are
# about half of such a file's compile time under the sanitizers, and their code
# only drives the libraries or the command line. The others (oracles and
# property loops in the test's own file, e.g. the controller's property tests)
# run about ten times slower at -O0 and stay at the build type's -O2.
function(atc_optimize_test target)
  cmake_parse_arguments(ARG "LIGHT" "" "" ${ARGN})
  set(_flag "${ATC_TEST_OPTIMIZE}")
  if(ARG_LIGHT AND ATC_LIGHT_TEST_OPTIMIZE)
    set(_flag "${ATC_LIGHT_TEST_OPTIMIZE}")
  endif()
  if(_flag)
    target_compile_options(${target} PRIVATE ${_flag})
  endif()
endfunction()

# atc_test_labels_skipped(<out_var> <labels...>)
# TRUE when one of the labels is in ATC_SKIP_TEST_LABELS: a build whose test
# preset never runs such tests (the asan preset and `chromium|vcan`) does not
# compile them either.
function(atc_test_labels_skipped out_var)
  set(_skip FALSE)
  foreach(_label ${ARGN})
    if(_label IN_LIST ATC_SKIP_TEST_LABELS)
      set(_skip TRUE)
    endif()
  endforeach()
  set(${out_var} ${_skip} PARENT_SCOPE)
endfunction()

# atc_add_tests_in_dir(DEPS <targets...> [LABELS <labels...>] [LIGHT])
# One GoogleTest executable per *_test.cc file of the current directory; each
# TEST becomes its own CTest test (discovered when ctest runs). LIGHT: see
# atc_optimize_test. Nothing when a label is skipped (atc_test_labels_skipped).
function(atc_add_tests_in_dir)
  cmake_parse_arguments(ARG "LIGHT" "" "DEPS;LABELS" ${ARGN})
  atc_test_labels_skipped(_skipped ${ARG_LABELS})
  if(_skipped)
    return()
  endif()
  set(_light "")
  if(ARG_LIGHT)
    set(_light LIGHT)
  endif()
  file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR}/tests ${CMAKE_CURRENT_SOURCE_DIR})
  string(REPLACE "/" "_" _prefix "${_rel}")
  foreach(_file ${_tests})
    get_filename_component(_name ${_file} NAME_WE)
    set(_exe ${_prefix}_${_name})
    add_executable(${_exe} ${_file})
    target_link_libraries(${_exe} PRIVATE ${ARG_DEPS} atc_test_utils GTest::gmock GTest::gtest_main)
    atc_target_warnings(${_exe})
    atc_optimize_test(${_exe} ${_light})
    gtest_discover_tests(${_exe}
      TEST_PREFIX "${_rel}/${_name}."
      DISCOVERY_MODE PRE_TEST
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES LABELS "${ARG_LABELS}")
  endforeach()
endfunction()
