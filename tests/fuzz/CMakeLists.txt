# libFuzzer targets for every parser a user feeds, and their replay test.
#
# Each <target>_fuzzer.cc defines LLVMFuzzerTestOneInput. With ATC_BUILD_FUZZERS
# (clang, the `fuzz` preset) each becomes the executable <target>_fuzzer linked
# with -fsanitize=fuzzer; scripts/fuzz.sh runs them on tests/fuzz/corpus/<target>.
# With ATC_BUILD_TESTS (any compiler) all of them are compiled without libFuzzer
# into fuzz_replay_test, which feeds corpus/<target>/ and regressions/<target>/
# through each target (replay_test.cc).
find_package(nlohmann_json REQUIRED)

if(ATC_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ATC_BUILD_FUZZERS needs clang (use the `fuzz` preset)")
endif()

set(_fuzz_names "")
set(_fuzz_deps "")
# atc_add_fuzz_target(<name> <libraries...>)
macro(atc_add_fuzz_target name)
  list(APPEND _fuzz_names ${name})
  list(APPEND _fuzz_deps ${ARGN})
  if(ATC_BUILD_TESTS)
    add_library(atc_fuzz_replay_${name} OBJECT ${name}_fuzzer.cc)
    target_compile_definitions(atc_fuzz_replay_${name}
                               PRIVATE LLVMFuzzerTestOneInput=AtcFuzzOneInput_${name})
    target_link_libraries(atc_fuzz_replay_${name} PRIVATE ${ARGN})
    atc_target_warnings(atc_fuzz_replay_${name})
  endif()
  if(ATC_BUILD_FUZZERS)
    if(ATC_BUILD_TESTS)
      # The asan build holds both: the fuzzer links the replay test's object of
      # the target (compiled once, with the build's coverage hooks) behind
      # fuzz_entry.cc's LLVMFuzzerTestOneInput.
      add_executable(${name}_fuzzer fuzz_entry.cc $<TARGET_OBJECTS:atc_fuzz_replay_${name}>)
      target_compile_definitions(${name}_fuzzer PRIVATE ATC_FUZZ_ENTRY=AtcFuzzOneInput_${name})
    else()
      add_executable(${name}_fuzzer ${name}_fuzzer.cc)
      target_compile_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
    endif()
    target_link_libraries(${name}_fuzzer PRIVATE ${ARGN})
    target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
    atc_target_warnings(${name}_fuzzer)
    add_dependencies(atc_fuzzers ${name}_fuzzer)
  endif()
endmacro()

if(ATC_BUILD_FUZZERS)
  add_custom_target(atc_fuzzers)
endif()

atc_add_fuzz_target(csv atc::core)
atc_add_fuzz_target(home_trajectory atc::core)
atc_add_fuzz_target(calibration atc::core)
atc_add_fuzz_target(burr_radius atc::core)
atc_add_fuzz_target(telemetry atc::core)
atc_add_fuzz_target(mesh_stl atc::core)
atc_add_fuzz_target(mesh_obj atc::core)
atc_add_fuzz_target(mesh_off atc::core)
atc_add_fuzz_target(mesh_ply atc::core)
atc_add_fuzz_target(cloud_ply atc::eval)
atc_add_fuzz_target(cloud_text atc::eval)
atc_add_fuzz_target(cloud_pcd atc::eval)
atc_add_fuzz_target(operator_profile atc::eval)
atc_add_fuzz_target(experiment_config atc::experiment)
atc_add_fuzz_target(plan atc::datasets)
atc_add_fuzz_target(reference_table atc::datasets)
# The config files of the `atc` command line (app/CMakeLists.txt: atc_app_config).
atc_add_fuzz_target(stage_config atc_app_config)
atc_add_fuzz_target(run_config atc_app_config)
atc_add_fuzz_target(run_results atc::eval)
atc_add_fuzz_target(igtl atc::hw)

if(ATC_BUILD_FUZZERS)
  # scripts/fuzz.sh runs exactly these.
  string(REPLACE ";" "\n" _fuzz_list "${_fuzz_names}")
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fuzz_targets.txt CONTENT "${_fuzz_list}\n")
endif()

if(ATC_BUILD_TESTS)
  set(_inc "")
  foreach(_n ${_fuzz_names})
    string(APPEND _inc "ATC_FUZZ_TARGET(${_n})\n")
  endforeach()
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/fuzz_targets.inc CONTENT "${_inc}")
  list(REMOVE_DUPLICATES _fuzz_deps)
  add_executable(fuzz_replay_test replay_test.cc)
  foreach(_n ${_fuzz_names})
    target_link_libraries(fuzz_replay_test PRIVATE atc_fuzz_replay_${_n})
  endforeach()
  target_link_libraries(fuzz_replay_test PRIVATE ${_fuzz_deps} GTest::gtest_main)
  target_include_directories(fuzz_replay_test PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
  target_compile_definitions(fuzz_replay_test PRIVATE ATC_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  atc_target_warnings(fuzz_replay_test)
  gtest_discover_tests(fuzz_replay_test
    TEST_PREFIX "fuzz/replay."
    DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
