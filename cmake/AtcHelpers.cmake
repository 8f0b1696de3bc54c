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

# atc_add_tests_in_dir(DEPS <targets...> [LABELS <labels...>])
# One GoogleTest executable per *_test.cc file of the current directory; each
# TEST becomes its own CTest test (discovered when ctest runs).
function(atc_add_tests_in_dir)
  cmake_parse_arguments(ARG "" "" "DEPS;LABELS" ${ARGN})
  file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR}/tests ${CMAKE_CURRENT_SOURCE_DIR})
  string(REPLACE "/" "_" _prefix "${_rel}")
  foreach(_file ${_tests})
    get_filename_component(_name ${_file} NAME_WE)
    set(_exe ${_prefix}_${_name})
    add_executable(${_exe} ${_file})
    target_link_libraries(${_exe} PRIVATE ${ARG_DEPS} atc_test_utils GTest::gmock GTest::gtest_main)
    atc_target_warnings(${_exe})
    # The test's own code (assertions, fixtures) needs no -O3 to check -O3 libraries: the
    # release preset compiles it at -O1, about a quarter less compile time. The libraries and
    # the shared oracles of tests/utils keep the build type's flags. The last -O flag wins.
    if(ATC_TEST_OPTIMIZE)
      target_compile_options(${_exe} PRIVATE ${ATC_TEST_OPTIMIZE})
    endif()
    gtest_discover_tests(${_exe}
      TEST_PREFIX "${_rel}/${_name}."
      DISCOVERY_MODE PRE_TEST
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES LABELS "${ARG_LABELS}")
  endforeach()
endfunction()
