#include "webgl_view.h"

#include <bit>
#include <cstdint>

namespace atc::reports::internal {
namespace {

// The orbit camera: azimuth az about +z, elevation el (0 looks down -z,
// -pi/2 from the side), orthographic, scaled so the bounding sphere (c, r)
// fills the canvas's height at zoom 1; depth along the view direction.
constexpr const char* kLibrary = R"js(
var atcWebGl = (function () {
  function decode(b64) {
    var s = atob(b64), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; ++i) u[i] = s.charCodeAt(i);
    return new Float32Array(u.buffer);
  }
  function shader(gl, type, src) {
    var s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  }
  function program(gl, vs, fs) {
    var prog = gl.createProgram();
    gl.attachShader(prog, shader(gl, gl.VERTEX_SHADER, vs));
    gl.attachShader(prog, shader(gl, gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
    return prog;
  }
  function bounds(v, stride) {
    var lo = [1e9, 1e9, 1e9], hi = [-1e9, -1e9, -1e9];
    for (var k = 0; k + 2 < v.length; k += stride) {
      for (var a = 0; a < 3; ++a) {
        lo[a] = Math.min(lo[a], v[k + a]);
        hi[a] = Math.max(hi[a], v[k + a]);
      }
    }
    var c = [0, 1, 2].map(function (a) { return 0.5 * (lo[a] + hi[a]); });
    var r = 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
    return {c: c, r: r};
  }
  function camera(view, c, r, canvas) {
    var cz = Math.cos(view.az), sz = Math.sin(view.az);
    var ce = Math.cos(view.el), se = Math.sin(view.el);
    var s = 0.95 * view.zoom / r, sx = s * canvas.height / canvas.width, k = 0.5 / r;
    var A = [[sx * cz, -sx * sz, 0], [s * ce * sz, s * ce * cz, -s * se],
             [-k * se * sz, -k * se * cz, -k * ce]];
    var m = new Float32Array(16);
    for (var row = 0; row < 3; ++row) {
      var t = 0;
      for (var col = 0; col < 3; ++col) {
        m[col * 4 + row] = A[row][col];
        t -= A[row][col] * c[col];
      }
      m[12 + row] = t;
    }
    m[15] = 1;
    return {m: m, eye: [se * sz, se * cz, ce]};
  }
  function interact(canvas, view, draw) {
    var drag = null;
    canvas.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY]; });
    window.addEventListener('mouseup', function () { drag = null; });
    canvas.addEventListener('mousemove', function (e) {
      if (!drag) return;
      view.az += 0.01 * (e.clientX - drag[0]);
      view.el = Math.max(-3.1, Math.min(0.0, view.el + 0.01 * (e.clientY - drag[1])));
      drag = [e.clientX, e.clientY];
      draw();
    });
    canvas.addEventListener('wheel', function (e) {
      e.preventDefault();
      view.zoom = Math.max(0.2, Math.min(20, view.zoom * Math.exp(-0.001 * e.deltaY)));
      draw();
    }, {passive: false});
  }
  return {decode: decode, program: program, bounds: bounds, camera: camera, interact: interact};
})();
)js";

}  // namespace

const char* WebGlLibraryScript() { return kLibrary; }

std::string FloatBytes(const std::vector<float>& v) {
  std::string bytes(v.size() * 4, '\0');
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::uint32_t u = std::bit_cast<std::uint32_t>(v[i]);
    for (int b = 0; b < 4; ++b) bytes[4 * i + b] = static_cast<char>((u >> (8 * b)) & 0xff);
  }
  return bytes;
}

std::string ScriptSafeJson(std::string json) {
  for (std::size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at)) {
    json.replace(at, 2, "<\\/");
  }
  return json;
}

}  // namespace atc::reports::internal
