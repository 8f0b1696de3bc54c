#include "milling/dexel_kernel.h"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#endif

namespace atc::eval::internal {
namespace {
constexpr float kInfF = std::numeric_limits<float>::infinity();
}  // namespace

// The row loop has an explicit AVX2 form (8 lanes) where the CPU has it,
// chosen once at run time; elsewhere the scalar loop. GCC does not vectorise
// the scalar loop by itself (a profile showed its AVX2 clone running one
// column at a time), hence the intrinsics. Both forms do the same IEEE single
// operations in the same order (no FMA, which would round differently), and
// std::min / std::max are mapped to MINPS / MAXPS with the operands ordered so
// that ties, signed zeros and NaNs pick the same value, so every lane's result
// is bit-identical to the scalar loop's.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define ATC_DEXEL_HAVE_AVX2 1
#endif

ColumnKernel MakeColumnKernel(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
  ColumnKernel k{};
  const Eigen::Vector3d w = b - a;
  const double length = w.norm();
  const double wxy = std::hypot(w.x(), w.y());
  k.r2 = static_cast<float>(r * r);
  k.wx = static_cast<float>(w.x());
  k.wy = static_cast<float>(w.y());
  k.wz = static_cast<float>(w.z());
  k.length = static_cast<float>(length);
  // Pure plunge (or a sphere): the cylinder part lies inside the spheres' hull
  // up to wxy <= 1e-9 mm.
  if (wxy <= 1e-9) {
    k.r2_cyl = -1.0f;
    k.vx = 1.0f;
    k.vy = 0.0f;
    k.uz = 1.0f;
    k.sqrt_m = 1.0f;
    k.inv_sqrt_m = 1.0f;
    k.inv_uz = 1.0f;
    return k;
  }
  k.r2_cyl = k.r2;
  k.vx = static_cast<float>(w.x() / wxy);
  k.vy = static_cast<float>(w.y() / wxy);
  double uz = w.z() / length;
  if (std::abs(uz) < 1e-12) uz = std::signbit(uz) ? -1e-12 : 1e-12;
  const double sqrt_m = wxy / length;
  k.uz = static_cast<float>(uz);
  k.sqrt_m = static_cast<float>(sqrt_m);
  k.inv_sqrt_m = static_cast<float>(1.0 / sqrt_m);
  k.inv_uz = static_cast<float>(1.0 / uz);
  return k;
}

namespace {

// Exact interval [lo, hi] (z relative to A) of the vertical line through
// (qx, qy) (relative to A) inside the capsule; lo > hi when empty.
inline void ColumnInterval(const ColumnKernel& k, float qx, float qy, float qy2, float by2,
                           float* lo, float* hi) {
  // Sphere at A.
  const float sa = k.r2 - (qx * qx + qy2);
  const float ra = std::sqrt(std::max(sa, 0.0f));
  const float lo_a = sa >= 0.0f ? -ra : kInfF;
  const float hi_a = sa >= 0.0f ? ra : -kInfF;
  // Sphere at B.
  const float bx = qx - k.wx;
  const float sb = k.r2 - (bx * bx + by2);
  const float rb = std::sqrt(std::max(sb, 0.0f));
  const float lo_b = sb >= 0.0f ? k.wz - rb : kInfF;
  const float hi_b = sb >= 0.0f ? k.wz + rb : -kInfF;
  // Finite cylinder: `perp` is the distance from the axis' xy line; the roots
  // are (along * uz -+ sqrt(r^2 - perp^2)) / |u_xy|, clipped to the slab where
  // the projection onto the axis lies on the segment.
  const float along = qx * k.vx + qy * k.vy;
  const float perp = qx * k.vy - qy * k.vx;
  const float sc = k.r2_cyl - perp * perp;
  const float rc = std::sqrt(std::max(sc, 0.0f));
  const float mid = along * k.uz * k.inv_sqrt_m;
  const float half = rc * k.inv_sqrt_m;
  const float t0 = -along * k.sqrt_m * k.inv_uz;
  const float t1 = (k.length - along * k.sqrt_m) * k.inv_uz;
  const float cl = std::max(mid - half, std::min(t0, t1));
  const float ch = std::min(mid + half, std::max(t0, t1));
  const bool valid_c = (sc >= 0.0f) & (cl <= ch);
  const float lo_c = valid_c ? cl : kInfF;
  const float hi_c = valid_c ? ch : -kInfF;
  *lo = std::min(std::min(lo_a, lo_b), lo_c);
  *hi = std::max(std::max(hi_a, hi_b), hi_c);
}

}  // namespace

void ColumnIntervalsRow(const ColumnKernel& k, float qx0, float h, float qy, int n, float* out_lo,
                        float* out_hi) {
  const float qy2 = qy * qy;
  const float by = qy - k.wy;
  const float by2 = by * by;
  for (int c = 0; c < n; ++c) {
    ColumnInterval(k, qx0 + static_cast<float>(c) * h, qy, qy2, by2, &out_lo[c], &out_hi[c]);
  }
}

namespace {

// The scalar cut of columns [c_begin, n) of the row (column c at qx0 + c * h).
inline int CutColumnsScalar(const ColumnKernel& k, float qx0, float h, float qy, float az,
                            int c_begin, int n, const float* __restrict top_lo,
                            float* __restrict top_hi, float* __restrict lo_out,
                            float* __restrict hi_out, std::int32_t* __restrict general) {
  const float qy2 = qy * qy;
  const float by = qy - k.wy;
  const float by2 = by * by;
  int num_general = 0;
  for (int c = c_begin; c < n; ++c) {
    float lo;
    float hi;
    ColumnInterval(k, qx0 + static_cast<float>(c) * h, qy, qy2, by2, &lo, &hi);
    lo += az;
    hi += az;
    const float th = top_hi[c];
    // An empty column has th = -inf, so `touch` is false there.
    const bool touch = (lo < hi) & (lo < th);
    const bool fast = touch & (hi >= th) & (lo > top_lo[c]);
    const bool slow = touch & !fast;
    top_hi[c] = fast ? lo : th;
    general[c] = slow ? 1 : 0;
    lo_out[c] = lo;
    hi_out[c] = hi;
    num_general += slow ? 1 : 0;
  }
  return num_general;
}

}  // namespace

int CutRowScalar(const ColumnKernel& k, float qx0, float h, float qy, float az, int n,
                 const float* __restrict top_lo, float* __restrict top_hi, float* __restrict lo_out,
                 float* __restrict hi_out, std::int32_t* __restrict general) {
  return CutColumnsScalar(k, qx0, h, qy, az, 0, n, top_lo, top_hi, lo_out, hi_out, general);
}

#ifdef ATC_DEXEL_HAVE_AVX2
namespace {

// std::min(a, b) is (b < a) ? b : a, which is MINPS(b, a); std::max(a, b) is
// (a < b) ? b : a, which is MAXPS(b, a).
__attribute__((target("avx2"))) inline __m256 StdMin(__m256 a, __m256 b) {
  return _mm256_min_ps(b, a);
}
__attribute__((target("avx2"))) inline __m256 StdMax(__m256 a, __m256 b) {
  return _mm256_max_ps(b, a);
}
// c ? a : b per lane (c all ones or all zeros).
__attribute__((target("avx2"))) inline __m256 Select(__m256 c, __m256 a, __m256 b) {
  return _mm256_blendv_ps(b, a, c);
}

}  // namespace

__attribute__((target("avx2"))) int CutRowAvx2(const ColumnKernel& k, float qx0, float h, float qy,
                                               float az, int n, const float* __restrict top_lo,
                                               float* __restrict top_hi, float* __restrict lo_out,
                                               float* __restrict hi_out,
                                               std::int32_t* __restrict general) {
  const float qy2 = qy * qy;
  const float by = qy - k.wy;
  const float by2 = by * by;
  // Row constants of ColumnInterval, in the scalar loop's order of operations.
  const float qy_vy = qy * k.vy;
  const float qy_vx = qy * k.vx;
  const __m256 zero = _mm256_setzero_ps();
  const __m256 inf = _mm256_set1_ps(kInfF);
  const __m256 minus_inf = _mm256_set1_ps(-kInfF);
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256 v_r2 = _mm256_set1_ps(k.r2);
  const __m256 v_r2_cyl = _mm256_set1_ps(k.r2_cyl);
  const __m256 v_wx = _mm256_set1_ps(k.wx);
  const __m256 v_wz = _mm256_set1_ps(k.wz);
  const __m256 v_vx = _mm256_set1_ps(k.vx);
  const __m256 v_vy = _mm256_set1_ps(k.vy);
  const __m256 v_uz = _mm256_set1_ps(k.uz);
  const __m256 v_sqrt_m = _mm256_set1_ps(k.sqrt_m);
  const __m256 v_inv_sqrt_m = _mm256_set1_ps(k.inv_sqrt_m);
  const __m256 v_inv_uz = _mm256_set1_ps(k.inv_uz);
  const __m256 v_length = _mm256_set1_ps(k.length);
  const __m256 v_qy2 = _mm256_set1_ps(qy2);
  const __m256 v_by2 = _mm256_set1_ps(by2);
  const __m256 v_qy_vy = _mm256_set1_ps(qy_vy);
  const __m256 v_qy_vx = _mm256_set1_ps(qy_vx);
  const __m256 v_qx0 = _mm256_set1_ps(qx0);
  const __m256 v_h = _mm256_set1_ps(h);
  const __m256 v_az = _mm256_set1_ps(az);
  const __m256 lanes = _mm256_setr_ps(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f);
  const __m256i one = _mm256_set1_epi32(1);
  int num_general = 0;
  int c = 0;
  for (; c + 8 <= n; c += 8) {
    // static_cast<float>(c + lane) is exact (c < 2^24), as in the scalar loop.
    const __m256 cf = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(c)), lanes);
    const __m256 qx = _mm256_add_ps(v_qx0, _mm256_mul_ps(cf, v_h));
    // Sphere at A.
    const __m256 sa = _mm256_sub_ps(v_r2, _mm256_add_ps(_mm256_mul_ps(qx, qx), v_qy2));
    const __m256 ra = _mm256_sqrt_ps(StdMax(sa, zero));
    const __m256 in_a = _mm256_cmp_ps(sa, zero, _CMP_GE_OQ);
    const __m256 lo_a = Select(in_a, _mm256_xor_ps(ra, sign), inf);
    const __m256 hi_a = Select(in_a, ra, minus_inf);
    // Sphere at B.
    const __m256 bx = _mm256_sub_ps(qx, v_wx);
    const __m256 sb = _mm256_sub_ps(v_r2, _mm256_add_ps(_mm256_mul_ps(bx, bx), v_by2));
    const __m256 rb = _mm256_sqrt_ps(StdMax(sb, zero));
    const __m256 in_b = _mm256_cmp_ps(sb, zero, _CMP_GE_OQ);
    const __m256 lo_b = Select(in_b, _mm256_sub_ps(v_wz, rb), inf);
    const __m256 hi_b = Select(in_b, _mm256_add_ps(v_wz, rb), minus_inf);
    // Finite cylinder.
    const __m256 along = _mm256_add_ps(_mm256_mul_ps(qx, v_vx), v_qy_vy);
    const __m256 perp = _mm256_sub_ps(_mm256_mul_ps(qx, v_vy), v_qy_vx);
    const __m256 sc = _mm256_sub_ps(v_r2_cyl, _mm256_mul_ps(perp, perp));
    const __m256 rc = _mm256_sqrt_ps(StdMax(sc, zero));
    const __m256 mid = _mm256_mul_ps(_mm256_mul_ps(along, v_uz), v_inv_sqrt_m);
    const __m256 half = _mm256_mul_ps(rc, v_inv_sqrt_m);
    const __m256 t0 = _mm256_mul_ps(_mm256_mul_ps(_mm256_xor_ps(along, sign), v_sqrt_m), v_inv_uz);
    const __m256 t1 =
        _mm256_mul_ps(_mm256_sub_ps(v_length, _mm256_mul_ps(along, v_sqrt_m)), v_inv_uz);
    const __m256 cl = StdMax(_mm256_sub_ps(mid, half), StdMin(t0, t1));
    const __m256 ch = StdMin(_mm256_add_ps(mid, half), StdMax(t0, t1));
    const __m256 valid_c =
        _mm256_and_ps(_mm256_cmp_ps(sc, zero, _CMP_GE_OQ), _mm256_cmp_ps(cl, ch, _CMP_LE_OQ));
    const __m256 lo_c = Select(valid_c, cl, inf);
    const __m256 hi_c = Select(valid_c, ch, minus_inf);
    const __m256 lo = _mm256_add_ps(StdMin(StdMin(lo_a, lo_b), lo_c), v_az);
    const __m256 hi = _mm256_add_ps(StdMax(StdMax(hi_a, hi_b), hi_c), v_az);
    // The cut, as in the scalar loop.
    const __m256 th = _mm256_loadu_ps(top_hi + c);
    const __m256 tl = _mm256_loadu_ps(top_lo + c);
    const __m256 touch =
        _mm256_and_ps(_mm256_cmp_ps(lo, hi, _CMP_LT_OQ), _mm256_cmp_ps(lo, th, _CMP_LT_OQ));
    const __m256 fast = _mm256_and_ps(
        touch, _mm256_and_ps(_mm256_cmp_ps(hi, th, _CMP_GE_OQ), _mm256_cmp_ps(lo, tl, _CMP_GT_OQ)));
    const __m256 slow = _mm256_andnot_ps(fast, touch);
    _mm256_storeu_ps(top_hi + c, Select(fast, lo, th));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(general + c),
                        _mm256_and_si256(_mm256_castps_si256(slow), one));
    _mm256_storeu_ps(lo_out + c, lo);
    _mm256_storeu_ps(hi_out + c, hi);
    num_general += __builtin_popcount(static_cast<unsigned>(_mm256_movemask_ps(slow)));
  }
  if (c < n) {
    num_general +=
        CutColumnsScalar(k, qx0, h, qy, az, c, n, top_lo, top_hi, lo_out, hi_out, general);
  }
  return num_general;
}
#endif

