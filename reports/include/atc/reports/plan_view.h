#pragma once
/// @file
/// The 3D view of a plan: `atc plan PLAN.json --out DIR` writes it as
/// DIR/plan.html, one self-contained page (inline WebGL 1, no network, the
/// same Content-Security-Policy as report.html) that shows every output mesh
/// in its own colour (constraint red, cad blue), the fitted primitives' input
/// points, and the fits' residuals. Triangles facing the viewer (their normal,
/// by the plan's convention into the free space, pointing out of the screen)
/// are shaded in the mesh's colour, triangles seen from behind in grey, so a
/// flipped surface shows at a glance.

#include <cstddef>
#include <string>

#include "atc/datasets/plan.h"

namespace atc::reports {

/// At most this many triangles of one mesh, and points of one fit, go into
/// the page (an even stride beyond), which keeps a page under about 20 MB.
inline constexpr std::size_t kMaxPlanViewTriangles = 200'000;
inline constexpr std::size_t kMaxPlanViewPoints = 20'000;

/// The page. Its data: a JSON script element "atc-plan" holding per mesh
/// its name, colour and triangles (base64 little-endian float32, per
/// triangle corner x, y, z and the triangle's unit normal) and per fit its
/// label and points (x, y, z); the canvas "atc-plan-view" gets the
/// attribute data-drawn = the triangles and points drawn.
std::string PlanViewHtml(const datasets::Plan& plan, const std::string& plan_file_name);

}  // namespace atc::reports
