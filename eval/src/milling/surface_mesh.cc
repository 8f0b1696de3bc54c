#include "atc/eval/milling/surface_mesh.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <unordered_map>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

namespace atc::eval {
namespace {

template <typename T>
void AppendLittleEndian(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out->append(bytes, sizeof(T));
}

// The padded sample lattice and its field, built slice by slice.
class Lattice {
 public:
  Lattice(const DexelBlock& block, int stride) {
    const double h = block.resolution();
    step_ = stride * h;
    const Eigen::Vector3d& size = block.options().size;
    const int nxs = (block.nx() + stride - 1) / stride;
    const int nys = (block.ny() + stride - 1) / stride;
    const int nzs = std::max(1, static_cast<int>(std::ceil(size.z() / step_ - 1e-9)));
    nx_ = nxs + 2;
    ny_ = nys + 2;
    nz_ = nzs + 2;
    cols_x_.resize(nx_);
    cols_y_.resize(ny_);
    xs_.resize(nx_);
    ys_.resize(ny_);
    zs_.resize(nz_);
    for (int a = 1; a <= nxs; ++a) {
      cols_x_[a] = std::min((a - 1) * stride + stride / 2, block.nx() - 1);
      xs_[a] = (cols_x_[a] + 0.5) * h;
    }
    for (int b = 1; b <= nys; ++b) {
      cols_y_[b] = std::min((b - 1) * stride + stride / 2, block.ny() - 1);
      ys_[b] = (cols_y_[b] + 0.5) * h;
    }
    xs_[0] = xs_[1] - step_;
    xs_[nx_ - 1] = xs_[nx_ - 2] + step_;
    ys_[0] = ys_[1] - step_;
    ys_[ny_ - 1] = ys_[ny_ - 2] + step_;
    // Fractions of the pad step at which the block faces lie.
    t_x_lo_ = std::clamp(xs_[1] / step_, 1e-3, 1.0);
    t_x_hi_ = std::clamp((size.x() - xs_[nx_ - 2]) / step_, 1e-3, 1.0);
    t_y_lo_ = std::clamp(ys_[1] / step_, 1e-3, 1.0);
    t_y_hi_ = std::clamp((size.y() - ys_[ny_ - 2]) / step_, 1e-3, 1.0);
    for (int k = 0; k < nz_; ++k) zs_[k] = (k - 0.5) * step_;
    // Cache the sampled columns' intervals.
    const int kk = block.options().max_intervals;
    counts_.assign(static_cast<std::size_t>(nxs) * nys, 0);
    z_.assign(static_cast<std::size_t>(nxs) * nys * kk * 2, 0.0f);
    for (int b = 1; b <= nys; ++b) {
      for (int a = 1; a <= nxs; ++a) {
        const std::size_t c = static_cast<std::size_t>(b - 1) * nxs + (a - 1);
        counts_[c] = block.ColumnIntervals(cols_x_[a], cols_y_[b], &z_[c * kk * 2]);
      }
    }
    nxs_ = nxs;
    kk_ = kk;
  }

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }
  Eigen::Vector3d Position(int a, int b, int k) const { return {xs_[a], ys_[b], zs_[k]}; }

  // Field of slice k into out (nx * ny).
  void Slice(int k, std::vector<float>* out) const {
    out->assign(static_cast<std::size_t>(nx_) * ny_, static_cast<float>(step_));
    const double z = zs_[k];
    const double clamp = 2.0 * step_;
    for (int b = 1; b < ny_ - 1; ++b) {
      for (int a = 1; a < nx_ - 1; ++a) {
        const std::size_t c = static_cast<std::size_t>(b - 1) * nxs_ + (a - 1);
        const float* iv = &z_[c * kk_ * 2];
        bool inside = false;
        double dist = clamp;
        for (int m = 0; m < counts_[c]; ++m) {
          const double lo = iv[2 * m];
          const double hi = iv[2 * m + 1];
          if (z >= lo && z <= hi) inside = true;
          dist = std::min({dist, std::abs(z - lo), std::abs(z - hi)});
        }
        (*out)[Index(a, b)] = static_cast<float>(inside ? -dist : dist);
      }
    }
    // Side pads: air, valued so that the crossing lands on the block face.
    const auto pad = [&](float inner, double t) {
      return inner < 0.0f ? static_cast<float>(-inner * (1.0 / t - 1.0))
                          : static_cast<float>(step_);
    };
    for (int b = 1; b < ny_ - 1; ++b) {
      (*out)[Index(0, b)] = pad((*out)[Index(1, b)], t_x_lo_);
      (*out)[Index(nx_ - 1, b)] = pad((*out)[Index(nx_ - 2, b)], t_x_hi_);
    }
    for (int a = 1; a < nx_ - 1; ++a) {
      (*out)[Index(a, 0)] = pad((*out)[Index(a, 1)], t_y_lo_);
      (*out)[Index(a, ny_ - 1)] = pad((*out)[Index(a, ny_ - 2)], t_y_hi_);
    }
  }

