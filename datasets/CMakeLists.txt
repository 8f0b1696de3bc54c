# atc_datasets: the paper's geometries and reference tables, and the OrthoCAD-style
# planner that assembles constraint meshes from a declarative JSON file
# (datasets/README.md). Depends on core; JSON and CGAL only privately.
find_package(nlohmann_json REQUIRED)

# The paper's Tables 1 and 2 are compiled in from datasets/reference/*.csv, so that
# `atc report` works from any directory; the CSV files stay the single source.
set(_atc_ref_dir ${CMAKE_CURRENT_SOURCE_DIR}/reference)
file(READ ${_atc_ref_dir}/table1_cuboid.csv ATC_TABLE1_CSV)
file(READ ${_atc_ref_dir}/table2_half_sphere.csv ATC_TABLE2_CSV)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${_atc_ref_dir}/table1_cuboid.csv ${_atc_ref_dir}/table2_half_sphere.csv)

# The shipped plans (datasets/plans/*.json, not the examples, whose fits read
# CSV files beside them) are compiled in the same way: the experiment and the
# scan study take their surfaces from them (ShippedPlan), so each geometry is
# described once, in its plan file.
file(GLOB _atc_plans CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/plans/*.json)
list(SORT _atc_plans)
set(ATC_SHIPPED_PLANS "")
foreach(_plan IN LISTS _atc_plans)
  get_filename_component(_stem ${_plan} NAME_WE)
  file(READ ${_plan} _text)
  string(FIND "${_text}" ")atc_json\"" _clash)
  if(NOT _clash EQUAL -1)
    message(FATAL_ERROR "${_plan} contains the raw-string delimiter )atc_json\"")
  endif()
  string(APPEND ATC_SHIPPED_PLANS "    {\"${_stem}\", R\"atc_json(${_text})atc_json\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_plan})
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/reference_data.cc.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/reference_data.cc @ONLY)

atc_add_library(datasets DEPS atc::core PRIVATE_DEPS nlohmann_json::nlohmann_json CGAL::CGAL)
target_sources(atc_datasets PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/reference_data.cc)
