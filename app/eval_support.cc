#include "eval_support.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "atc/common/error.h"

namespace atc::app {
namespace {

namespace fs = std::filesystem;

std::string Format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

// Absolute, normalised path for comparing inputs.
fs::path Normalised(const std::string& file) {
  return fs::absolute(fs::path(file)).lexically_normal();
}

// Deepest folder holding all of `paths`.
fs::path CommonFolder(const std::vector<fs::path>& paths) {
  fs::path common = paths.front().parent_path();
  for (const fs::path& p : paths) {
    const fs::path parent = p.parent_path();
    fs::path next;
    auto a = common.begin();
    auto b = parent.begin();
    for (; a != common.end() && b != parent.end() && *a == *b; ++a, ++b) next /= *a;
    common = next;
  }
  return common;
}

double Median(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}

}  // namespace

std::vector<std::string> ResidualNames(const std::vector<std::string>& clouds) {
  std::map<std::string, std::vector<std::size_t>> by_stem;
  std::map<fs::path, std::string> seen;
  for (std::size_t i = 0; i < clouds.size(); ++i) {
    const fs::path p = Normalised(clouds[i]);
    const auto [it, fresh] = seen.emplace(p, clouds[i]);
    ATC_THROW_UNLESS(fresh, clouds[i] << ": given twice (as '" << it->second << "' too)");
    by_stem[fs::path(clouds[i]).stem().string()].push_back(i);
  }
  std::vector<std::string> names(clouds.size());
  for (const auto& [stem, members] : by_stem) {
    if (members.size() == 1) {
      names[members.front()] = stem + "_residuals.csv";
      continue;
    }
    std::vector<fs::path> paths;
    for (std::size_t i : members) paths.push_back(Normalised(clouds[i]));
    const fs::path common = CommonFolder(paths);
    for (std::size_t k = 0; k < members.size(); ++k) {
      std::string rel = paths[k].lexically_relative(common).generic_string();
      std::replace(rel.begin(), rel.end(), '/', '_');
      std::replace(rel.begin(), rel.end(), '.', '_');
      names[members[k]] = rel + "_residuals.csv";
    }
  }
  std::set<std::string> unique;
  for (std::size_t i = 0; i < names.size(); ++i) {
    ATC_THROW_UNLESS(unique.insert(names[i]).second,
                     clouds[i] << ": its residual file name '" << names[i]
                               << "' is taken by another input; rename one of them");
  }
  return names;
}

Eigen::Matrix3Xd CropToBox(const Eigen::Matrix3Xd& points_mm, std::span<const double> box) {
  ATC_THROW_UNLESS(box.size() == 6,
                   "--box needs 6 numbers xmin,ymin,zmin,xmax,ymax,zmax, got " << box.size());
  for (int a = 0; a < 3; ++a) {
    ATC_THROW_UNLESS(box[a] <= box[a + 3],
                     "--box: " << static_cast<char>('x' + a) << "min " << box[a] << " exceeds "
                               << static_cast<char>('x' + a) << "max " << box[a + 3]);
  }
  const Eigen::Vector3d lo(box[0], box[1], box[2]), hi(box[3], box[4], box[5]);
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < points_mm.cols(); ++i) {
    const Eigen::Vector3d p = points_mm.col(i);
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) keep.push_back(i);
  }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k) {
    out.col(static_cast<Eigen::Index>(k)) = points_mm.col(keep[k]);
  }
  return out;
}

std::vector<std::string> ScaleWarnings(const Eigen::Matrix3Xd& points_mm, bool read_as_metres,
                                       const std::string& unit_source,
                                       std::optional<double> sphere_radius_mm) {
  std::vector<std::string> out;
  if (points_mm.cols() < 2) return out;
  const double extent =
      (points_mm.rowwise().maxCoeff() - points_mm.rowwise().minCoeff()).maxCoeff();
  // A digitised surgical feature spans millimetres to decimetres: below 1 mm
  // as millimetres it is almost surely metres (1000x), above 10 m as metres
  // almost surely millimetres.
  if (!read_as_metres && extent < 1.0) {
    out.push_back("the cloud spans only " + Format("%.3g", extent) +
                  " mm, read as millimetres (unit: " + unit_source +
                  "); if the file is in metres, pass --unit m or name the columns x_m, y_m, z_m");
  }
  if (read_as_metres && extent > 1e4) {
    out.push_back("the cloud spans " + Format("%.3g", extent / 1000) +
                  " m, read as metres (unit: " + unit_source +
                  "); if the file is in millimetres, pass --unit mm or name the columns x_mm, "
                  "y_mm, z_mm");
  }
  if (sphere_radius_mm && *sphere_radius_mm > 0) {
    const double ratio = extent / (2 * *sphere_radius_mm);
    if (ratio < 0.01 || ratio > 100) {
      out.push_back("the cloud spans " + Format("%.3g", extent) + " mm but the sphere radius is " +
                    Format("%.6g", *sphere_radius_mm) + " mm (" + Format("%.3g", ratio) +
                    " times its diameter): the cloud and the radius are in different units; "
                    "check --unit and give --radius-mm in millimetres");
    }
  }
  return out;
}

