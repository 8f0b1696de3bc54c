#include "atc/eval/milling/dexel_block.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "atc/common/error.h"

#include "milling/dexel_kernel.h"

namespace atc::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kInfF = std::numeric_limits<float>::infinity();
constexpr int kMaxIntervalsLimit = 32;
constexpr int kRowPad = 8;  // AVX2 lanes of the row kernel

// floor/ceil to int without the libm calls that baseline x86-64 makes (no
// SSE4.1 round); clamped first, so that far-away coordinates cannot overflow.
int FloorToInt(double v) {
  v = std::clamp(v, -1e9, 1e9);
  const int i = static_cast<int>(v);
  return i - (v < i ? 1 : 0);
}
int CeilToInt(double v) {
  v = std::clamp(v, -1e9, 1e9);
  const int i = static_cast<int>(v);
  return i + (v > i ? 1 : 0);
}

bool IsWholeMultiple(double value, double step) {
  const double n = value / step;
  return std::abs(n - std::round(n)) <= 1e-6 * std::max(1.0, n);
}

// Clips the ray o + s d, s in [s0, s1], to the box [0, size]; false if empty.
bool ClipToBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& size,
               double* s0, double* s1) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < 0.0 || o[a] > size[a]) return false;
      continue;
    }
    double t0 = (0.0 - o[a]) / d[a];
    double t1 = (size[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    *s0 = std::max(*s0, t0);
    *s1 = std::min(*s1, t1);
  }
  return *s0 <= *s1;
}

// One of the two long edges of a capsule's xy shadow (a 2D stadium): x(y) on
// y in [y0, y1], for the row chords.
struct ShadowEdge {
  double y0, y1, x_at_y0, slope;
};

// The shadow's long edges of the step a -> b (none when the step is vertical
// or parallel to x: then the two discs' chords bound every row).
int ShadowEdges(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                std::array<ShadowEdge, 2>* edges) {
  const double wx = b.x() - a.x();
  const double wy = b.y() - a.y();
  int num_edges = 0;
  const double wlen = std::hypot(wx, wy);
  if (wlen > 1e-9 && std::abs(wy) > 1e-12) {
    const double nx = -wy * radius / wlen;
    const double ny = wx * radius / wlen;
    for (const double sign : {1.0, -1.0}) {
      const double px = a.x() + sign * nx;
      const double py = a.y() + sign * ny;
      ShadowEdge& e = (*edges)[static_cast<std::size_t>(num_edges++)];
      e.slope = wx / wy;
      e.y0 = std::min(py, py + wy);
      e.y1 = std::max(py, py + wy);
      e.x_at_y0 = px + (e.y0 - py) * e.slope;
    }
  }
  return num_edges;
}

// Chord [x_lo, x_hi] of the stadium on the row at y: hull of the two disc
// chords and the crossings of the two long edges (the shadow is convex).
// half_a is the start disc's half chord (-1 when the row misses it).
void RowChord(double y, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r2,
              const std::array<ShadowEdge, 2>& edges, int num_edges, double* x_lo, double* x_hi,
              double* half_a) {
  const double qy_a = y - a.y();
  const double sa = r2 - qy_a * qy_a;
  *half_a = sa >= 0.0 ? std::sqrt(sa) : -1.0;
  if (*half_a >= 0.0) {
    *x_lo = a.x() - *half_a;
    *x_hi = a.x() + *half_a;
  }
  const double qy_b = y - b.y();
  const double sb = r2 - qy_b * qy_b;
  if (sb >= 0.0) {
    const double half_b = std::sqrt(sb);
    *x_lo = std::min(*x_lo, b.x() - half_b);
    *x_hi = std::max(*x_hi, b.x() + half_b);
  }
  for (int k = 0; k < num_edges; ++k) {
    const ShadowEdge& e = edges[static_cast<std::size_t>(k)];
    if (y < e.y0 || y > e.y1) continue;
    const double x = e.x_at_y0 + (y - e.y0) * e.slope;
    *x_lo = std::min(*x_lo, x);
    *x_hi = std::max(*x_hi, x);
  }
}

