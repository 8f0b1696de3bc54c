#include "atc/reports/plan_view.h"

#include <array>
#include <cstdio>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/version.h"
#include "atc/geometry/triangle_mesh.h"

#include "encoding.h"
#include "webgl_view.h"

namespace atc::reports {
namespace {

using internal::Base64;
using internal::FloatBytes;
using internal::HtmlEscape;

// Constraint red, cad blue (as the paper's figures draw the constraint and
// the target), further meshes from a short palette.
std::array<double, 3> ColourOf(const std::string& mesh, std::size_t index) {
  if (mesh == "constraint") return {0.84, 0.25, 0.22};
  if (mesh == "cad") return {0.22, 0.45, 0.80};
  static constexpr std::array<std::array<double, 3>, 4> kPalette = {
      {{0.30, 0.65, 0.30}, {0.60, 0.40, 0.75}, {0.90, 0.60, 0.15}, {0.35, 0.70, 0.75}}};
  return kPalette[index % kPalette.size()];
}

std::string Css(const std::array<double, 3>& c) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", static_cast<int>(c[0] * 255 + 0.5),
                static_cast<int>(c[1] * 255 + 0.5), static_cast<int>(c[2] * 255 + 0.5));
  return buf;
}

// Per triangle corner: x, y, z and the triangle's unit normal (flat shading);
// every stride-th triangle.
std::vector<float> TriangleCorners(const geometry::TriangleMesh& mesh, std::size_t stride) {
  std::vector<float> out;
  out.reserve(18 * (mesh.faces.size() / stride + 1));
  for (std::size_t i = 0; i < mesh.faces.size(); i += stride) {
    const geometry::Triangle t = mesh.triangle(i);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
    for (const Eigen::Vector3d* p : {&t.a, &t.b, &t.c}) {
      for (int k = 0; k < 3; ++k) out.push_back(static_cast<float>((*p)[k]));
      for (int k = 0; k < 3; ++k) out.push_back(static_cast<float>(n[k]));
    }
  }
  return out;
}

