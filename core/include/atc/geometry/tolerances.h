#pragma once
/// @file
/// The one home of the geometric tolerances that the sweep (collision_world)
/// and the position controller must agree on. docs/controller.md gives the
/// reason for each value and the argument why, with these values, a move that
/// the controller projected can never be reported as entering a constraint the
/// projection was built from.
///
/// Units: millimetres for lengths; "relative" tolerances are multiplied by the
/// magnitude they are relative to (a coordinate, a move length).

#include <algorithm>
#include <limits>

#include <Eigen/Core>

namespace atc::geometry::tolerances {

/// Unit roundoff of double (2^-53 is half of it; epsilon covers one operation
/// with its neighbours).
inline constexpr double kEps = std::numeric_limits<double>::epsilon();

/// The sweep computes the move as m = p - l from the two positions it is given,
/// so m carries the rounding of p = l + d (at most eps/2 * |p|_inf per component)
/// and of the subtraction. Its dot product with a unit normal is therefore off
/// by up to about 2 * sqrt(3) * eps * (|l|_inf + |p|_inf); 8 eps covers it with
/// a margin. Relative to the coordinate magnitude.
inline constexpr double kCoordinateRoundingRel = 8.0 * kEps;

/// Absolute floor of the inward test (the default of
/// SweepOptions::inward_tolerance_mm): below a picometre a move is tangent.
inline constexpr double kInwardFloorMm = 1e-12;

/// A move entering a plane at an angle below this (radians) is tangent to it:
/// 1e-12 mm per mm of travel, far below any tolerance of the sweep. It lets
/// the projection merge normals that differ by rounding (kSameNormal) for a
/// move of any length.
inline constexpr double kTangentAngle = 1e-12;

/// The inward test of one sweep from l to p: a touched triangle is reported at
/// s = 0 when (p - l) . eta < -InwardToleranceMm(...). Scaled by the coordinate
/// magnitude so that the rounding of p = l + d never turns a move that is
/// tangent to a constraint (d . eta >= 0 as the controller computed it) into one
/// that enters it, at any distance from the origin, and by the move's length
/// (kTangentAngle).
inline double InwardToleranceMm(double floor_mm, const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                double move_mm) {
  return std::max(floor_mm,
                  kCoordinateRoundingRel * (l.cwiseAbs().maxCoeff() + p.cwiseAbs().maxCoeff()) +
                      kTangentAngle * move_mm);
}

/// Two move plane normals closer than this (|n_i - n_j|, i.e. radians) are one
/// constraint of the projection: the same edge or vertex reported by two
/// triangles, or the two triangles of a planar quad, differ by a few eps. A
/// move that keeps out of one enters the other at an angle of at most this,
/// which the inward test treats as tangent (kTangentAngle is ten times more),
/// so keeping only one of them never makes the other one "entered".
inline constexpr double kSameNormal = 1e-13;

/// Two normals span a line when |n_i x n_j| exceeds this. Below it the line's
/// direction is lost in rounding (its error is about eps / |n_i x n_j|), and the
/// two planes are as good as one: projecting onto either enters the other by at
/// most |m| * kParallelSin, which the projection's feasibility slack admits and
/// its push-out then removes.
inline constexpr double kParallelSin = 1e-9;

/// A candidate of the projection counts as allowed when it enters no constraint
/// by more than this times |m| (then it is pushed out exactly). It must exceed
/// kParallelSin (see there) and the rounding of the candidates (a few eps). A
/// candidate admitted this way is within sqrt(2 * kFeasibleRel) * |m| of the
/// exact projection (4.5e-5 mm for a 1 mm move), see docs/controller.md.
inline constexpr double kFeasibleRel = kParallelSin + 64.0 * kEps;

/// The push-out moves a candidate this far (times its length) beyond a plane
/// it entered, so that the recomputed dot product is non-negative despite the
/// rounding of the correction itself (a few eps).
inline constexpr double kPushOutRel = 8.0 * kEps;

/// An edge or vertex contact point this close to the plane of a touched face
/// (plus the coordinate rounding) lies in that plane: the face's constraint
/// implies the point's. A point this far above the plane can come this much
/// closer than r to the burr, which is far inside the penetration tolerance
/// (1e-6 mm); the value is the sweep's contact tolerance.
inline constexpr double kCoplanarPointMm = 1e-9;

// ------------------------------------------------------------ mesh loading
// LoadMesh welds vertices and collapses needles (CleanMesh); the reasons for
// the values are in docs/controller.md, "Meshes as they come".

/// Unit roundoff of the two storage precisions of mesh files: float32 (binary
/// STL always, PLY "float") and double.
inline constexpr double kFloatRoundoff = 0x1p-24;
inline constexpr double kDoubleRoundoff = 0x1p-53;

/// Two vertices closer than this many roundoffs of the storage times the
/// largest coordinate magnitude of the mesh are one vertex written twice
/// (an exporter that rounds the shared corner of two facets differently).
/// Distinct features of a constraint are micrometres apart, far above it.
inline constexpr double kWeldRoundoffs = 16.0;

/// The weld tolerance (mm) of a mesh whose largest |coordinate| is
/// `max_abs_coordinate_mm`, stored as float32 or as double.
inline double WeldToleranceMm(double max_abs_coordinate_mm, bool float32_storage) {
  return kWeldRoundoffs * (float32_storage ? kFloatRoundoff : kDoubleRoundoff) *
         max_abs_coordinate_mm;
}

/// A triangle whose smallest altitude is below this times its longest edge
/// is a needle: the sweep's normal (b - a) x (c - a) / |...| is then off by
/// about eps / aspect, which at 1e-10 and below made a sphere touching the
/// long edge pass through it. Collapsing it to its edges moves the surface by
/// at most this times the edge (1e-7 mm for a 10 mm edge).
inline constexpr double kNeedleAspect = 1e-8;

}  // namespace atc::geometry::tolerances
