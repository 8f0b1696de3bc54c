#include "synthetic_results.h"

#include <cmath>
#include <random>

#include <nlohmann/json.hpp>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"

#include <stdlib.h>

namespace atc::testing {

std::filesystem::path MakeTempDir(const std::string& prefix) {
  std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
  ATC_THROW_UNLESS(::mkdtemp(pattern.data()) != nullptr, "mkdtemp failed");
  return pattern;
}

std::vector<SyntheticTrial> WriteSyntheticRun(const std::filesystem::path& dir,
                                              const SyntheticRunOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::vector<SyntheticTrial> out;
  nlohmann::json trials = nlohmann::json::array();
  const std::pair<const char*, double> modes[] = {{"PCM", 0.45}, {"EM", 0.36}, {"SM", 0.18}};
  for (const auto& g : options.geometries) {
    const bool sphere = g == "half_sphere";
    for (int t = 1; t <= options.trials; ++t) {
      for (const auto& [mode, sigma] : modes) {
        std::uniform_int_distribution<int> count(options.min_points, options.max_points);
        std::normal_distribution<double> noise(0.0, sigma);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        const int n = count(rng);
        // The milled surface's deviation pattern: the map samples it, the
        // points carry it plus pointer noise (0.15 mm) and rare outliers, so
        // the map agrees with its points as a run's does (rms about sigma).
        const double phase = 2 * M_PI * unit(rng);
        // A copy: clang 14 cannot capture a structured binding.
        const double amplitude = 2 * sigma;
        auto surface = [&](double x, double y) {
          return amplitude * std::sin(x / 3 + phase) * std::cos(y / 4);
        };
        std::normal_distribution<double> pointer(0.0, 0.15);
        std::string csv = "x_mm,y_mm,z_mm,d_mm\n";
        std::vector<double> d(n);
        for (int i = 0; i < n; ++i) {
          double x, y, z;
          if (sphere) {
            const double r = 15.0 * std::sqrt(unit(rng)), a = 2 * M_PI * unit(rng);
            x = r * std::cos(a);
            y = r * std::sin(a);
            z = -std::sqrt(std::max(0.0, 225.0 - r * r));
          } else {
            x = -13 + 26 * unit(rng);
            y = -13 + 26 * unit(rng);
            z = -15;
          }
          const double pointer_error = pointer(rng);
          const double outlier = unit(rng) < 0.005 ? 4 * sigma * (unit(rng) < 0.5 ? -1 : 1) : 0.0;
          d[i] = surface(x, y) + pointer_error + outlier;
          csv += FormatDouble(x) + "," + FormatDouble(y) + "," + FormatDouble(z) + "," +
                 FormatDouble(d[i]) + "\n";
        }
        double sum = 0, sum_sq = 0, lo = d[0], hi = d[0];
        for (double v : d) {
          sum += v;
          sum_sq += v * v;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        const double mean = sum / n;
        double ss = 0;
        for (double v : d) ss += (v - mean) * (v - mean);
        SyntheticTrial st{
            g,    t,  mode, static_cast<std::size_t>(n), std::sqrt(sum_sq / n), ss / n, lo, hi,
            mean, "", ""};
        nlohmann::json files = nlohmann::json::object();
        if (options.write_files) {
          const std::string stem = "trials/" + g + "_t" + std::to_string(t) + "_" + mode;
          st.deviations_csv = stem + "_deviations.csv";
          st.deviation_map_csv = stem + "_map.csv";
          WriteFileAtomically(dir / st.deviations_csv, csv);
          std::string map = "x_mm,y_mm,d_mm\n";
          for (int j = 0; j <= 60; ++j) {
            for (int i = 0; i <= 60; ++i) {
              const double x = -15 + 0.5 * i, y = -15 + 0.5 * j;
              const bool outside = sphere && x * x + y * y > 225;
              const double v = surface(x, y) + 0.1 * noise(rng);
              map += FormatDouble(x) + "," + FormatDouble(y) + "," +
                     (outside ? std::string("nan") : FormatDouble(v)) + "\n";
            }
          }
          WriteFileAtomically(dir / st.deviation_map_csv, map);
          files["deviations_csv"] = st.deviations_csv;
          files["deviation_map_csv"] = st.deviation_map_csv;
        }
        if (options.declare_missing_files) {
          files["mesh_ply"] = "trials/absent_mesh.ply";
          files["cloud_pcd"] = "trials/absent_cloud.pcd";
        } else {
          files["mesh_ply"] = nullptr;
          files["cloud_pcd"] = nullptr;
        }
        nlohmann::json model =
            sphere ? nlohmann::json{{"centre_mm", {0.01, -0.02, 0.003}}, {"radius_mm", 15.0}}
                   : nlohmann::json{{"normal", {0.0, 0.0, 1.0}}, {"offset_mm", -15.0}};
        trials.push_back({{"geometry", g},
                          {"trial", t},
                          {"mode", mode},
                          {"operator", t == 1 ? "experienced" : "novice " + std::to_string(t)},
                          {"seed", options.seed * 1000 + out.size()},
                          {"n", n},
                          {"rms_mm", st.rms_mm},
                          {"var_mm2", st.var_mm2},
                          {"min_mm", st.min_mm},
                          {"max_mm", st.max_mm},
                          {"mean_mm", st.mean_mm},
                          {"pv_minzone_mm", (hi - lo) * 0.97},
                          {"model", model},
                          {"milling_time_s", 100.0 + 60.0 * unit(rng)},
                          {"files", files}});
        out.push_back(st);
      }
    }
  }
  const nlohmann::json doc = {
      {"toolkit_version", kVersion},
      {"config",
       {{"seed", options.seed}, {"burr_radius_mm", 2.5}, {"note", "synthetic <run> & co"}}},
      {"trials", trials}};
  WriteFileAtomically(dir / "results.json", doc.dump(2));
  return out;
}

}  // namespace atc::testing