// A step chained to the previous one: columns inside the start sphere's
// shadow where the capsule's interval cannot exceed that sphere's (already
// removed by the previous step) are left out of the row. lower(t) is convex
// and upper(t) concave along the step, so nothing changes where
// lower'(0) >= 0 and upper'(0) <= 0, i.e. where q.w + |w_z| S <= 0 (q = column
// - A in xy, S the sphere's half chord); S <= half_a makes that a half-line in
// x on this row.
void TrimUnchangedColumns(const Eigen::Vector3d& a, double qy_a, double half_a, double wx,
                          double wy, double abs_wz, double inv_wx, double* x_lo, double* x_hi) {
  const double offset = qy_a * wy + abs_wz * half_a;
  double s0 = a.x() - half_a;
  double s1 = a.x() + half_a;
  if (std::abs(wx) < 1e-15) {
    if (offset > 0.0) s1 = s0 - 1.0;  // the whole chord may change
  } else if (wx > 0.0) {
    s1 = std::min(s1, a.x() - offset * inv_wx);
  } else {
    s0 = std::max(s0, a.x() - offset * inv_wx);
  }
  // Shrink by 1e-6 mm so that rounding never skips a changing column.
  s0 += 1e-6;
  s1 -= 1e-6;
  if (s0 <= s1) {
    if (s0 <= *x_lo + 1e-6) {
      *x_lo = std::max(*x_lo, s1);
    } else if (s1 >= *x_hi - 1e-6) {
      *x_hi = std::min(*x_hi, s0);
    }
  }
}

}  // namespace

void DexelBlockOptions::Validate() const {
  for (int a = 0; a < 3; ++a) {
    ATC_THROW_UNLESS(std::isfinite(size[a]) && size[a] > 0.0,
                     "DexelBlockOptions.size[" << a << "] = " << size[a] << ": must be > 0");
  }
  ATC_THROW_UNLESS(std::isfinite(resolution) && resolution > 0.0,
                   "DexelBlockOptions.resolution = " << resolution << ": must be > 0");
  for (int a = 0; a < 2; ++a) {
    ATC_THROW_UNLESS(IsWholeMultiple(size[a], resolution),
                     "DexelBlockOptions.size[" << a << "] = " << size[a]
                                               << ": must be a whole multiple of resolution "
                                               << resolution);
  }
  ATC_THROW_UNLESS(X_KB.IsRigid(), "DexelBlockOptions.X_KB: not a rigid transform");
  ATC_THROW_UNLESS(max_intervals >= 1 && max_intervals <= kMaxIntervalsLimit,
                   "DexelBlockOptions.max_intervals = " << max_intervals << ": must be in [1, "
                                                        << kMaxIntervalsLimit << "]");
  ATC_THROW_UNLESS(std::isfinite(index_cell_size) && index_cell_size > 0.0,
                   "DexelBlockOptions.index_cell_size = " << index_cell_size << ": must be > 0");
  ATC_THROW_UNLESS(probe_subsample_stride >= 1, "DexelBlockOptions.probe_subsample_stride = "
                                                    << probe_subsample_stride << ": must be >= 1");
  ATC_THROW_UNLESS(reserve_capsules >= 0,
                   "DexelBlockOptions.reserve_capsules = " << reserve_capsules << ": must be >= 0");
  const double columns = std::round(size[0] / resolution) * std::round(size[1] / resolution);
  ATC_THROW_UNLESS(columns <= 2.0e8, "DexelBlockOptions: " << columns
                                                           << " columns (size / resolution): "
                                                              "must be <= 2e8");
  const double cells = std::ceil(size[0] / index_cell_size) * std::ceil(size[1] / index_cell_size) *
                       std::ceil(size[2] / index_cell_size);
  ATC_THROW_UNLESS(cells <= 5.0e7,
                   "DexelBlockOptions.index_cell_size = " << index_cell_size << ": gives " << cells
                                                          << " bins, must be <= 5e7");
}

