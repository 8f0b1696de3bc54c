#include "atc/pipeline/home_trajectory.h"

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"

namespace atc::pipeline {

HomeTrajectory ParseHomeTrajectory(std::string_view text, const std::string& source_name,
                                   const HomeTrajectoryOptions& options) {
  const NumericTable table =
      ParseNumericTable(text, source_name, {.required_columns = {"t_s", "x_mm", "y_mm", "z_mm"}});
  if (options.min_rows <= 1) {
    ATC_THROW_UNLESS(table.rows() > 0 || options.min_rows == 0, source_name << ": no rows");
  } else {
    ATC_THROW_UNLESS(table.rows() >= options.min_rows,
                     source_name << ": need at least " << options.min_rows << " rows");
  }
  // Every column is looked up by name: the header may list them in any order.
  const std::size_t ct = *table.FindColumn("t_s");
  const std::size_t cx = *table.FindColumn("x_mm");
  const std::size_t cy = *table.FindColumn("y_mm");
  const std::size_t cz = *table.FindColumn("z_mm");
  HomeTrajectory out;
  out.t_s.reserve(table.rows());
  out.home_K_mm.reserve(table.rows());
  out.line_numbers = table.line_numbers;
  for (std::size_t i = 0; i < table.rows(); ++i) {
    out.t_s.push_back(table.at(i, ct));
    out.home_K_mm.emplace_back(table.at(i, cx), table.at(i, cy), table.at(i, cz));
    ATC_THROW_UNLESS(!options.strictly_increasing_time || i == 0 || out.t_s[i] > out.t_s[i - 1],
                     source_name << ":" << table.line_numbers[i] << ": t_s must increase");
  }
  return out;
}

HomeTrajectory ReadHomeTrajectory(const std::filesystem::path& path,
                                  const HomeTrajectoryOptions& options) {
  return ParseHomeTrajectory(ReadFileToString(path), path.string(), options);
}

}  // namespace atc::pipeline
