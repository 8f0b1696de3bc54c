#pragma once
/// @file
/// Versions of the libraries and the compiler this build was compiled with,
/// from their version headers, for the provenance record of a run
/// (results.json "library_versions").

#include <string>

namespace atc::eval {

struct LibraryVersions {
  std::string eigen;             ///< "3.4.0"
  std::string ceres;             ///< Ceres' version string, e.g. "2.1.0".
  std::string cgal;              ///< e.g. "5.5.1"
  std::string pcl;               ///< e.g. "1.13.0"
  std::string compiler;          ///< e.g. "clang 14.0.6" or "gcc 12.2.0"
  std::string standard_library;  ///< e.g. "libstdc++ 20230315"
};

/// The versions compiled into this build.
LibraryVersions CompiledLibraryVersions();

}  // namespace atc::eval
