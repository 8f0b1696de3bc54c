# atc_eval: material removal, simulated operator and digitizer, Ceres fits,
# statistics. Depends on core, Ceres and PCL (never on hw: docs/architecture.md).
find_package(Ceres REQUIRED)
# PCL's VTK export names MPI::MPI_C (Debian 12), so MPI's C component first.
find_package(MPI COMPONENTS C)
find_package(PCL REQUIRED COMPONENTS common io)
find_package(nlohmann_json REQUIRED)
atc_add_library(eval DEPS atc::core Ceres::ceres PRIVATE_DEPS ${PCL_LIBRARIES} nlohmann_json::nlohmann_json)
if(NOT TARGET atc_eval)
  return()
endif()
target_include_directories(atc_eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(atc_eval PRIVATE ${PCL_DEFINITIONS})
# Material removal: the column kernel vectorises only without errno
# and FP-trap semantics; neither changes IEEE results (see dexel_kernel.h).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/milling/dexel_kernel.cc
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
# Height and deviation map images (milling/surface_export).
find_package(PNG REQUIRED)
target_link_libraries(atc_eval PRIVATE PNG::PNG)
# Exact closest points on the nominal mesh (surface_deviation: AABB tree).
target_link_libraries(atc_eval PRIVATE CGAL::CGAL)
