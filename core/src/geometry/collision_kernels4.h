#pragma once
// The narrow phase of CollisionWorld four triangles at a time, where the
// processor has AVX2 (private to atc_core; collision_kernels4.cc). Each
// function is compiled for AVX2 alone, so it is never inlined into its
// (baseline x86-64) callers: keeping them in their own file costs no call.
// Callers check HaveCastShell4() first and otherwise run the scalar narrow
// phase of collision_narrow_phase.h, which gives the same results.

#include <cstdint>

#include <Eigen/Core>

#include "geometry/collision_narrow_phase.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define ATC_CAST4_AVX2 1
// On the declaration and the definition alike: GCC would otherwise take a
// declaration without it for another version of the function.
#define ATC_AVX2_FN __attribute__((target("avx2")))
#endif

namespace atc::geometry::internal {

// Whether this processor runs CastShell4 (checked once).
bool HaveCastShell4();

#ifdef ATC_CAST4_AVX2
// CastShell's factor t for four triangles at once (one in each double lane),
// bit for bit; +inf where a lane has no contact in time.
ATC_AVX2_FN void CastShell4(const double* const a[4], const double* const b[4],
                            const double* const c[4], const double* const n[4],
                            const Eigen::Vector3d& l_in, const Eigen::Vector3d& m_in, double r_in,
                            double inward_tol, double graze_mm, double t_out[4]);

// The sweep's culls before the closest point for the primitives first ..
// first + count - 1 (count <= 32) of CollisionWorld's cull data: bit j for
// primitive first + j, in *apart_out for those not touched at l.
ATC_AVX2_FN std::uint32_t CullPrims4(const double* cull, std::int32_t first, int count,
                                     const CullQuery& q, std::uint32_t* apart_out);

// The same culls and the entry's distance bound for the entries 0 .. count - 1
// (count <= 32) of a sweep cache's cull data from `data` on.
ATC_AVX2_FN std::uint32_t CullEntries4(const double* data, int count, const CullQuery& q,
                                       std::uint32_t* apart_out);

// Gather's culls for the four primitives of one block of CollisionWorld's cull
// data; each lane's bound in lb2_out, the lanes that pass as bits.
ATC_AVX2_FN int GatherBlock4(const double* data, const Eigen::Vector3d& q_in, double reach,
                             double lb2_out[4]);
#endif

}  // namespace atc::geometry::internal