DexelBlock::DexelBlock(const DexelBlockOptions& options) : options_(options) {
  options_.Validate();
  X_BK_ = options_.X_KB.inverse();
  h_ = options_.resolution;
  nx_ = static_cast<int>(std::lround(options_.size.x() / h_));
  ny_ = static_cast<int>(std::lround(options_.size.y() / h_));
  k_ = options_.max_intervals;
  size_z_ = static_cast<float>(options_.size.z());
  const std::size_t columns = static_cast<std::size_t>(nx_) * ny_;
  counts_.assign(columns, 1);
  top_lo_.assign(columns, 0.0f);
  top_hi_.assign(columns, size_z_);
  rest_.resize(columns * (k_ - 1) * 2);  // not zeroed: see DefaultInitAllocator
  row_lo_.resize(nx_);
  row_hi_.resize(nx_);
  row_general_.resize(nx_);
  if (options_.keep_capsules) {
    cell_ = options_.index_cell_size;
    ncx_ = std::max(1, static_cast<int>(std::ceil(options_.size.x() / cell_)));
    ncy_ = std::max(1, static_cast<int>(std::ceil(options_.size.y() / cell_)));
    ncz_ = std::max(1, static_cast<int>(std::ceil(options_.size.z() / cell_)));
    bins_.resize(static_cast<std::size_t>(ncx_) * ncy_ * ncz_);
    capsules_.reserve(static_cast<std::size_t>(options_.reserve_capsules));
    bounds_.reserve(static_cast<std::size_t>(options_.reserve_capsules));
  }
}

double DexelBlock::InitialVolume() const {
  return static_cast<double>(nx_) * ny_ * h_ * h_ * static_cast<double>(size_z_);
}

double DexelBlock::RemovedVolume() const {
  // Summed on demand (a few ms for 1e6 columns) rather than per column and
  // step, which would serialise the vectorised cut loop on one accumulator.
  double material = 0.0;
  const std::size_t columns = counts_.size();
  for (std::size_t c = 0; c < columns; ++c) {
    const int n = counts_[c];
    if (n == 0) continue;
    double length = static_cast<double>(top_hi_[c]) - top_lo_[c];
    const float* rest = rest_.data() + (c * (k_ - 1) * 2);
    for (int k = 0; k + 1 < n; ++k) length += static_cast<double>(rest[2 * k + 1]) - rest[2 * k];
    material += length;
  }
  return InitialVolume() - material * h_ * h_;
}

std::size_t DexelBlock::MemoryBytes() const {
  std::size_t bytes =
      counts_.capacity() * sizeof(std::uint8_t) +
      (top_lo_.capacity() + top_hi_.capacity() + rest_.capacity()) * sizeof(float) +
      (row_lo_.capacity() + row_hi_.capacity()) * sizeof(float) +
      row_general_.capacity() * sizeof(std::int32_t) + capsules_.capacity() * sizeof(Capsule) +
      bounds_.capacity() * sizeof(BoundSphere) + bins_.capacity() * sizeof(std::vector<Run>);
  for (const auto& bin : bins_) bytes += bin.capacity() * sizeof(Run);
  return bytes;
}

int DexelBlock::Gather(std::size_t c, float* z) const {
  const int n = counts_[c];
  if (n == 0) return 0;
  const float* rest = rest_.data() + (c * (k_ - 1) * 2);
  std::copy(rest, rest + 2 * (n - 1), z);
  z[2 * n - 2] = top_lo_[c];
  z[2 * n - 1] = top_hi_[c];
  return n;
}

int DexelBlock::ColumnIntervals(int i, int j, float* z_pairs) const {
  return Gather(static_cast<std::size_t>(j) * nx_ + i, z_pairs);
}

