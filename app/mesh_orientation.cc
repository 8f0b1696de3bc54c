#include "mesh_orientation.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <queue>
#include <unordered_map>

namespace atc::app {

OrientationReport CheckOrientation(const geometry::TriangleMesh& mesh) {
  OrientationReport report;
  // Weld by exact position: STL stores corners per facet.
  std::map<std::array<double, 3>, std::int32_t> weld;
  std::vector<std::int32_t> remap(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    remap[i] = weld.emplace(std::array<double, 3>{v.x(), v.y(), v.z()},
                            static_cast<std::int32_t>(weld.size()))
                   .first->second;
  }
  // Undirected edge -> (face, runs from the lower to the higher vertex).
  struct Use {
    std::size_t face;
    bool forward;
  };
  std::unordered_map<std::uint64_t, std::vector<Use>> edges;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const std::array<std::int32_t, 3> w{remap[mesh.faces[f][0]], remap[mesh.faces[f][1]],
                                        remap[mesh.faces[f][2]]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;  // No orientation.
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = w[k], b = w[(k + 1) % 3];
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
                                static_cast<std::uint32_t>(std::max(a, b));
      edges[key].push_back({f, a < b});
    }
  }
  // Neighbours across manifold edges, with whether the pair agrees.
  std::vector<std::vector<std::pair<std::size_t, bool>>> next(mesh.faces.size());
  for (const auto& [key, uses] : edges) {
    if (uses.size() != 2) continue;  // Open or non-manifold: AnalyzeMesh counts those.
    const bool agree = uses[0].forward != uses[1].forward;
    if (!agree) ++report.inconsistent_edges;
    next[uses[0].face].push_back({uses[1].face, agree});
    next[uses[1].face].push_back({uses[0].face, agree});
  }
  // Two-colour each edge-connected patch: class 1 is reversed against class 0.
  std::vector<int> side(mesh.faces.size(), -1);
  for (std::size_t seed = 0; seed < mesh.faces.size(); ++seed) {
    if (side[seed] >= 0) continue;
    std::vector<std::size_t> members[2];
    bool orientable = true;
    std::queue<std::size_t> todo;
    side[seed] = 0;
    todo.push(seed);
    while (!todo.empty()) {
      const std::size_t f = todo.front();
      todo.pop();
      members[side[f]].push_back(f);
      for (const auto& [g, agree] : next[f]) {
        const int want = agree ? side[f] : 1 - side[f];
        if (side[g] < 0) {
          side[g] = want;
          todo.push(g);
        } else if (side[g] != want) {
          orientable = false;
        }
      }
    }
    if (!orientable) {
      ++report.non_orientable_patches;
      continue;
    }
    const auto& minority = members[1].size() <= members[0].size() ? members[1] : members[0];
    if (members[1].empty()) continue;
    report.reversed_triangles.insert(report.reversed_triangles.end(), minority.begin(),
                                     minority.end());
  }
  std::sort(report.reversed_triangles.begin(), report.reversed_triangles.end());
  return report;
}

}  // namespace atc::app
