atc_add_tests_in_dir(DEPS atc::experiment)

# scripts/ablation_table.py (standard-library Python) against hand-computed intervals.
find_program(ATC_PYTHON3 python3)
if(ATC_PYTHON3)
  add_test(NAME experiment/ablation_table_test
           COMMAND ${ATC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/ablation_table_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
# The device choice is internal to the experiment (experiment/src/trial_device.h).
target_include_directories(experiment_trial_device_test PRIVATE ${PROJECT_SOURCE_DIR}/experiment/src)