bool DexelBlock::SubtractFromColumn(std::size_t c, float lo, float hi) noexcept {
  const int count = counts_[c];
  if (count == 0 || lo >= top_hi_[c]) return false;
  // Fast cases for a burr under an overhang (typical at the layered walls),
  // where it cuts the underside of the highest interval or the top of the
  // one below it.
  const float below_hi = count > 1 ? rest_[c * (k_ - 1) * 2 + 2 * (count - 2) + 1] : -kInfF;
  if (hi < top_lo_[c]) {
    if (count == 1 || lo >= below_hi) return false;  // in the gap: nothing left to cut
    float* below = rest_.data() + (c * (k_ - 1) * 2 + 2 * (count - 2));
    if (hi >= below[1] && lo > below[0]) {
      below[1] = lo;  // lowers that interval's top
      return true;
    }
  } else if (lo <= top_lo_[c] && hi < top_hi_[c] && lo >= below_hi && count > 1) {
    top_lo_[c] = hi;  // raises the overhang's underside
    return true;
  }
  std::array<float, 2 * kMaxIntervalsLimit> z;
  const int n = Gather(c, z.data());
  if (hi <= z[0]) return false;
  std::array<float, 2 * (kMaxIntervalsLimit + 1)> out;
  int m = 0;
  bool changed = false;
  for (int k = 0; k < n; ++k) {
    const float l = z[2 * k];
    const float u = z[2 * k + 1];
    if (u <= lo || l >= hi) {
      out[2 * m] = l;
      out[2 * m + 1] = u;
      ++m;
      continue;
    }
    if (l < lo) {
      out[2 * m] = l;
      out[2 * m + 1] = lo;
      ++m;
    }
    if (u > hi) {
      out[2 * m] = hi;
      out[2 * m + 1] = u;
      ++m;
    }
    changed = true;
  }
  if (!changed) return false;
  if (m > k_) {
    // Overflow: make the smallest change that fits K intervals and count it.
    int thin = 0;
    for (int k = 1; k < m; ++k) {
      if (out[2 * k + 1] - out[2 * k] < out[2 * thin + 1] - out[2 * thin]) thin = k;
    }
    int gap = 0;
    for (int k = 1; k + 1 < m; ++k) {
      if (out[2 * k + 2] - out[2 * k + 1] < out[2 * gap + 2] - out[2 * gap + 1]) gap = k;
    }
    const double thickness = static_cast<double>(out[2 * thin + 1]) - out[2 * thin];
    const double gap_width = static_cast<double>(out[2 * gap + 2]) - out[2 * gap + 1];
    if (thickness <= gap_width) {
      std::copy(out.begin() + 2 * thin + 2, out.begin() + 2 * m, out.begin() + 2 * thin);
      stats_.overflow_volume += thickness * h_ * h_;
    } else {
      out[2 * gap + 1] = out[2 * gap + 3];
      std::copy(out.begin() + 2 * gap + 4, out.begin() + 2 * m, out.begin() + 2 * gap + 2);
      stats_.overflow_volume += gap_width * h_ * h_;
    }
    --m;
    ++stats_.overflows;
  }
  counts_[c] = static_cast<std::uint8_t>(m);
  if (m == 0) {
    top_lo_[c] = -kInfF;
    top_hi_[c] = -kInfF;
  } else {
    std::copy(out.begin(), out.begin() + 2 * (m - 1), rest_.begin() + c * (k_ - 1) * 2);
    top_lo_[c] = out[2 * m - 2];
    top_hi_[c] = out[2 * m - 1];
  }
  stats_.max_intervals_used = std::max<std::int64_t>(stats_.max_intervals_used, m);
  return true;
}

