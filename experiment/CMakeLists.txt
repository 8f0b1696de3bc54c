# atc_experiment: the simulated foam-block experiment: operator -> ATC pipeline
# on the simulated stage and camera -> material removal -> digitizer -> fit ->
# statistics. A module of its own above eval and hw (docs/architecture.md):
# it integrates hw's simulated backends, so that eval stays free of hw.
find_package(nlohmann_json REQUIRED)
atc_add_library(experiment DEPS atc::eval atc::hw atc::datasets atc::core PRIVATE_DEPS nlohmann_json::nlohmann_json)

# The osteotomy geometry (experiment/src/osteotomy.h) is the shipped plan,
# compiled in so that `atc experiment` works from any directory; the plan
# file stays the single source.
set(_atc_osteotomy_plan ${PROJECT_SOURCE_DIR}/datasets/plans/femoral_neck_osteotomy.json)
file(READ ${_atc_osteotomy_plan} ATC_OSTEOTOMY_PLAN_JSON)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_atc_osteotomy_plan})
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/osteotomy_plan.cc.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/osteotomy_plan.cc @ONLY)
target_sources(atc_experiment PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/osteotomy_plan.cc)
