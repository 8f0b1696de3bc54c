atc_add_tests_in_dir(DEPS atc::experiment)
# The device choice is internal to the experiment (experiment/src/trial_device.h).
target_include_directories(experiment_trial_device_test PRIVATE ${PROJECT_SOURCE_DIR}/experiment/src)
