atc_add_tests_in_dir(DEPS atc::eval)
# The kernel test compares the dexel cut's internal row loops (eval/src).
target_include_directories(eval_milling_dexel_kernel_test PRIVATE ${PROJECT_SOURCE_DIR}/eval/src)