void DexelBlock::IndexCapsule(std::uint32_t index, const Eigen::Vector3d& lo,
                              const Eigen::Vector3d& hi) {
  const auto cell_range = [&](int axis, int n, int* c0, int* c1) {
    *c0 = std::clamp(FloorToInt(lo[axis] / cell_), 0, n - 1);
    *c1 = std::clamp(FloorToInt(hi[axis] / cell_), 0, n - 1);
  };
  int x0, x1, y0, y1, z0, z1;
  cell_range(0, ncx_, &x0, &x1);
  cell_range(1, ncy_, &y0, &y1);
  cell_range(2, ncz_, &z0, &z1);
  for (int cz = z0; cz <= z1; ++cz) {
    for (int cy = y0; cy <= y1; ++cy) {
      for (int cx = x0; cx <= x1; ++cx) {
        std::vector<Run>& bin = bins_[CellIndex(cx, cy, cz)];
        if (!bin.empty() && bin.back().last + 1 == index) {
          bin.back().last = index;
        } else {
          bin.push_back({index, index});
        }
      }
    }
  }
}

CutStatus DexelBlock::Cut(const Eigen::Vector3d& p_from_K, const Eigen::Vector3d& p_to_K,
                          double radius, bool cutting) noexcept {
  ++stats_.steps;
  if (!cutting) return CutStatus::kNotCutting;
  if (!p_from_K.allFinite() || !p_to_K.allFinite() || !std::isfinite(radius) || radius <= 0.0) {
    return CutStatus::kInvalidInput;
  }
  const Eigen::Vector3d a = X_BK_ * p_from_K;
  const Eigen::Vector3d b = X_BK_ * p_to_K;
  const Eigen::Vector3d lo = a.cwiseMin(b).array() - radius;
  const Eigen::Vector3d hi = a.cwiseMax(b).array() + radius;
  const Eigen::Vector3d& size = options_.size;
  if ((hi.array() <= 0.0).any() || (lo.array() >= size.array()).any()) {
    return CutStatus::kOutside;
  }
  ++stats_.cutting_steps;
  if (options_.keep_capsules) {
    const auto index = static_cast<std::uint32_t>(capsules_.size());
    capsules_.push_back({a, b, radius});
    const Eigen::Vector3d mid = 0.5 * (a + b);
    // A margin of 1e-6 mm plus 1e-9 relative: far above the rounding of the
    // exact test at block coordinates (about 1e-14 mm).
    const double bound = (radius + 0.5 * (b - a).norm()) * (1.0 + 1e-9) + 1e-6;
    bounds_.push_back({mid.x(), mid.y(), mid.z(), bound * bound});
    IndexCapsule(index, lo, hi);
  }

  const internal::ColumnKernel kernel = internal::MakeColumnKernel(a, b, radius);
  const double r2 = radius * radius;
  // The previous step cut the sphere this one starts from (same point, no
  // smaller radius): then only the leading part of the shadow can change.
  const bool chained = last_cut_valid_ && last_cut_end_B_ == a && radius <= last_cut_radius_;
  last_cut_valid_ = true;
  last_cut_end_B_ = b;
  last_cut_radius_ = radius;
  const double wx = b.x() - a.x();
  const double wy = b.y() - a.y();
  const double abs_wz = std::abs(b.z() - a.z());
  std::array<ShadowEdge, 2> edges{};
  const int num_edges = ShadowEdges(a, b, radius, &edges);
  // Products instead of divisions in the row setup (an ulp of difference can
  // only drop a column whose centre lies exactly on the shadow's edge).
  const double inv_h = 1.0 / h_;
  const double inv_wx = wx != 0.0 ? 1.0 / wx : 0.0;
  const int j0 = std::max(0, CeilToInt(lo.y() * inv_h - 0.5));
  const int j1 = std::min(ny_ - 1, FloorToInt(hi.y() * inv_h - 0.5));
  const float hf = static_cast<float>(h_);
  const float az = static_cast<float>(a.z());
  const internal::RowFloor row_floor(a, b, radius);
  for (int j = j0; j <= j1; ++j) {
    const double y = (j + 0.5) * h_;
    const double qy_a = y - a.y();
    double x_lo = kInf;
    double x_hi = -kInf;
    double half_a = -1.0;
    RowChord(y, a, b, r2, edges, num_edges, &x_lo, &x_hi, &half_a);
    if (!(x_lo <= x_hi)) continue;
    if (chained && half_a > 0.0) {
      TrimUnchangedColumns(a, qy_a, half_a, wx, wy, abs_wz, inv_wx, &x_lo, &x_hi);
    }
    int i0 = std::max(0, CeilToInt(x_lo * inv_h - 0.5));
    const int i1 = std::min(nx_ - 1, FloorToInt(x_hi * inv_h - 0.5));
    if (i0 > i1) continue;
    // Round the segment up to whole vector widths (the extra columns lie
    // outside the changing set, so the exact kernel leaves them alone): the
    // scalar remainder loop otherwise costs ~20% of the row.
    const int n = std::min(nx_, (i1 - i0 + 1 + kRowPad - 1) / kRowPad * kRowPad);
    i0 = std::min(i0, nx_ - n);
    const std::size_t first = static_cast<std::size_t>(j) * nx_ + i0;
    // Material wholly below the capsule in this row's plane (the burr over
    // what it has milled already): the kernel would touch no column.
    if (internal::RowMaxTop(&top_hi_[first], n) <= row_floor.At(y)) {
      stats_.skipped_columns += n;
      continue;
    }
    const float qx0 = static_cast<float>((i0 + 0.5) * h_ - a.x());
    const float qy = static_cast<float>(qy_a);
    const int num_general =
        internal::CutRow(kernel, qx0, hf, qy, az, n, &top_lo_[first], &top_hi_[first],
                         row_lo_.data(), row_hi_.data(), row_general_.data());
    stats_.column_evaluations += n;
    if (num_general == 0) continue;
    // Scan the flags a vector width at a time: flagged columns are few.
    for (int c0 = 0; c0 < n; c0 += kRowPad) {
      const int c1 = std::min(n, c0 + kRowPad);
      std::int32_t any = 0;
      for (int c = c0; c < c1; ++c) any |= row_general_[c];
      if (any == 0) continue;
      for (int c = c0; c < c1; ++c) {
        if (row_general_[c] != 0 && SubtractFromColumn(first + c, row_lo_[c], row_hi_[c])) {
          ++stats_.general_updates;
        }
      }
    }
  }
  return CutStatus::kCut;
}

