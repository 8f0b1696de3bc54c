atc_add_tests_in_dir(DEPS atc::experiment LIGHT)

# scripts/ablation_table.py and scripts/permutation_test.py (standard-library
# Python) against hand-computed intervals and permutation counts.
find_program(ATC_PYTHON3 python3)
if(ATC_PYTHON3)
  foreach(script ablation_table permutation_test)
    add_test(NAME experiment/${script}_test
             COMMAND ${ATC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/${script}_test.py
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  endforeach()
endif()
# The device choice is internal to the experiment (experiment/src/trial_device.h).
target_include_directories(experiment_trial_device_test PRIVATE ${PROJECT_SOURCE_DIR}/experiment/src)
# The SAM user's stations and repositioning are internal too (experiment/src/sam_operator.h).
target_include_directories(experiment_sam_trial_test PRIVATE ${PROJECT_SOURCE_DIR}/experiment/src)
# The trial seeds a resume keeps are internal too (experiment/src/trial_geometry.h).
target_include_directories(experiment_results_file_round_trip_test
                           PRIVATE ${PROJECT_SOURCE_DIR}/experiment/src)
