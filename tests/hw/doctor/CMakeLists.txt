# `atc doctor` end to end (no hardware needed). Each test runs the binary and
# checks its exit code and output through run_expect.cmake.
if(NOT TARGET atc)
  return()
endif()
function(atc_doctor_test name rc regex)
  set(_args ${ARGN})
  string(REPLACE ";" " " _args "${_args}")
  add_test(NAME hw/doctor/${name}
           COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:atc> doctor ${_args}"
                   "-DEXPECT_RC=${rc}" "-DEXPECT_OUTPUT=${regex}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_expect.cmake)
endfunction()
set(_data ${CMAKE_CURRENT_SOURCE_DIR}/data)
atc_doctor_test(default_budget 0 "cycle: 7 frames, 625\\.\\.755 bits.*cycle 62\\.5\\.\\.75\\.5 %.*budget: OK.*CAN probe: not requested")
atc_doctor_test(slow_sync_config 0 "nodes 4,5,6 .*cycle 15\\.6\\.\\.18\\.9 %.*budget: OK" --stage ${_data}/sync_4ms.json)
atc_doctor_test(refuses_overload 1 "budget: REFUSED: bus load 153\\.[0-9] %.*exceeds the limit of 80\\.0 %" --stage ${_data}/sync_500us.json)
atc_doctor_test(names_unknown_key 1 "bad_key\\.json: unknown field 'axes\\[1\\]\\.pitch'" --stage ${_data}/bad_key.json)
# What the stage-config fuzzer found: nlohmann's out_of_range escaped, and
# dump() of a deeply nested value in the error overflowed the stack.
atc_doctor_test(names_number_overflow 1 "number_overflow\\.json: not valid JSON: .*1e400" --stage ${_data}/number_overflow.json)
atc_doctor_test(refuses_deep_nesting 1 "deep_nesting\\.json: not valid JSON: nesting deeper than 256 levels" --stage ${_data}/deep_nesting.json)
atc_doctor_test(probe_reports_outcome "0|1" "CAN probe vcan0:" --can vcan0 --listen-ms 50)
