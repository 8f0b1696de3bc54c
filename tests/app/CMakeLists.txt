# Command-line tests: each *_test.cc runs the built `atc` binary, whose path
# comes from a compile definition (atc_add_tests_in_dir's DEPS cannot give
# it), and may link the libraries to compare against them. The unit tests of
# the command line's config files (atc_app_config) live here too.
if(NOT TARGET atc)
  return()
endif()
find_package(nlohmann_json REQUIRED)
file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(_file ${_tests})
  get_filename_component(_name ${_file} NAME_WE)
  # The mpirun tests (label mpi) need atc built with MPI.
  set(_props "")
  if(_name MATCHES "_mpi_")
    if(NOT ATC_WITH_MPI)
      continue()
    endif()
    set(_props PROPERTIES LABELS mpi)
  endif()
  set(_exe app_${_name})
  add_executable(${_exe} ${_file})
  target_link_libraries(${_exe} PRIVATE atc_app_config atc_test_utils nlohmann_json::nlohmann_json
                                        GTest::gmock GTest::gtest_main)
  foreach(_m hw eval reports experiment)
    if(TARGET atc_${_m})
      target_link_libraries(${_exe} PRIVATE atc::${_m})
    endif()
  endforeach()
  target_compile_definitions(${_exe} PRIVATE ATC_BINARY="$<TARGET_FILE:atc>")
  add_dependencies(${_exe} atc)
  atc_target_warnings(${_exe})
  atc_optimize_test(${_exe} LIGHT)
  gtest_discover_tests(${_exe}
    TEST_PREFIX "app/${_name}."
    DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    ${_props})
endforeach()