std::optional<double> DexelBlock::DexelRayHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                              double s_in, double s_out) const {
  const Eigen::Vector3d p = o + s_in * d;
  int i = std::clamp(FloorToInt(p.x() / h_), 0, nx_ - 1);
  int j = std::clamp(FloorToInt(p.y() / h_), 0, ny_ - 1);
  const int step_i = d.x() > 0.0 ? 1 : -1;
  const int step_j = d.y() > 0.0 ? 1 : -1;
  const auto next_boundary = [&](int cell, int step, double origin, double dir) {
    if (dir == 0.0) return kInf;
    const double boundary = (step > 0 ? cell + 1 : cell) * h_;
    return (boundary - origin) / dir;
  };
  double t_x = next_boundary(i, step_i, o.x(), d.x());
  double t_y = next_boundary(j, step_j, o.y(), d.y());
  const double dt_x = d.x() == 0.0 ? kInf : h_ / std::abs(d.x());
  const double dt_y = d.y() == 0.0 ? kInf : h_ / std::abs(d.y());
  double s_a = s_in;
  while (s_a <= s_out) {
    const double s_b = std::min({t_x, t_y, s_out});
    std::array<float, 2 * kMaxIntervalsLimit> z;
    const int n = ColumnIntervals(i, j, z.data());
    double best = kInf;
    for (int k = 0; k < n; ++k) {
      const double l = z[2 * k];
      const double u = z[2 * k + 1];
      if (d.z() == 0.0) {
        const double zz = o.z();
        if (zz >= l && zz <= u) best = std::min(best, s_a);
        continue;
      }
      double sl = (l - o.z()) / d.z();
      double su = (u - o.z()) / d.z();
      if (sl > su) std::swap(sl, su);
      const double enter = std::max(sl, s_a);
      if (enter <= std::min(su, s_b)) best = std::min(best, enter);
    }
    if (best < kInf) return best;
    if (s_b >= s_out) break;
    if (t_x <= t_y) {
      i += step_i;
      s_a = t_x;
      t_x += dt_x;
    } else {
      j += step_j;
      s_a = t_y;
      t_y += dt_y;
    }
    if (i < 0 || i >= nx_ || j < 0 || j >= ny_) break;
  }
  return std::nullopt;
}