bool HasAvx2() {
#ifdef ATC_DEXEL_HAVE_AVX2
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

// Every point of the capsule lies within r of a point q of the segment, so in
// the plane y = const its z is at least q_z - sqrt(r^2 - (y - q_y)^2) >=
// min(a_z, b_z) - sqrt(r^2 - dy^2), dy the plane's distance from the segment's
// y range. The kernel computes its chords in single precision relative to A:
// an error of a few ulp of (r + |b - a|)^2 under a square root near the rim
// moves a chord end by up to about (r + |b - a|) sqrt(8 eps_f), 1e-3 of it;
// the margin is twenty times that, plus the rounding of the absolute z.
RowFloor::RowFloor(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r)
    : y_lo_(std::min(a.y(), b.y())),
      y_hi_(std::max(a.y(), b.y())),
      r2_(r * r),
      z_min_(std::min(a.z(), b.z())),
      margin_(0.02 * (r + (b - a).norm()) +
              16.0 * std::numeric_limits<float>::epsilon() * (std::abs(a.z()) + std::abs(b.z()))) {}

double RowFloor::At(double y) const {
  const double dy = y < y_lo_ ? y_lo_ - y : (y > y_hi_ ? y - y_hi_ : 0.0);
  const double chord = std::sqrt(std::max(r2_ - dy * dy, 0.0));
  return z_min_ - chord - margin_;
}

namespace {

float RowMaxTopScalar(const float* top_hi, int c, int n, float m) {
  for (; c < n; ++c) m = top_hi[c] > m ? top_hi[c] : m;
  return m;
}

#ifdef ATC_DEXEL_HAVE_AVX2
// MAXPS(x, m) returns m when either is NaN, as the scalar form does.
__attribute__((target("avx2"))) float RowMaxTopAvx2(const float* top_hi, int n) {
  __m256 m = _mm256_set1_ps(-kInfF);
  int c = 0;
  for (; c + 8 <= n; c += 8) m = _mm256_max_ps(_mm256_loadu_ps(top_hi + c), m);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, m);
  return RowMaxTopScalar(top_hi, c, n, RowMaxTopScalar(lanes, 0, 8, -kInfF));
}
#endif

}  // namespace

float RowMaxTop(const float* top_hi, int n) {
#ifdef ATC_DEXEL_HAVE_AVX2
  if (HasAvx2()) return RowMaxTopAvx2(top_hi, n);
#endif
  return RowMaxTopScalar(top_hi, 0, n, -kInfF);
}

int CutRow(const ColumnKernel& k, float qx0, float h, float qy, float az, int n,
           const float* __restrict top_lo, float* __restrict top_hi, float* __restrict lo_out,
           float* __restrict hi_out, std::int32_t* __restrict general) {
#ifdef ATC_DEXEL_HAVE_AVX2
  if (HasAvx2()) return CutRowAvx2(k, qx0, h, qy, az, n, top_lo, top_hi, lo_out, hi_out, general);
#endif
  return CutRowScalar(k, qx0, h, qy, az, n, top_lo, top_hi, lo_out, hi_out, general);
}

}  // namespace atc::eval::internal
