# CLI tests of `atc mesh check`, `atc plan` and `atc report`: a GoogleTest that
# runs the built atc binary and checks outputs and exit codes (0 ok, 2 bad
# usage, 1 failed work).
find_package(nlohmann_json REQUIRED)
add_executable(app_reports_cli_test cli_test.cc)
target_link_libraries(app_reports_cli_test PRIVATE atc::core atc_reports_test_utils atc_test_utils
                      nlohmann_json::nlohmann_json GTest::gmock GTest::gtest_main)
target_compile_definitions(app_reports_cli_test PRIVATE ATC_BINARY="$<TARGET_FILE:atc>")
add_dependencies(app_reports_cli_test atc)
atc_target_warnings(app_reports_cli_test)
atc_optimize_test(app_reports_cli_test LIGHT)
gtest_discover_tests(app_reports_cli_test
  TEST_PREFIX "app_reports/cli_test."
  DISCOVERY_MODE PRE_TEST
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