  std::size_t Index(int a, int b) const { return static_cast<std::size_t>(b) * nx_ + a; }

 private:
  double step_{0.0};
  int nx_{0}, ny_{0}, nz_{0}, nxs_{0}, kk_{0};
  std::vector<int> cols_x_, cols_y_;
  std::vector<double> xs_, ys_, zs_;
  double t_x_lo_{1.0}, t_x_hi_{1.0}, t_y_lo_{1.0}, t_y_hi_{1.0};
  std::vector<int> counts_;
  std::vector<float> z_;
};

// The vertex of cell (a, b) of slab k (the mean of its edge crossings), in
// the block frame B; false when the surface does not cross the cell.
bool CellVertex(const Lattice& lat, const std::vector<float>& f_lo, const std::vector<float>& f_hi,
                int a, int b, int k, Eigen::Vector3d* v_B) {
  float f[8];
  Eigen::Vector3d p[8];
  int inside = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const int da = corner & 1;
    const int db = (corner >> 1) & 1;
    const int dk = (corner >> 2) & 1;
    const std::vector<float>& slice = dk ? f_hi : f_lo;
    f[corner] = slice[lat.Index(a + da, b + db)];
    p[corner] = lat.Position(a + da, b + db, k + dk);
    inside += f[corner] < 0.0f ? 1 : 0;
  }
  if (inside == 0 || inside == 8) return false;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int crossings = 0;
  for (int e0 = 0; e0 < 8; ++e0) {
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (e0 & bit) continue;
      const int e1 = e0 | bit;
      if ((f[e0] < 0.0f) == (f[e1] < 0.0f)) continue;
      const double t = static_cast<double>(f[e0]) / (static_cast<double>(f[e0]) - f[e1]);
      sum += p[e0] + t * (p[e1] - p[e0]);
      ++crossings;
    }
  }
  *v_B = sum / crossings;
  return true;
}

}  // namespace

void SurfaceMeshOptions::Validate() const {
  ATC_THROW_UNLESS(stride >= 1 && stride <= 1000,
                   "SurfaceMeshOptions.stride = " << stride << ": must be in [1, 1000]");
}

SurfaceMesh ExtractSurfaceMesh(const DexelBlock& block, const SurfaceMeshOptions& options) {
  options.Validate();
  const Lattice lat(block, options.stride);
  const int nx = lat.nx();
  const int ny = lat.ny();
  const int nz = lat.nz();
  const geometry::RigidTransform& X_KB = block.options().X_KB;
  SurfaceMesh mesh;
  // Field of the two slices bounding the current slab of cells, and the
  // vertex index of each cell in the previous and current slab (-1: none).
  std::vector<float> f_lo;
  std::vector<float> f_hi;
  const std::size_t cells = static_cast<std::size_t>(nx - 1) * (ny - 1);
  std::vector<std::int32_t> v_prev(cells, -1);
  std::vector<std::int32_t> v_cur(cells, -1);
  const auto cell = [&](int a, int b) { return static_cast<std::size_t>(b) * (nx - 1) + a; };
  const auto emit = [&](std::int32_t q0, std::int32_t q1, std::int32_t q2, std::int32_t q3,
                        bool inside_first) {
    if (q0 < 0 || q1 < 0 || q2 < 0 || q3 < 0) return;  // cannot happen for a sign change
    if (inside_first) {
      mesh.triangles.push_back({q0, q1, q2});
      mesh.triangles.push_back({q0, q2, q3});
    } else {
      mesh.triangles.push_back({q0, q2, q1});
      mesh.triangles.push_back({q0, q3, q2});
    }
  };
  lat.Slice(0, &f_hi);
  for (int k = 0; k + 1 < nz; ++k) {
    std::swap(f_lo, f_hi);
    lat.Slice(k + 1, &f_hi);
    std::swap(v_prev, v_cur);
    std::fill(v_cur.begin(), v_cur.end(), -1);
    // Cell vertices of slab k: mean of the edge crossings.
    for (int b = 0; b + 1 < ny; ++b) {
      for (int a = 0; a + 1 < nx; ++a) {
        Eigen::Vector3d v_B;
        if (!CellVertex(lat, f_lo, f_hi, a, b, k, &v_B)) continue;
        v_cur[cell(a, b)] = static_cast<std::int32_t>(mesh.vertices_K.size());
        mesh.vertices_K.push_back((X_KB * v_B).cast<float>());
      }
    }
    // z-edges between slices k and k + 1 (cells of slab k around them).
    for (int b = 1; b + 1 < ny; ++b) {
      for (int a = 1; a + 1 < nx; ++a) {
        const bool in0 = f_lo[lat.Index(a, b)] < 0.0f;
        const bool in1 = f_hi[lat.Index(a, b)] < 0.0f;
        if (in0 == in1) continue;
        emit(v_cur[cell(a - 1, b - 1)], v_cur[cell(a, b - 1)], v_cur[cell(a, b)],
             v_cur[cell(a - 1, b)], in0);
      }
    }
    if (k == 0) continue;
    // x- and y-edges in slice k (cells of slabs k - 1 and k around them).
    for (int b = 1; b + 1 < ny; ++b) {
      for (int a = 0; a + 1 < nx; ++a) {
        const bool in0 = f_lo[lat.Index(a, b)] < 0.0f;
        const bool in1 = f_lo[lat.Index(a + 1, b)] < 0.0f;
        if (in0 == in1) continue;
        // Around +x: (y, z) offsets (-1,-1), (0,-1), (0,0), (-1,0).
        emit(v_prev[cell(a, b - 1)], v_prev[cell(a, b)], v_cur[cell(a, b)], v_cur[cell(a, b - 1)],
             in0);
      }
    }
    for (int b = 0; b + 1 < ny; ++b) {
      for (int a = 1; a + 1 < nx; ++a) {
        const bool in0 = f_lo[lat.Index(a, b)] < 0.0f;
        const bool in1 = f_lo[lat.Index(a, b + 1)] < 0.0f;
        if (in0 == in1) continue;
        // Around +y: (z, x) offsets (-1,-1), (0,-1), (0,0), (-1,0).
        emit(v_prev[cell(a - 1, b)], v_cur[cell(a - 1, b)], v_cur[cell(a, b)], v_prev[cell(a, b)],
             in0);
      }
    }
  }
  return mesh;
}