bool DexelBlock::InsideAnyCapsule(const Eigen::Vector3d& p_B) const {
  const int cx = std::clamp(FloorToInt(p_B.x() / cell_), 0, ncx_ - 1);
  const int cy = std::clamp(FloorToInt(p_B.y() / cell_), 0, ncy_ - 1);
  const int cz = std::clamp(FloorToInt(p_B.z() / cell_), 0, ncz_ - 1);
  // Newest capsules first: a point in air is most often inside the burr's
  // latest steps, and the answer does not depend on the order. The bounding
  // sphere (with a margin far above rounding) rejects a capsule without the
  // exact test, so the answer is the exact test's.
  const std::vector<Run>& runs = bins_[CellIndex(cx, cy, cz)];
  for (auto run = runs.rbegin(); run != runs.rend(); ++run) {
    for (std::uint32_t k = run->last + 1; k-- > run->first;) {
      const BoundSphere& s = bounds_[k];
      const double dx = p_B.x() - s.x;
      const double dy = p_B.y() - s.y;
      const double dz = p_B.z() - s.z;
      if (dx * dx + dy * dy + dz * dz > s.r2) continue;
      if (CapsuleContains(capsules_[k], p_B)) return true;
    }
  }
  return false;
}

bool DexelBlock::DexelIsMaterial(const Eigen::Vector3d& p_B) const {
  const int i = std::clamp(FloorToInt(p_B.x() / h_), 0, nx_ - 1);
  const int j = std::clamp(FloorToInt(p_B.y() / h_), 0, ny_ - 1);
  std::array<float, 2 * kMaxIntervalsLimit> z;
  const int n = ColumnIntervals(i, j, z.data());
  for (int k = 0; k < n; ++k) {
    if (p_B.z() >= z[2 * k] && p_B.z() <= z[2 * k + 1]) return true;
  }
  return false;
}

std::optional<double> DexelBlock::ExactRayHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                              double s_start, double s_out) const {
  // Walks the bins along the ray from s_start. A point not covered by any of
  // the capsules binned in its bin is material (every capsule containing a
  // point is binned in that point's bin). In each bin the cursor first
  // advances over the union of a strided subset of the bin's capsules (a
  // subset of the removed set, so what it covers is certainly air; most air
  // is deep inside it), and only then over all of them near the surface.
  std::vector<LineInterval> intervals;
  const int stride = std::max(1, options_.probe_subsample_stride);
  double cursor = s_start;
  double nudge = 1e-9;
  int previous_bin = -1;
  const int n[3] = {ncx_, ncy_, ncz_};
  const auto sweep = [&](const std::vector<Run>& runs, int step, double s_exit) {
    intervals.clear();
    for (const Run& run : runs) {
      for (std::uint32_t k = run.first;; k += step) {
        if (k > run.last) k = run.last;  // always include the run's end
        const LineInterval iv = IntersectLineCapsule(o, d, capsules_[k]);
        if (!iv.empty() && iv.s_max > cursor && iv.s_min <= s_exit) intervals.push_back(iv);
        if (k == run.last) break;
      }
    }
    std::sort(intervals.begin(), intervals.end(),
              [](const LineInterval& x, const LineInterval& y) { return x.s_min < y.s_min; });
    for (const LineInterval& iv : intervals) {
      if (iv.s_min > cursor) break;
      cursor = std::max(cursor, iv.s_max);
    }
  };
  while (true) {
    const Eigen::Vector3d p = o + (cursor + nudge) * d;
    int c[3];
    double s_exit = kInf;
    for (int a = 0; a < 3; ++a) {
      c[a] = std::clamp(static_cast<int>(std::floor(p[a] / cell_)), 0, n[a] - 1);
      if (d[a] != 0.0) {
        const double boundary = (d[a] > 0.0 ? c[a] + 1 : c[a]) * cell_;
        s_exit = std::min(s_exit, (boundary - o[a]) / d[a]);
      }
    }
    const int bin = CellIndex(c[0], c[1], c[2]);
    // Rounding can leave the nudged point in the bin it just left; step on.
    nudge = bin == previous_bin ? nudge * 16.0 : 1e-9;
    previous_bin = bin;
    const std::vector<Run>& runs = bins_[bin];
    if (stride > 1) sweep(runs, stride, s_exit);
    if (cursor < s_exit) sweep(runs, 1, s_exit);
    // The cursor is covered by none of this bin's capsules: material if it
    // still lies in this bin, else look again in the bin it moved to.
    if (cursor < s_exit) {
      if (cursor <= s_out) return cursor;
      return std::nullopt;
    }
    if (cursor >= s_out) return std::nullopt;
  }
}