RobustSpread ComputeRobustSpread(std::span<const double> d) {
  RobustSpread s;
  if (d.empty()) return s;
  std::vector<double> v(d.begin(), d.end());
  s.median = Median(v);
  for (double& x : v) x = std::abs(x - s.median);
  s.sigma = 1.4826 * Median(std::move(v));
  return s;
}

std::optional<std::string> SecondSurfaceWarning(std::span<const double> dominant,
                                                std::span<const double> l2) {
  const std::span<const double> d = dominant;
  if (d.size() < 10 || l2.empty()) return std::nullopt;
  const auto [lo, hi] = std::minmax_element(l2.begin(), l2.end());
  // Noise-free data (sub-nanometre residuals) has no second surface.
  if (*hi - *lo < 1e-6) return std::nullopt;
  const RobustSpread s = ComputeRobustSpread(d);
  const double threshold = 5 * s.sigma;
  std::size_t far = 0;
  for (double x : d) far += std::abs(x - s.median) > threshold ? 1 : 0;
  double sum_sq = 0;
  for (double x : l2) sum_sq += x * x;
  const double n = static_cast<double>(d.size());
  if (static_cast<double>(far) < std::max(5.0, 0.01 * n)) return std::nullopt;
  return std::to_string(far) + " of " + std::to_string(d.size()) + " points (" +
         Format("%.1f", 100 * static_cast<double>(far) / n) + " %) lie more than " +
         Format("%.3g", threshold) +
         " mm (5 robust sigmas) from the dominant surface (L2 fit: pv " +
         Format("%.3g", *hi - *lo) + " mm, rms " +
         Format("%.3g", std::sqrt(sum_sq / static_cast<double>(l2.size()))) +
         " mm): the cloud may hold a second surface (a wall, a rim) or chips; crop with --box "
         "or --max-distance, or see --robust";
}

nlohmann::ordered_json InlierReport(std::span<const double> d) {
  const RobustSpread s = ComputeRobustSpread(d);
  // The floor keeps noise-free data (sigma 0) from counting rounding as outliers.
  const double threshold = std::max(3 * s.sigma, 1e-9);
  std::size_t inliers = 0;
  double sum_sq = 0;
  for (double x : d) {
    if (std::abs(x - s.median) <= threshold) {
      ++inliers;
      sum_sq += x * x;
    }
  }
  return {{"inliers", inliers},
          {"outliers", d.size() - inliers},
          {"inlier_threshold_mm", threshold},
          {"inlier_rms_mm", inliers ? std::sqrt(sum_sq / static_cast<double>(inliers)) : 0.0}};
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::pair<std::string, std::string> SplitFiducialPair(const std::string& pair,
                                                      const std::string& cloud_key) {
  std::string word = cloud_key;
  for (char& c : word) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  const auto colon = pair.find(':');
  ATC_THROW_UNLESS(colon != std::string::npos && colon > 0 && colon + 1 < pair.size(),
                   "--fiducials " << pair << ": expected NOMINAL.csv:" << word << ".csv");
  return {pair.substr(0, colon), pair.substr(colon + 1)};
}

FiducialStep RegisterFiducialPair(const std::string& pair, const std::string& cloud_key) {
  const auto [nominal_csv, cloud_csv] = SplitFiducialPair(pair, cloud_key);
  FiducialStep out;
  out.registration = eval::registration::RegisterFiducialFiles(nominal_csv, cloud_csv);
  out.fiducials = nlohmann::ordered_json{{"nominal", nominal_csv},
                                         {cloud_key, cloud_csv},
                                         {"n", out.registration.residuals_mm.size()},
                                         {"max_residual_mm", out.registration.max_residual_mm}};
  return out;
}

}  // namespace atc::app
