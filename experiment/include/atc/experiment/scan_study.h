#pragma once
/// @file
/// A real experiment's scans evaluated as the simulated experiment evaluates
/// its digitized clouds (`atc eval study`, docs/eval-mesh.md).
///
/// A manifest (CSV, header `user,mode,geometry,trial,cloud,fiducials`) lists
/// one scanned block per row. Each cloud is registered to the plan frame K by
/// its fiducials, the points of the evaluated patch are selected as the
/// simulated digitizer samples it (eval::PocketFloor inside floor_margin_mm of
/// the walls; eval::Hemisphere up to half_sphere_max_polar_deg), and the same
/// EvaluateCloud (trial_evaluation.h) fits the same reference: so delta_rms,
/// delta_min and delta_max of a scan mean exactly what they mean in Tables 1
/// and 2 of the simulated run. The output is a results.json of the
/// reports/README.md contract, so `atc report` draws the tables, boxplots and
/// maps of the real experiment.
///
/// Pairing: results.json keys a trial by (geometry, trial, mode). A study
/// numbers its (user, trial) pairs 1, 2, ... in the manifest's order of first
/// appearance and writes that number as "trial", so the modes of one user's
/// trial share a number and are paired; "user" and "user_trial" keep the
/// manifest's names.
///
/// Volumes: a row may also name a scanned surface mesh of the milled block
/// (optional column `scan_mesh`). It is registered into K by the row's X_KS
/// (the same fiducials as its cloud, or none) and integrated against the plan
/// surface of its geometry (ScanStudyPlanMesh) as `atc eval volume` does
/// (eval/scan_volume.h): the trial gets "overcut_volume_mm3" and
/// "undercut_volume_mm3" (the fields of the simulated experiment's dexel
/// volumes, drawn by `atc report`) and a "scan_volume" object with the
/// fields of `atc eval volume`'s output. A trial without a mesh has no volume
/// fields (not computed, never 0).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "atc/geometry/triangle_mesh.h"

namespace atc::experiment {

/// One row of a manifest; paths resolved against the manifest's folder.
struct ScanStudyRow {
  int line{0};           ///< 1-based line in the manifest (for messages).
  std::string user{};    ///< Non-empty, no comma.
  std::string mode{};    ///< "PCM", "EM" or "SM" (the manifest may use any case).
  std::string geometry;  ///< "cuboid" or "half_sphere".
  int trial{0};          ///< The user's trial number, >= 1.
  std::filesystem::path cloud{};
  /// Empty: the cloud is in K already. Else NOMINAL.csv and CLOUD.csv (the
  /// `atc eval mesh --fiducials NOMINAL.csv:CLOUD.csv` pair).
  std::optional<std::pair<std::filesystem::path, std::filesystem::path>> fiducials{};
  /// Scanned surface mesh of the block (any format geometry::LoadMesh reads),
  /// in the cloud's frame and unit; empty: none (or no `scan_mesh` column).
  std::filesystem::path scan_mesh{};
};

/// Reads a manifest. Blank lines and lines starting with '#' are skipped; the
/// header must name the six columns (any order) and may name a seventh,
/// `scan_mesh` (a manifest without it is read as before).
/// @throws atc::Error naming the file, line and field: a missing column, an
///         unknown mode or geometry, a trial that is not an integer >= 1, an
///         empty user or cloud, a fiducials field without ':', a repeated
///         (user, mode, geometry, trial), or no rows.
std::vector<ScanStudyRow> ReadScanManifest(const std::filesystem::path& manifest);

/// Options of RunScanStudy (defaults: the simulated experiment's).
struct ScanStudyOptions {
  double floor_margin_mm{3.0};             ///< ExperimentConfig::floor_margin_mm.
  double half_sphere_max_polar_deg{85.0};  ///< ExperimentConfig::half_sphere_max_polar_deg.
  /// Points farther than this from the nominal patch are not part of it (the
  /// walls, the block top, stray points); mm. Also the outlier distance of a
  /// scan mesh's triangles (eval::ScanVolumeOptions::max_distance_mm).
  double max_distance_mm{2.0};
  std::string unit{"mm"};  ///< Unit of the cloud and scan mesh coordinates ("mm" or "m").
  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// Evaluates every row and writes into `out_dir`: results.json (contract of
/// reports/README.md, plus per trial "user", "user_trial", "cloud",
/// "registration" and "selection") and per trial
/// trials/<geometry>_<mode>_<k>/deviations.csv (x_mm,y_mm,z_mm,d_mm in K,
/// the points of the patch) and deviation_map.csv (x_mm,y_mm,d_mm: each
/// point's signed distance from the nominal surface, scattered).
/// @return the number of trials written.
/// @throws atc::Error naming the manifest line and file of the first failure
///         (unreadable cloud, bad fiducials, too few points on the patch, a
///         fit without finite numbers; an unreadable, empty, non-finite or
///         non-manifold scan mesh, one whose extent is 100 times the plan's
///         or a hundredth of it (units off by 1000), or one with no triangle
///         within max_distance_mm of the plan: not registered). Nothing is written
///         on failure.
int RunScanStudy(const std::filesystem::path& manifest, const std::filesystem::path& out_dir,
                 const ScanStudyOptions& options = {});

/// The planned surface of a study geometry in K (mm), normals from the
/// protected material into the free space: the pocket's floor and walls plus
/// the block top around the opening ("cuboid"), the bowl plus the block top
/// ("half_sphere"): the constraint mesh of the shipped plan
/// (datasets/plans/cuboid_pocket.json, half_sphere.json; datasets::ShippedPlan).
/// @throws atc::Error for another geometry name.
geometry::TriangleMesh ScanStudyPlanMesh(const std::string& geometry);

/// Options of the example generator.
struct ExampleStudyOptions {
  int users{3};
  int trials{2};
  int points{400};  ///< Points per cloud (on the patch; walls and top add more).
  unsigned long long seed{2024};
  /// @throws atc::Error naming the field.
  void Validate() const;
};

/// Writes a synthetic study into `dir`: manifest.csv, the nominal fiducials
/// fiducials_<geometry>.csv, and per row clouds/<geometry>_<user>_<mode>_<t>.csv
/// (x_mm,y_mm,z_mm in a scanner frame S) with its fiducials
/// clouds/..._fiducials.csv. Each cloud is a milled block: the evaluated patch
/// displaced by a smooth waviness and a uniform overcut whose sizes depend
/// on mode and user, pointer noise of 0.05 mm, the walls (cuboid) and the
/// block top, a few stray points 5 mm off, all moved by a random rigid pose
/// X_SK. Deterministic for a seed on every platform (its own normal deviates
/// from the 64-bit Mersenne Twister, no std::normal_distribution).
void WriteExampleStudy(const std::filesystem::path& dir, const ExampleStudyOptions& options = {});

}  // namespace atc::experiment