ProbeHit DexelBlock::FirstHit(const Eigen::Vector3d& p_origin_K, const Eigen::Vector3d& direction_K,
                              double max_distance, ProbeMode mode) const {
  ProbeHit result;
  const double norm = direction_K.norm();
  if (!(norm > 0.0) || !p_origin_K.allFinite() || !std::isfinite(norm) || !(max_distance >= 0.0)) {
    return result;
  }
  const Eigen::Vector3d d_K = direction_K / norm;
  const Eigen::Vector3d o = X_BK_ * p_origin_K;
  const Eigen::Vector3d d = X_BK_.rotation() * d_K;
  double s_in = 0.0;
  double s_out = max_distance;
  if (!ClipToBox(o, d, options_.size, &s_in, &s_out)) return result;
  const std::optional<double> guess = DexelRayHit(o, d, s_in, s_out);
  std::optional<double> s_hit = guess;
  if (mode == ProbeMode::kExact && options_.keep_capsules) {
    result.exact = true;
    s_hit = ExactRayHit(o, d, s_in, s_out);
    result.dexel_distance = guess;
  }
  if (!s_hit) return result;
  result.hit = true;
  result.distance = *s_hit;
  result.p_K = p_origin_K + *s_hit * d_K;
  return result;
}

std::optional<double> DexelBlock::TopHeight(double x_K, double y_K, ProbeMode mode) const {
  // Highest z of the block in K, from its eight corners.
  double z_top = -kInf;
  double z_bottom = kInf;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p_B((corner & 1) ? options_.size.x() : 0.0,
                              (corner & 2) ? options_.size.y() : 0.0,
                              (corner & 4) ? options_.size.z() : 0.0);
    const double z = (options_.X_KB * p_B).z();
    z_top = std::max(z_top, z);
    z_bottom = std::min(z_bottom, z);
  }
  const Eigen::Vector3d start(x_K, y_K, z_top + 1.0);
  const ProbeHit hit = FirstHit(start, -Eigen::Vector3d::UnitZ(), z_top - z_bottom + 2.0, mode);
  if (!hit.hit) return std::nullopt;
  return hit.p_K.z();
}

bool DexelBlock::IsMaterial(const Eigen::Vector3d& p_K) const {
  const Eigen::Vector3d p = X_BK_ * p_K;
  if ((p.array() < 0.0).any() || (p.array() > options_.size.array()).any()) return false;
  if (options_.keep_capsules) return !InsideAnyCapsule(p);
  return DexelIsMaterial(p);
}

}  // namespace atc::eval
