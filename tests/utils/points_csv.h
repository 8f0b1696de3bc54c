#pragma once
// The text of a pointer-points CSV (header x_mm,y_mm,z_mm, then one point per
// line, 17 significant digits so that the reader gets the same doubles back):
// the one writer of the tests that feed the plan's fits.

#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace atc::testing {

inline std::string PointsCsv(const std::vector<Eigen::Vector3d>& points) {
  std::string s = "x_mm,y_mm,z_mm\n";
  char buf[128];
  for (const Eigen::Vector3d& p : points) {
    std::snprintf(buf, sizeof(buf), "%.17g,%.17g,%.17g\n", p.x(), p.y(), p.z());
    s += buf;
  }
  return s;
}

}  // namespace atc::testing
