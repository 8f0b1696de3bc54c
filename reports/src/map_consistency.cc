#include "atc/reports/map_consistency.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "atc/common/csv.h"
#include "atc/common/error.h"

namespace atc::reports {
namespace {

double Quantile(std::vector<double> v, double q) {
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

MapPointConsistency CheckMapAgainstPoints(const DeviationMap& map, std::span<const double> x,
                                          std::span<const double> y, std::span<const double> d,
                                          double tolerance_mm) {
  ATC_THROW_UNLESS(x.size() == y.size() && y.size() == d.size(),
                   "map consistency: x, y and d differ in length");
  ATC_THROW_UNLESS(std::isfinite(tolerance_mm) && tolerance_mm > 0,
                   "map consistency: tolerance_mm = " << tolerance_mm << ": must be > 0");
  MapPointConsistency c;
  c.points = d.size();
  c.tolerance_mm = tolerance_mm;
  std::vector<double> diff, px, py, pd, md;
  for (std::size_t i = 0; i < d.size(); ++i) {
    // The cell whose centre is nearest, if the point lies within it.
    const double fx = (x[i] - map.x0_mm) / map.dx_mm, fy = (y[i] - map.y0_mm) / map.dy_mm;
    if (!std::isfinite(fx) || !std::isfinite(fy) || !std::isfinite(d[i])) continue;
    const double ix = std::floor(fx + 0.5), iy = std::floor(fy + 0.5);
    if (ix < 0 || iy < 0 || ix >= map.nx || iy >= map.ny) continue;
    const double m = map.at(static_cast<int>(ix), static_cast<int>(iy));
    if (!std::isfinite(m)) continue;
    diff.push_back(d[i] - m);
    px.push_back(x[i]);
    py.push_back(y[i]);
    pd.push_back(d[i]);
    md.push_back(m);
  }
  c.compared = diff.size();
  if (diff.empty()) return c;
  c.offset_mm = Quantile(diff, 0.5);
  std::vector<double> res(diff.size());
  std::size_t worst = 0;
  for (std::size_t k = 0; k < diff.size(); ++k) {
    res[k] = std::abs(diff[k] - c.offset_mm);
    if (res[k] > tolerance_mm) ++c.outliers;
    if (res[k] > res[worst]) worst = k;
  }
  c.p95_abs_mm = Quantile(res, 0.95);
  c.worst_x_mm = px[worst];
  c.worst_y_mm = py[worst];
  c.worst_point_d_mm = pd[worst];
  c.worst_map_d_mm = md[worst];
  return c;
}

std::optional<MapPointConsistency> CheckMapAgainstDeviationsFile(
    const DeviationMap& map, const std::filesystem::path& deviations_csv, double tolerance_mm,
    std::optional<std::array<double, 3>> sphere_centre_mm, double sphere_radius_mm) {
  const NumericTable t = ReadNumericTable(deviations_csv, {.required_columns = {"d_mm"}});
  const auto cx = t.FindColumn("x_mm"), cy = t.FindColumn("y_mm"), cz = t.FindColumn("z_mm"),
             cd = t.FindColumn("d_mm");
  if (!cx || !cy || (sphere_centre_mm && !cz)) return std::nullopt;
  std::vector<double> x(t.rows()), y(t.rows()), d(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    x[i] = t.at(i, *cx);
    y[i] = t.at(i, *cy);
    d[i] = t.at(i, *cd);
    if (sphere_centre_mm) {
      const auto& c = *sphere_centre_mm;
      const double vx = x[i] - c[0], vy = y[i] - c[1], vz = t.at(i, *cz) - c[2];
      const double r = std::sqrt(vx * vx + vy * vy + vz * vz);
      if (r > 0) {
        x[i] = c[0] + sphere_radius_mm * vx / r;
        y[i] = c[1] + sphere_radius_mm * vy / r;
      }
    }
  }
  return CheckMapAgainstPoints(map, x, y, d, tolerance_mm);
}

}  // namespace atc::reports
