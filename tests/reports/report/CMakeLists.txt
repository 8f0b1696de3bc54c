find_package(nlohmann_json REQUIRED)
atc_add_tests_in_dir(DEPS atc::reports atc_reports_test_utils nlohmann_json::nlohmann_json LIGHT)
