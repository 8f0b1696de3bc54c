# The layering rule of docs/architecture.md, checked on the source tree.
atc_add_tests_in_dir(LIGHT)
target_compile_definitions(architecture_layering_test PRIVATE ATC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
