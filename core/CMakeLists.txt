# atc_core: geometry, behaviour control, kinematics, calibration and the ATC
# pipeline. Depends on Eigen, CGAL and nlohmann-json (the one JSON library of
# every module) only; never on hw, eval or reports (docs/architecture.md).
find_package(nlohmann_json REQUIRED)
# The source revision, taken at configure time (reconfigure to refresh it):
# "unknown" outside a git checkout or without git.
set(ATC_GIT_DESCRIBE "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --tags
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE _atc_git_describe OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _atc_git_result ERROR_QUIET)
  if(_atc_git_result EQUAL 0 AND NOT _atc_git_describe STREQUAL "")
    set(ATC_GIT_DESCRIBE "${_atc_git_describe}")
  endif()
endif()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/atc/common/version.h @ONLY)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version_git.cc.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/version_git.cc @ONLY)
atc_add_library(core DEPS Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE_DEPS CGAL::CGAL)
target_sources(atc_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/version_git.cc)
target_include_directories(atc_core PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
find_package(Threads REQUIRED)
target_link_libraries(atc_core PUBLIC Threads::Threads)
# The per-iteration geometry takes square roots in its inner loops and never
# reads errno: without this GCC guards every std::sqrt with a branch to the
# libm call that would set it.
target_compile_options(atc_core PRIVATE -fno-math-errno)