double SurfaceMesh::Volume() const {
  double six_v = 0.0;
  for (const auto& t : triangles) {
    const Eigen::Vector3d a = vertices_K[t[0]].cast<double>();
    const Eigen::Vector3d b = vertices_K[t[1]].cast<double>();
    const Eigen::Vector3d c = vertices_K[t[2]].cast<double>();
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

bool SurfaceMesh::IsClosed() const {
  std::unordered_map<std::uint64_t, int> balance;
  balance.reserve(triangles.size() * 3);
  for (const auto& t : triangles) {
    for (int e = 0; e < 3; ++e) {
      const auto u = static_cast<std::uint32_t>(t[e]);
      const auto v = static_cast<std::uint32_t>(t[(e + 1) % 3]);
      const std::uint64_t key = u < v ? (std::uint64_t{u} << 32 | v) : (std::uint64_t{v} << 32 | u);
      balance[key] += u < v ? 1 : -1;
    }
  }
  return std::all_of(balance.begin(), balance.end(), [](const auto& kv) { return kv.second == 0; });
}

void WritePly(const SurfaceMesh& mesh, const std::filesystem::path& path) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment atc milled block, frame K, mm\n";
  out += "element vertex " + std::to_string(mesh.vertices_K.size()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + mesh.vertices_K.size() * 12 + mesh.triangles.size() * 13);
  for (const Eigen::Vector3f& v : mesh.vertices_K) {
    for (int a = 0; a < 3; ++a) AppendLittleEndian(&out, v[a]);
  }
  for (const auto& t : mesh.triangles) {
    out.push_back(static_cast<char>(3));
    for (int e = 0; e < 3; ++e) AppendLittleEndian(&out, t[e]);
  }
  WriteFileAtomically(path, out);
}

void WriteStl(const SurfaceMesh& mesh, const std::filesystem::path& path) {
  std::string out(80, ' ');
  const std::string title = "atc milled block, frame K, mm";
  std::copy(title.begin(), title.end(), out.begin());
  ATC_THROW_UNLESS(mesh.triangles.size() < 0xffffffffu, path.string()
                                                            << ": " << mesh.triangles.size()
                                                            << " triangles exceed STL's limit");
  AppendLittleEndian(&out, static_cast<std::uint32_t>(mesh.triangles.size()));
  out.reserve(out.size() + mesh.triangles.size() * 50);
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices_K[t[0]];
    const Eigen::Vector3f& b = mesh.vertices_K[t[1]];
    const Eigen::Vector3f& c = mesh.vertices_K[t[2]];
    Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    if (len > 0.0f) n /= len;
    for (int k = 0; k < 3; ++k) AppendLittleEndian(&out, n[k]);
    for (const Eigen::Vector3f* v : {&a, &b, &c}) {
      for (int k = 0; k < 3; ++k) AppendLittleEndian(&out, (*v)[k]);
    }
    AppendLittleEndian(&out, std::uint16_t{0});
  }
  WriteFileAtomically(path, out);
}

}  // namespace atc::eval
