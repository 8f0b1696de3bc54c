atc_add_tests_in_dir(DEPS atc::core LIGHT)
