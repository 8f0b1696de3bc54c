#include "surface_view.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "atc/common/csv.h"
#include "atc/common/error.h"

#include "encoding.h"
#include "webgl_view.h"

namespace atc::reports::internal {
namespace {

namespace fs = std::filesystem;

// 99th percentile of |d| (the maps' colour scale rule), at least 1 um.
double ColourLimit(const std::vector<const SurfacePoints*>& panels) {
  std::vector<double> a;
  for (const SurfacePoints* p : panels) {
    for (std::size_t i = 3; i < p->xyzd.size(); i += 4) a.push_back(std::abs(p->xyzd[i]));
  }
  if (a.empty()) return 1.0;
  const std::size_t k = static_cast<std::size_t>(0.99 * static_cast<double>(a.size() - 1));
  std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(k), a.end());
  return std::max(a[k], 1e-3);
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// The viewer: WebGL 1 points, coloured in the vertex shader by d / limit on
// CloudCompare's blue-green-yellow-red ramp; the camera and the mouse are
// atcWebGl's (webgl_view.h).
constexpr const char* kViewerScript = R"js(
(function () {
  var data = JSON.parse(document.getElementById('atc-surfaces').textContent);
  var VS = 'attribute vec3 p; attribute float d; uniform mat4 m; uniform float lim;' +
    'varying vec3 c;' +
    'vec3 ramp(float t) { t = clamp(t, 0.0, 1.0);' +
    ' if (t < 1.0 / 3.0) return mix(vec3(0.0, 0.0, 1.0), vec3(0.0, 1.0, 0.0), 3.0 * t);' +
    ' if (t < 2.0 / 3.0) return mix(vec3(0.0, 1.0, 0.0), vec3(1.0, 1.0, 0.0), 3.0 * t - 1.0);' +
    ' return mix(vec3(1.0, 1.0, 0.0), vec3(1.0, 0.0, 0.0), 3.0 * t - 2.0); }' +
    'void main() { gl_Position = m * vec4(p, 1.0); gl_PointSize = 3.0;' +
    ' c = ramp(0.5 + 0.5 * d / lim); }';
  var FS = 'precision mediump float; varying vec3 c;' +
    'void main() { gl_FragColor = vec4(c, 1.0); }';
  data.forEach(function (g, gi) {
    var canvas = document.getElementById('atc-surface-' + gi);
    var select = document.getElementById('atc-surface-select-' + gi);
    var gl = canvas.getContext('webgl', {preserveDrawingBuffer: true});
    if (!gl) {
      canvas.insertAdjacentHTML('afterend', '<p>This browser has no WebGL.</p>');
      return;
    }
    var prog = atcWebGl.program(gl, VS, FS);
    var locP = gl.getAttribLocation(prog, 'p'), locD = gl.getAttribLocation(prog, 'd');
    var locM = gl.getUniformLocation(prog, 'm'), locL = gl.getUniformLocation(prog, 'lim');
    var view = {az: -0.5, el: -1.0, zoom: 1.0};
    var cache = {};
    function panel(i) {
      if (cache[i]) return cache[i];
      var v = atcWebGl.decode(g.panels[i].points), b = atcWebGl.bounds(v, 4);
      var buf = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.bufferData(gl.ARRAY_BUFFER, v, gl.STATIC_DRAW);
      return (cache[i] = {buf: buf, n: v.length / 4, c: b.c, r: b.r});
    }
    function draw() {
      var P = panel(+select.value);
      gl.viewport(0, 0, canvas.width, canvas.height);
      gl.clearColor(1, 1, 1, 1);
      gl.enable(gl.DEPTH_TEST);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.useProgram(prog);
      gl.bindBuffer(gl.ARRAY_BUFFER, P.buf);
      gl.enableVertexAttribArray(locP);
      gl.vertexAttribPointer(locP, 3, gl.FLOAT, false, 16, 0);
      gl.enableVertexAttribArray(locD);
      gl.vertexAttribPointer(locD, 1, gl.FLOAT, false, 16, 12);
      gl.uniformMatrix4fv(locM, false, atcWebGl.camera(view, P.c, P.r, canvas).m);
      gl.uniform1f(locL, g.limit);
      gl.drawArrays(gl.POINTS, 0, P.n);
      canvas.setAttribute('data-drawn', String(P.n));
    }
    atcWebGl.interact(canvas, view, draw);
    select.addEventListener('change', draw);
    draw();
  });
})();
)js";

}  // namespace

