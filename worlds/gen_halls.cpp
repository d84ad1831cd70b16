// The `halls` family: corridors on a coarse lattice (bends, T and X
// junctions), rooms at some nodes entered through doorways, rasterised on a
// 0.25 m grid whose free/solid boundary becomes the walls (docs/worlds.md).

#include <algorithm>
#include <stdexcept>

#include "worlds/gen_common.h"
#include "worlds/gen_family.h"

namespace wallflow::worlds::gen {
namespace {

constexpr double kCell_m = 0.25;
constexpr double kSpacing_m = 12.0;  ///< Between lattice nodes.
constexpr int kNodesX = 4, kNodesY = 3;
constexpr double kMargin_m = 7.0;

/// Free (1) / solid (0) cells; cell (i, j) spans [x0 + i c, x0 + (i + 1) c] x ...
struct Grid {
  int nx = 0, ny = 0;
  double x0 = 0.0, y0 = 0.0;
  std::vector<std::uint8_t> free;
  bool Free(int i, int j) const {
    return i >= 0 && j >= 0 && i < nx && j < ny && free[static_cast<std::size_t>(j) * nx + i];
  }
  /// Sets cells whose centres lie in [xa, xb] x [ya, yb] to v.
  void Fill(double xa, double xb, double ya, double yb, std::uint8_t v) {
    for (int j = 0; j < ny; ++j) {
      const double y = y0 + (j + 0.5) * kCell_m;
      if (y < ya || y > yb) continue;
      for (int i = 0; i < nx; ++i) {
        const double x = x0 + (i + 0.5) * kCell_m;
        if (x >= xa && x <= xb) free[static_cast<std::size_t>(j) * nx + i] = v;
      }
    }
  }
};

struct Edge {
  int a, b;        ///< Node indices (x + kNodesX y).
  double width_m;  ///< Corridor width.
};

Eigen::Vector2d NodePos(int n) { return {kSpacing_m * (n % kNodesX), kSpacing_m * (n / kNodesX)}; }

/// A self-avoiding walk of 4-7 edges and 1-2 branches off it (junctions).
std::vector<Edge> DrawCorridors(GenRng& rng) {
  std::vector<int> visited;
  std::vector<Edge> edges;
  const auto neighbours = [](int n) {
    std::vector<int> out;
    const int x = n % kNodesX, y = n / kNodesX;
    if (x > 0) out.push_back(n - 1);
    if (x + 1 < kNodesX) out.push_back(n + 1);
    if (y > 0) out.push_back(n - kNodesX);
    if (y + 1 < kNodesY) out.push_back(n + kNodesX);
    return out;
  };
  const auto grow = [&](int from) {
    std::vector<int> options;
    for (int m : neighbours(from)) {
      if (std::find(visited.begin(), visited.end(), m) == visited.end()) options.push_back(m);
    }
    if (options.empty()) return -1;
    const int to =
        options[static_cast<std::size_t>(rng.Int(0, static_cast<int>(options.size()) - 1))];
    edges.push_back({from, to, 0.5 * rng.Int(5, 8)});
    visited.push_back(to);
    return to;
  };
  int at = rng.Int(0, kNodesX * kNodesY - 1);
  visited.push_back(at);
  for (int k = rng.Int(4, 7); k > 0 && at >= 0; --k) at = grow(at);
  for (int b = rng.Int(1, 2); b > 0; --b) {
    for (int tries = 0; tries < 20; ++tries) {
      const int from =
          visited[static_cast<std::size_t>(rng.Int(0, static_cast<int>(visited.size()) - 1))];
      if (grow(from) >= 0) break;
    }
  }
  return edges;
}

Grid Rasterise(GenRng& rng, const std::vector<Edge>& edges) {
  Grid g;
  g.x0 = -kMargin_m;
  g.y0 = -kMargin_m;
  g.nx = static_cast<int>(((kNodesX - 1) * kSpacing_m + 2 * kMargin_m) / kCell_m);
  g.ny = static_cast<int>(((kNodesY - 1) * kSpacing_m + 2 * kMargin_m) / kCell_m);
  g.free.assign(static_cast<std::size_t>(g.nx) * g.ny, 0);
  for (const Edge& e : edges) {
    const Eigen::Vector2d p = NodePos(e.a), q = NodePos(e.b);
    const double h = 0.5 * e.width_m;
    g.Fill(std::min(p.x(), q.x()) - h, std::max(p.x(), q.x()) + h, std::min(p.y(), q.y()) - h,
           std::max(p.y(), q.y()) + h, 1);
  }
  // Rooms at 1-2 nodes of the corridors: a rectangle with a 0.25 m wall ring,
  // open only in a doorway (2.5 m up to the corridor's width) where a corridor enters.
  std::vector<int> nodes;
  for (const Edge& e : edges) {
    for (int n : {e.a, e.b}) {
      if (std::find(nodes.begin(), nodes.end(), n) == nodes.end()) nodes.push_back(n);
    }
  }
  for (int r = rng.Int(1, 2); r > 0; --r) {
    const int n = nodes[static_cast<std::size_t>(rng.Int(0, static_cast<int>(nodes.size()) - 1))];
    const Eigen::Vector2d c = NodePos(n);
    const double hx = 0.5 * rng.Int(7, 10), hy = 0.5 * rng.Int(7, 10);
    g.Fill(c.x() - hx, c.x() + hx, c.y() - hy, c.y() + hy, 1);
    // The ring: the outermost cells of the rectangle, outside it stays as it was.
    g.Fill(c.x() - hx, c.x() - hx + kCell_m, c.y() - hy, c.y() + hy, 0);
    g.Fill(c.x() + hx - kCell_m, c.x() + hx, c.y() - hy, c.y() + hy, 0);
    g.Fill(c.x() - hx, c.x() + hx, c.y() - hy, c.y() - hy + kCell_m, 0);
    g.Fill(c.x() - hx, c.x() + hx, c.y() + hy - kCell_m, c.y() + hy, 0);
    for (const Edge& e : edges) {
      if (e.a != n && e.b != n) continue;
      const Eigen::Vector2d d = NodePos(e.a == n ? e.b : e.a) - c;
      const double half_door = 0.5 * 0.5 * rng.Int(5, static_cast<int>(2 * e.width_m));
      if (d.y() == 0.0) {  // corridor along x: door in the east or west ring
        const double x = d.x() > 0 ? c.x() + hx - kCell_m : c.x() - hx;
        g.Fill(x, x + kCell_m, c.y() - half_door, c.y() + half_door, 1);
      } else {
        const double y = d.y() > 0 ? c.y() + hy - kCell_m : c.y() - hy;
        g.Fill(c.x() - half_door, c.x() + half_door, y, y + kCell_m, 1);
      }
    }
  }
  return g;
}

/// Maximal straight runs of the free/solid boundary, each with the free side
/// on its left.
std::vector<Seg> Boundary(const Grid& g) {
  std::vector<Seg> out;
  const auto X = [&](int i) { return g.x0 + i * kCell_m; };
  const auto Y = [&](int j) { return g.y0 + j * kCell_m; };
  for (int j = 0; j <= g.ny; ++j) {  // horizontal lines y = Y(j)
    int run = 0, start = 0;          // run: +1 free above, -1 free below
    for (int i = 0; i <= g.nx; ++i) {
      const bool above = i < g.nx && g.Free(i, j), below = i < g.nx && g.Free(i, j - 1);
      const int kind = above == below ? 0 : above ? 1 : -1;
      if (kind != run) {
        if (run == 1) out.push_back({{X(start), Y(j)}, {X(i), Y(j)}});
        if (run == -1) out.push_back({{X(i), Y(j)}, {X(start), Y(j)}});
        run = kind;
        start = i;
      }
    }
  }
  for (int i = 0; i <= g.nx; ++i) {  // vertical lines x = X(i)
    int run = 0, start = 0;          // +1 free to the east, -1 to the west
    for (int j = 0; j <= g.ny; ++j) {
      const bool east = j < g.ny && g.Free(i, j), west = j < g.ny && g.Free(i - 1, j);
      const int kind = east == west ? 0 : east ? 1 : -1;
      if (kind != run) {
        if (run == 1) out.push_back({{X(i), Y(j)}, {X(i), Y(start)}});
        if (run == -1) out.push_back({{X(i), Y(start)}, {X(i), Y(j)}});
        run = kind;
        start = j;
      }
    }
  }
  return out;
}

}  // namespace

World Halls(std::uint32_t seed, const std::string& name) {
  GenRng rng(0x68616C6C73ULL ^ (static_cast<std::uint64_t>(seed) << 20));
  const std::vector<Edge> edges = DrawCorridors(rng);
  const std::vector<Seg> walls = Boundary(Rasterise(rng, edges));
  World w;
  w.name = name;
  for (std::size_t i = 0; i < walls.size(); ++i) {
    AddTexturedWall(w, rng, "wall" + std::to_string(i), walls[i].a, walls[i].b, 0.0, kWallHeight_m,
                    0.25);
  }
  if (StartBesideLongestClearWall(walls, walls, &w.start)) return w;
  throw std::runtime_error(name + ": no start pose found (generator bug)");
}

}  // namespace wallflow::worlds::gen
