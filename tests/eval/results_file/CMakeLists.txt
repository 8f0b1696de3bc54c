# The reader of results.json against what the built `atc experiment` writes
# (eval may not include experiment: the runner is run as a program).
find_package(nlohmann_json REQUIRED)
atc_add_tests_in_dir(DEPS atc::eval nlohmann_json::nlohmann_json LIGHT)
target_compile_definitions(eval_results_file_results_file_test PRIVATE ATC_BINARY="$<TARGET_FILE:atc>")
add_dependencies(eval_results_file_results_file_test atc)
