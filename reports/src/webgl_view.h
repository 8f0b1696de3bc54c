#pragma once
/// @file The WebGL 1 helpers shared by the 3D views of report.html (the
/// digitized points, surface_view.h) and plan.html (the plan's meshes,
/// atc/reports/plan_view.h) (internal): one inline script, no library, no
/// network, so that each page stays one self-contained file under its
/// Content-Security-Policy.

#include <string>
#include <vector>

namespace atc::reports::internal {

/// The script (without <script> tags) that defines `atcWebGl`, a page's
/// views' common code: decode(b64) -> Float32Array, program(gl, vs, fs),
/// bounds(v, stride) -> {c, r} (the bounding box's centre and half
/// diagonal), camera(view, c, r, canvas) -> {m, eye} (the orthographic
/// orbit view: m the column-major 4x4 clip matrix, eye the unit direction
/// towards the viewer in the data's frame; view {az, el, zoom} in radians)
/// and interact(canvas, view, draw) (drag rotates, the wheel zooms).
const char* WebGlLibraryScript();

/// float32 little endian, as JavaScript's Float32Array reads it on every
/// platform browsers run on.
std::string FloatBytes(const std::vector<float>& v);

/// `json` made safe inside a <script> element: "</" (which would end the
/// element early, say in a label) becomes the equal JSON "<\/".
std::string ScriptSafeJson(std::string json);

}  // namespace atc::reports::internal
