#include "atc/eval/fit/library_versions.h"

#include <string>

#include <CGAL/version.h>
#include <Eigen/Core>
#include <ceres/version.h>
#include <pcl/pcl_config.h>

namespace atc::eval {
namespace {

#define ATC_STRINGIFY_HELPER(x) #x
#define ATC_STRINGIFY(x) ATC_STRINGIFY_HELPER(x)

std::string Compiler() {
#if defined(__clang__)
  return "clang " __clang_version__;
#elif defined(__GNUC__)
  return "gcc " __VERSION__;
#else
  return "unknown";
#endif
}

std::string StandardLibrary() {
#if defined(__GLIBCXX__)
  return "libstdc++ " ATC_STRINGIFY(__GLIBCXX__);
#elif defined(_LIBCPP_VERSION)
  return "libc++ " ATC_STRINGIFY(_LIBCPP_VERSION);
#elif defined(_MSVC_STL_VERSION)
  return "msvc-stl " ATC_STRINGIFY(_MSVC_STL_VERSION);
#else
  return "unknown";
#endif
}

}  // namespace

LibraryVersions CompiledLibraryVersions() {
  LibraryVersions v;
  v.eigen = ATC_STRINGIFY(EIGEN_WORLD_VERSION) "." ATC_STRINGIFY(
      EIGEN_MAJOR_VERSION) "." ATC_STRINGIFY(EIGEN_MINOR_VERSION);
  v.ceres = CERES_VERSION_STRING;
  v.cgal = ATC_STRINGIFY(CGAL_VERSION);
  v.pcl = PCL_VERSION_PRETTY;
  v.compiler = Compiler();
  v.standard_library = StandardLibrary();
  return v;
}

}  // namespace atc::eval