// The viewer: flat-shaded triangles, the side facing the viewer in the
// mesh's colour and the back in grey; the fits' points in black; one
// checkbox per layer. Camera and mouse as atcWebGl (webgl_view.h).
constexpr const char* kPlanViewerScript = R"js(
(function () {
  var data = JSON.parse(document.getElementById('atc-plan').textContent);
  var canvas = document.getElementById('atc-plan-view');
  var gl = canvas.getContext('webgl', {preserveDrawingBuffer: true});
  if (!gl) {
    canvas.insertAdjacentHTML('afterend', '<p>This browser has no WebGL.</p>');
    return;
  }
  var MVS = 'attribute vec3 p; attribute vec3 n; uniform mat4 m; varying vec3 vn;' +
    'void main() { gl_Position = m * vec4(p, 1.0); vn = n; }';
  var MFS = 'precision mediump float; varying vec3 vn; uniform vec3 col; uniform vec3 eye;' +
    'void main() { float f = dot(normalize(vn), eye);' +
    ' vec3 c = f > 0.0 ? col : vec3(0.62, 0.62, 0.62);' +
    ' gl_FragColor = vec4(c * (0.45 + 0.55 * abs(f)), 1.0); }';
  var PVS = 'attribute vec3 p; uniform mat4 m;' +
    'void main() { gl_Position = m * vec4(p, 1.0); gl_Position.z -= 0.002; gl_PointSize = 4.0; }';
  var PFS = 'precision mediump float; void main() { gl_FragColor = vec4(0.05, 0.05, 0.05, 1.0); }';
  var mesh = atcWebGl.program(gl, MVS, MFS), pts = atcWebGl.program(gl, PVS, PFS);
  var layers = [], all = [];
  function buffer(v) {
    var b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, v, gl.STATIC_DRAW);
    return b;
  }
  data.meshes.forEach(function (m, i) {
    var v = atcWebGl.decode(m.triangles);
    for (var k = 0; k < v.length; k += 6) all.push(v[k], v[k + 1], v[k + 2]);
    layers.push({id: 'atc-plan-mesh-' + i, kind: 'mesh', buf: buffer(v), n: v.length / 6,
                 col: m.colour});
  });
  data.fits.forEach(function (f, i) {
    var v = atcWebGl.decode(f.points);
    for (var k = 0; k < v.length; ++k) all.push(v[k]);
    layers.push({id: 'atc-plan-fit-' + i, kind: 'points', buf: buffer(v), n: v.length / 3});
  });
  var box = atcWebGl.bounds(all, 3);
  var view = {az: -0.5, el: -1.0, zoom: 1.0};
  function draw() {
    var cam = atcWebGl.camera(view, box.c, box.r, canvas), drawn = 0;
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.enable(gl.DEPTH_TEST);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    layers.forEach(function (L) {
      if (!document.getElementById(L.id).checked) return;
      var prog = L.kind === 'mesh' ? mesh : pts;
      gl.useProgram(prog);
      gl.bindBuffer(gl.ARRAY_BUFFER, L.buf);
      var locP = gl.getAttribLocation(prog, 'p');
      gl.enableVertexAttribArray(locP);
      gl.uniformMatrix4fv(gl.getUniformLocation(prog, 'm'), false, cam.m);
      if (L.kind === 'mesh') {
        var locN = gl.getAttribLocation(prog, 'n');
        gl.vertexAttribPointer(locP, 3, gl.FLOAT, false, 24, 0);
        gl.enableVertexAttribArray(locN);
        gl.vertexAttribPointer(locN, 3, gl.FLOAT, false, 24, 12);
        gl.uniform3fv(gl.getUniformLocation(prog, 'col'), L.col);
        gl.uniform3fv(gl.getUniformLocation(prog, 'eye'), cam.eye);
        gl.drawArrays(gl.TRIANGLES, 0, L.n);
        gl.disableVertexAttribArray(locN);
        drawn += L.n / 3;
      } else {
        gl.vertexAttribPointer(locP, 3, gl.FLOAT, false, 12, 0);
        gl.drawArrays(gl.POINTS, 0, L.n);
        drawn += L.n;
      }
    });
    canvas.setAttribute('data-drawn', String(drawn));
  }
  atcWebGl.interact(canvas, view, draw);
  layers.forEach(function (L) { document.getElementById(L.id).addEventListener('change', draw); });
  draw();
})();
)js";

// The layer checkboxes and the legend of the meshes, and the data object.
void AddMeshes(const datasets::Plan& plan, std::ostringstream* h, nlohmann::json* data) {
  for (std::size_t i = 0; i < plan.meshes.size(); ++i) {
    const datasets::PlanMesh& m = plan.meshes[i];
    const std::size_t stride =
        (m.mesh.faces.size() + kMaxPlanViewTriangles - 1) / kMaxPlanViewTriangles;
    const std::vector<float> corners = TriangleCorners(m.mesh, std::max<std::size_t>(stride, 1));
    const std::array<double, 3> colour = ColourOf(m.name, i);
    *h << "<label><input type=\"checkbox\" checked id=\"atc-plan-mesh-" << i
       << "\"> <span class=\"swatch\" style=\"background:" << Css(colour) << "\"></span>"
       << HtmlEscape(m.name) << " (" << corners.size() / 18 << " of " << m.mesh.faces.size()
       << " triangles): " << HtmlEscape(m.description) << "</label><br>\n";
    (*data)["meshes"].push_back(
        {{"name", m.name}, {"colour", colour}, {"triangles", Base64(FloatBytes(corners))}});
  }
}