std::vector<SurfacePoints> ReadSurfacePoints(const fs::path& dir, const RunResults& run) {
  std::vector<SurfacePoints> out;
  for (const TrialResult& t : run.trials) {
    if (t.files.deviations_csv.empty()) continue;
    const fs::path given(t.files.deviations_csv);
    const fs::path path = given.is_absolute() ? given : dir / given;
    NumericTable table;
    try {
      NumericTableOptions o;
      o.required_columns = {"x_mm", "y_mm", "z_mm", "d_mm"};
      table = ReadNumericTable(path, o);
    } catch (const Error&) {
      continue;  // Listed under "missing or inconsistent inputs" already.
    }
    if (table.rows() == 0) continue;
    SurfacePoints s;
    s.geometry = t.geometry;
    s.label = "trial " + std::to_string(t.trial) + ", " + t.mode +
              (t.operator_name.empty() ? "" : " (" + t.operator_name + ")");
    s.total = table.rows();
    const std::size_t cols[4] = {*table.FindColumn("x_mm"), *table.FindColumn("y_mm"),
                                 *table.FindColumn("z_mm"), *table.FindColumn("d_mm")};
    const std::size_t stride = (table.rows() + kMaxViewPoints - 1) / kMaxViewPoints;
    for (std::size_t r = 0; r < table.rows(); r += stride) {
      for (std::size_t c : cols) s.xyzd.push_back(static_cast<float>(table.at(r, c)));
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::string SurfaceViewHtml(const std::vector<SurfacePoints>& surfaces) {
  std::ostringstream h;
  h << "<h2 id=\"surfaces\">3D view of the milled surfaces</h2>\n";
  std::vector<std::string> geometries;
  for (const auto& s : surfaces) {
    if (std::find(geometries.begin(), geometries.end(), s.geometry) == geometries.end()) {
      geometries.push_back(s.geometry);
    }
  }
  if (geometries.empty()) {
    h << "<p>No trial has a readable deviations_csv with x_mm, y_mm, z_mm and d_mm.</p>\n";
    return h.str();
  }
  h << "<p class=\"note\">Each trial's digitized points in frame K, coloured by their signed "
       "deviation d from the fitted reference (the tables' d) on CloudCompare's default scale: "
       "blue most negative (overcut), green, yellow, red most positive (material left), over "
       "&plusmn;the 99th percentile of |d| of the geometry. Drag to rotate, wheel to zoom; at "
       "most "
    << kMaxViewPoints
    << " points per trial (an even stride over the file). Drawn by WebGL in "
       "the page itself.</p>\n";
  nlohmann::json data = nlohmann::json::array();
  for (std::size_t gi = 0; gi < geometries.size(); ++gi) {
    std::vector<const SurfacePoints*> panels;
    for (const auto& s : surfaces) {
      if (s.geometry == geometries[gi]) panels.push_back(&s);
    }
    const double limit = ColourLimit(panels);
    nlohmann::json g = {{"geometry", geometries[gi]}, {"limit", limit}, {"panels", {}}};
    h << "<figure class=\"surface-view\"><div><label>" << HtmlEscape(geometries[gi])
      << ": <select id=\"atc-surface-select-" << gi << "\">";
    for (std::size_t i = 0; i < panels.size(); ++i) {
      h << "<option value=\"" << i << "\">" << HtmlEscape(panels[i]->label) << " ("
        << panels[i]->xyzd.size() / 4 << " of " << panels[i]->total << " points)</option>";
      g["panels"].push_back(
          {{"label", panels[i]->label}, {"points", Base64(FloatBytes(panels[i]->xyzd))}});
    }
    h << "</select></label></div>\n<canvas id=\"atc-surface-" << gi
      << "\" width=\"900\" height=\"600\" style=\"border:1px solid #ccc;max-width:100%\">"
         "</canvas>\n"
      << "<div style=\"display:flex;align-items:center;gap:8px;max-width:900px\"><span>"
      << Fixed(-limit, 3)
      << " mm</span><div style=\"flex:1;height:14px;background:"
         "linear-gradient(to right,#0000ff,#00ff00,#ffff00,#ff0000)\"></div><span>+"
      << Fixed(limit, 3) << " mm</span></div>\n<figcaption>" << HtmlEscape(geometries[gi])
      << ": signed deviation d of every trial's points, colour scale &plusmn;" << Fixed(limit, 3)
      << " mm (points beyond it in the end colours).</figcaption></figure>\n";
    data.push_back(std::move(g));
  }
  h << "<script type=\"application/json\" id=\"atc-surfaces\">" << ScriptSafeJson(data.dump())
    << "</script>\n<script>" << WebGlLibraryScript() << kViewerScript << "</script>\n";
  return h.str();
}

}  // namespace atc::reports::internal
