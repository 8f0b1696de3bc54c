add_library(atc_test_utils STATIC alloc_counter.cc test_meshes.cc brute_force.cc cli_runner.cc
                                    background_process.cc tiny_experiment.cc pipeline_rig.cc)
target_include_directories(atc_test_utils PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(atc_test_utils PUBLIC atc::core GTest::gtest)
atc_target_warnings(atc_test_utils)
# The allocation counter wraps malloc for every test. `--undefined` pulls its
# definitions out of the archive even when the test's own object never calls
# malloc itself (at -O1 under the sanitizers Eigen's allocations stay in the
# libraries, which the linker scans after this archive).
target_link_options(atc_test_utils INTERFACE -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc
                    -Wl,--undefined=__wrap_malloc,--undefined=__wrap_calloc,--undefined=__wrap_realloc)