void AddFits(const datasets::Plan& plan, std::ostringstream* h, nlohmann::json* data) {
  for (std::size_t i = 0; i < plan.fits.size(); ++i) {
    const datasets::PlanFit& f = plan.fits[i];
    const std::size_t stride = std::max<std::size_t>(
        (f.points_mm.size() + kMaxPlanViewPoints - 1) / kMaxPlanViewPoints, 1);
    std::vector<float> xyz;
    for (std::size_t k = 0; k < f.points_mm.size(); k += stride) {
      for (int a = 0; a < 3; ++a) xyz.push_back(static_cast<float>(f.points_mm[k][a]));
    }
    const std::string label = f.type + (f.name.empty() ? "" : " '" + f.name + "'");
    *h << "<label><input type=\"checkbox\" checked id=\"atc-plan-fit-" << i << "\"> points of "
       << HtmlEscape(label) << " (" << xyz.size() / 3 << " of " << f.points << ", "
       << HtmlEscape(f.points_csv) << ")</label><br>\n";
    (*data)["fits"].push_back({{"label", label}, {"points", Base64(FloatBytes(xyz))}});
  }
}

// The fits' residuals, as the plan's README tabulates them.
void AddFitTable(const datasets::Plan& plan, std::ostringstream* h) {
  if (plan.fits.empty()) return;
  *h << "<h2>Fitted primitives</h2>\n<table><tr><th>primitive</th><th>points file</th><th>n</th>"
        "<th>rms (mm)</th><th>max (mm)</th><th>fitted</th></tr>\n";
  for (const datasets::PlanFit& f : plan.fits) {
    std::string row = datasets::DescribeFit(f, "\x1f");
    *h << "<tr><td>";
    for (char c : HtmlEscape(row)) {
      if (c == '\x1f') {
        *h << "</td><td>";
      } else if (c != '`') {
        *h << c;
      }
    }
    *h << "</td></tr>\n";
  }
  *h << "</table>\n";
}

}  // namespace

std::string PlanViewHtml(const datasets::Plan& plan, const std::string& plan_file_name) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
    << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
       "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n"
    << "<title>" << HtmlEscape(plan.title) << "</title>\n<style>body{font-family:sans-serif;"
    << "max-width:60em;margin:2em auto;padding:0 1em}table{border-collapse:collapse;margin:1em 0}"
       "td,th{border:1px solid #ccc;padding:2px 6px}th{background:#f4f4f4}.note{color:#555}"
       ".swatch{display:inline-block;width:1em;height:1em;vertical-align:middle}</style>"
       "</head>\n<body>\n<h1>"
    << HtmlEscape(plan.title) << "</h1>\n<p class=\"note\">Generated by <code>atc plan "
    << HtmlEscape(plan_file_name) << "</code> (ATC " << kVersion
    << "). Frame: " << HtmlEscape(plan.frame) << " Units: millimetres.</p>\n";
  h << "<p class=\"note\">Triangles whose normal (by the plan's convention from the protected "
       "material into the free space) points towards you are shaded in their mesh's colour, "
       "triangles seen from behind in grey; the points the fitted primitives were fitted to "
       "are black. Drag to rotate, wheel to zoom. Drawn by WebGL in the page itself.</p>\n";
  nlohmann::json data = {{"meshes", nlohmann::json::array()}, {"fits", nlohmann::json::array()}};
  h << "<div>\n";
  AddMeshes(plan, &h, &data);
  AddFits(plan, &h, &data);
  h << "</div>\n<canvas id=\"atc-plan-view\" width=\"900\" height=\"600\" "
       "style=\"border:1px solid #ccc;max-width:100%\"></canvas>\n";
  AddFitTable(plan, &h);
  h << "<script type=\"application/json\" id=\"atc-plan\">" << internal::ScriptSafeJson(data.dump())
    << "</script>\n<script>" << internal::WebGlLibraryScript() << kPlanViewerScript
    << "</script>\n</body></html>\n";
  return h.str();
}

}  // namespace atc::reports
