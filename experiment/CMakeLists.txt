# atc_experiment: the simulated foam-block experiment: operator -> ATC pipeline
# on the simulated stage and camera -> material removal -> digitizer -> fit ->
# statistics. A module of its own above eval and hw (docs/architecture.md):
# it integrates hw's simulated backends, so that eval stays free of hw.
find_package(nlohmann_json REQUIRED)
atc_add_library(experiment DEPS atc::eval atc::hw atc::datasets atc::core PRIVATE_DEPS nlohmann_json::nlohmann_json)
