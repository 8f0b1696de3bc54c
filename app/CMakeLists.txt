# The `atc` command line. Each app/cmd_*.cc registers one subcommand at static
# initialisation, so commands are added without editing main.cc.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

# The config files of the command line (no IO beyond reading the file, no
# hardware), in a library of their own so that the unit tests (tests/app) and
# the fuzzers (tests/fuzz) link the same code the command line runs.
set(_app_config_srcs ${CMAKE_CURRENT_SOURCE_DIR}/stage_config.cc
                     ${CMAKE_CURRENT_SOURCE_DIR}/run_config.cc)
add_library(atc_app_config STATIC ${_app_config_srcs})
target_include_directories(atc_app_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(atc_app_config PUBLIC atc::hw PRIVATE nlohmann_json::nlohmann_json)
atc_target_warnings(atc_app_config)

file(GLOB _app_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM _app_srcs ${_app_config_srcs})
add_executable(atc ${_app_srcs})
target_link_libraries(atc PRIVATE atc_app_config atc::core CLI11::CLI11 nlohmann_json::nlohmann_json)
foreach(_m hw eval datasets reports experiment)
  if(TARGET atc_${_m})
    target_link_libraries(atc PRIVATE atc::${_m})
  endif()
endforeach()
atc_target_warnings(atc)
if(TARGET atc_reports)
  target_compile_definitions(atc PRIVATE ATC_HAVE_REPORTS=1)
endif()
# mpirun -n N atc experiment ...: the trials over the ranks (app/mpi_experiment.cc);
# OpenMPI's C API, which PCL's Debian packages already pull in.
option(ATC_WITH_MPI "Distribute atc experiment over MPI ranks" ON)
if(ATC_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
  target_link_libraries(atc PRIVATE MPI::MPI_C)
  target_compile_definitions(atc PRIVATE ATC_HAVE_MPI=1)
endif()
