#pragma once
/// @file
/// The per-column capsule interval kernel of DexelBlock (internal). It lives in
/// its own translation unit, compiled with -fno-math-errno -fno-trapping-math
/// (eval/CMakeLists.txt); neither flag changes IEEE results, and nothing here
/// reads errno or traps. The row loop is vectorised by hand (see the .cc).

#include <cstdint>

#include <Eigen/Core>

namespace atc::eval::internal {

// Per-capsule constants of the column kernel, in the block frame, relative to
// the start centre A (float, so the row loop vectorises 4 wide).
struct ColumnKernel {
  float r2;      // r^2 for the spheres
  float r2_cyl;  // r^2, or -1 for a pure plunge (no cylinder part)
  float wx, wy, wz;
  float vx, vy;  // unit xy direction of the axis
  float uz;      // z of the unit axis, |uz| >= 1e-12 (a horizontal axis becomes
                 // 1e-12 rad steep: the slab test then needs no branch)
  float sqrt_m;  // |u_xy|
  float inv_sqrt_m;
  float inv_uz;
  float length;
};

/// Precomputes the kernel for the capsule from a to b (block frame), radius r.
ColumnKernel MakeColumnKernel(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r);

/// Exact interval (z relative to a's z) of each vertical column line
/// x = qx0 + c * h, y = qy (both relative to a), c = 0..n-1, inside the
/// capsule: the hull of the two end spheres and the clipped finite cylinder.
/// Empty columns get lo = +inf, hi = -inf. Branch-free so that it vectorises.
void ColumnIntervalsRow(const ColumnKernel& k, float qx0, float h, float qy, int n, float* out_lo,
                        float* out_hi);

/// Cuts the capsule from the columns x = qx0 + c * h, y = qy (relative to the
/// capsule start A, whose z in the block frame is `az`), c = 0..n-1, wherever
/// that only lowers the top of the highest interval (the common case, done in
/// the vectorised loop on top_hi[c]). Columns that need the general interval
/// subtraction instead are left unchanged and flagged general[c] = 1; returns
/// their number. Every column's capsule interval (absolute z; lo > hi when
/// empty) is stored in lo_out[c], hi_out[c] for that. Arrays hold n entries for
/// this row segment and must not alias.
int CutRow(const ColumnKernel& k, float qx0, float h, float qy, float az, int n,
           const float* __restrict top_lo, float* __restrict top_hi, float* __restrict lo_out,
           float* __restrict hi_out, std::int32_t* __restrict general);

/// The two forms CutRow chooses from (for the test that they agree bit for
/// bit): the scalar loop, and the 8-lane AVX2 loop (only where HasAvx2();
/// elsewhere it would execute illegal instructions).
int CutRowScalar(const ColumnKernel& k, float qx0, float h, float qy, float az, int n,
                 const float* __restrict top_lo, float* __restrict top_hi, float* __restrict lo_out,
                 float* __restrict hi_out, std::int32_t* __restrict general);
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
int CutRowAvx2(const ColumnKernel& k, float qx0, float h, float qy, float az, int n,
               const float* __restrict top_lo, float* __restrict top_hi, float* __restrict lo_out,
               float* __restrict hi_out, std::int32_t* __restrict general);
#endif
/// True when this CPU runs CutRowAvx2 (checked once).
bool HasAvx2();

/// A lower bound, in absolute z of the block frame, of the capsule interval
/// bottom that CutRow computes for any column of a row (block frame) of the
/// capsule from a to b, radius r. A row whose material tops (RowMaxTop) lie at
/// or below it is left unchanged by CutRow, so the caller may skip it. Made
/// once per capsule; At() is the row's part.
class RowFloor {
 public:
  RowFloor(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r);
  /// The bound for the row y.
  double At(double y) const;

 private:
  double y_lo_, y_hi_, r2_, z_min_, margin_;
};

/// The highest of top_hi[0..n) (-inf when n = 0 or every column is empty).
/// NaN entries are ignored, as CutRow's touch test ignores them.
float RowMaxTop(const float* top_hi, int n);

}  // namespace atc::eval::internal
