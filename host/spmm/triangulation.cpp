// Slot triangulation, grid and hemicube tables (see triangulation.h).
#define SPMM_REAL double
#include "spmm/triangulation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <string>

#include "scene/scene.h"
#include "spmm/slots.h"

namespace spmmrt::spmm {

namespace {

[[noreturn]] void fail(const char* what, const std::string& msg) {
  throw InputError(std::string(what) + ": " + msg);
}

// In-circle determinant for counter-clockwise (a, b, c): > 0 when d is strictly inside.
double incircle(P2 a, P2 b, P2 c, P2 d) {
  double adx = a.x - d.x, ady = a.y - d.y;
  double bdx = b.x - d.x, bdy = b.y - d.y;
  double cdx = c.x - d.x, cdy = c.y - d.y;
  double ad = adx * adx + ady * ady, bd = bdx * bdx + bdy * bdy, cd = cdx * cdx + cdy * cdy;
  return adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx);
}

struct Tri {
  uint32_t v[3];
  bool alive;
};

// One Bowyer-Watson pass with a super-triangle `scale` times the point set's extent. Returns
// false when the result is not a triangulation of the convex hull (super-triangle too small).
bool bowyer_watson(const std::vector<P2>& pts, double scale, const char* what,
                   std::vector<std::array<uint32_t, 3>>& out) {
  const uint32_t n = uint32_t(pts.size());
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const P2& p : pts) {
    x0 = std::min(x0, p.x); y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x); y1 = std::max(y1, p.y);
  }
  double ext = std::max({x1 - x0, y1 - y0, 1e-12});
  double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1), m = ext * scale;
  std::vector<P2> P = pts;
  P.push_back({cx - 2 * m, cy - m});
  P.push_back({cx + 2 * m, cy - m});
  P.push_back({cx, cy + 2 * m});
  // Tolerance of the in-circle test, relative to the point set's scale (|det| ~ ext^4): a point
  // on a circumcircle within it counts as outside, which keeps cocircular sets consistent.
  const double eps = 1e-13 * ext * ext * ext * ext;
  std::vector<Tri> tris;
  tris.push_back({{n, n + 1, n + 2}, true});
  for (uint32_t i = 0; i < n; ++i) {
    const P2 p = P[i];
    std::map<std::pair<uint32_t, uint32_t>, int> edges;  // directed edges of the cavity
    for (Tri& t : tris) {
      if (!t.alive) continue;
      // The triangle containing p always joins the cavity (guards the tolerance near vertices).
      const P2 a = P[t.v[0]], b = P[t.v[1]], c = P[t.v[2]];
      bool contains = signed_area(a, b, p) >= 0 && signed_area(b, c, p) >= 0 && signed_area(c, a, p) >= 0;
      if (contains || incircle(a, b, c, p) > eps) {
        t.alive = false;
        for (int k = 0; k < 3; ++k) edges[{t.v[k], t.v[(k + 1) % 3]}]++;
      }
    }
    if (edges.empty()) fail(what, "slot " + std::to_string(i) + " lies in no circumcircle");
    for (const auto& [e, count] : edges) {
      if (edges.count({e.second, e.first})) continue;  // interior edge of the cavity
      Tri t{{e.first, e.second, i}, true};
      if (signed_area(P[t.v[0]], P[t.v[1]], P[t.v[2]]) <= 1e-14 * ext * ext)
        fail(what, "degenerate cavity while inserting slot " + std::to_string(i) +
                       " (nearly collinear or duplicate projected slots)");
      tris.push_back(t);
    }
    // Compact the dead triangles now and then (n is small: keep it simple).
    if (tris.size() > 4 * n + 16)
      tris.erase(std::remove_if(tris.begin(), tris.end(), [](const Tri& t) { return !t.alive; }), tris.end());
  }
  out.clear();
  for (const Tri& t : tris)
    if (t.alive && t.v[0] < n && t.v[1] < n && t.v[2] < n) out.push_back({t.v[0], t.v[1], t.v[2]});
  // Valid iff the union equals the convex hull: compare areas (the triangles do not overlap:
  // all are positively oriented and come from a Delaunay cavity construction).
  std::vector<P2> h = pts;  // Andrew's monotone chain hull area
  std::sort(h.begin(), h.end(), [](P2 a, P2 b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  std::vector<P2> hull(2 * h.size());
  size_t k = 0;
  for (size_t j = 0; j < h.size(); ++j) {
    while (k >= 2 && signed_area(hull[k - 2], hull[k - 1], h[j]) <= 0) --k;
    hull[k++] = h[j];
  }
  for (size_t j = h.size() - 1, t = k + 1; j > 0; --j) {
    while (k >= t && signed_area(hull[k - 2], hull[k - 1], h[j - 1]) <= 0) --k;
    hull[k++] = h[j - 1];
  }
  double hull_area = 0, area = 0;
  for (size_t j = 1; j + 2 < k; ++j) hull_area += signed_area(hull[0], hull[j], hull[j + 1]);
  for (const auto& t : out) area += signed_area(pts[t[0]], pts[t[1]], pts[t[2]]);
  return std::fabs(area - hull_area) <= 1e-9 * std::max(hull_area, 1e-30);
}

}  // namespace

double signed_area(P2 a, P2 b, P2 c) {
  return 0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

P2 project_direction(const std::array<float, 3>& d, Projection proj) {
  V2 p = spmm_project(v3(d[0], d[1], d[2]), uint32_t(proj));
  return {p.x, p.y};
}

Triangulation triangulate_slots(const std::vector<std::array<float, 3>>& slots, Projection proj,
                                const char* what) {
  if (slots.size() < 3) fail(what, "at least 3 slots are needed, got " + std::to_string(slots.size()));
  if (slots.size() > 65535) fail(what, "at most 65535 slots are supported");
  Triangulation T;
  T.projection = proj;
  for (size_t i = 0; i < slots.size(); ++i) {
    const auto& s = slots[i];
    if (!(std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2])) || s[2] < 0)
      fail(what, "slot " + std::to_string(i) + " is not a finite upper-hemisphere direction");
    T.points.push_back(project_direction(s, proj));
  }
  for (size_t i = 0; i < T.points.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (std::hypot(T.points[i].x - T.points[j].x, T.points[i].y - T.points[j].y) < 1e-7)
        fail(what, "slots " + std::to_string(j) + " and " + std::to_string(i) + " project to the same point");
  bool ok = false;
  for (double scale = 100; scale <= 1e7 && !ok; scale *= 100) ok = bowyer_watson(T.points, scale, what, T.tris);
  if (!ok) fail(what, "the triangulation does not cover the convex hull of the projected slots");
  // Boundary loop: directed edges used by one triangle only, chained counter-clockwise.
  std::map<uint32_t, uint32_t> next;
  std::map<std::pair<uint32_t, uint32_t>, int> dir;
  for (const auto& t : T.tris)
    for (int k = 0; k < 3; ++k) dir[{t[k], t[(k + 1) % 3]}]++;
  for (const auto& [e, c] : dir)
    if (!dir.count({e.second, e.first})) next[e.first] = e.second;
  if (next.empty()) fail(what, "triangulation has no boundary");
  uint32_t start = next.begin()->first, v = start;
  do {
    T.hull.push_back(v);
    auto it = next.find(v);
    if (it == next.end() || T.hull.size() > next.size()) fail(what, "triangulation boundary is not one loop");
    v = it->second;
  } while (v != start);
  if (T.hull.size() != next.size()) fail(what, "triangulation boundary is not one loop");
  return T;
}

SlotTables build_slot_tables(const Triangulation& T, uint32_t grid_n, uint32_t hemi_n) {
  if (grid_n < 1 || grid_n > 1024) throw InputError("slot grid: grid_n must be in [1, 1024]");
  if (hemi_n > 4096) throw InputError("slot grid: hemicube size must be at most 4096");
  if (hemi_n > 0 && T.tris.size() > 65535) throw InputError("slot grid: the hemicube needs < 65536 triangles");
  SlotTables out;
  DevSpmmDesc& d = out.desc;
  d.num_slots = uint32_t(T.points.size());
  d.projection = uint32_t(T.projection);
  d.num_tris = uint32_t(T.tris.size());
  d.tri_base = 0;
  // Equation 8 records: T = [v1 - v3, v2 - v3], lambda_{1,2} = T^-1 (r - v3).
  for (const auto& t : T.tris) {
    P2 a = T.points[t[0]], b = T.points[t[1]], c = T.points[t[2]];
    double m00 = a.x - c.x, m01 = b.x - c.x, m10 = a.y - c.y, m11 = b.y - c.y;
    double det = m00 * m11 - m01 * m10;
    double i00 = m11 / det, i01 = -m01 / det, i10 = -m10 / det, i11 = m00 / det;
    out.geom.push_back(make_float4(float(i00), float(i01), float(i10), float(i11)));
    out.geom.push_back(make_float4(float(c.x), float(c.y), float(t[0]), float(t[1])));
    out.geom.push_back(make_float4(float(t[2]), float(a.x), float(a.y), 0.f));
    out.geom.push_back(make_float4(float(b.x), float(b.y), 0.f, 0.f));
  }
  // Hull edges for the radial projection: centre = mean of the hull vertices (strictly inside).
  double cx = 0, cy = 0;
  for (uint32_t v : T.hull) { cx += T.points[v].x; cy += T.points[v].y; }
  cx /= double(T.hull.size());
  cy /= double(T.hull.size());
  d.hull_cx = float(cx);
  d.hull_cy = float(cy);
  d.hull_base = uint32_t(out.geom.size());
  d.num_hull = uint32_t(T.hull.size());
  for (size_t k = 0; k < T.hull.size(); ++k) {
    P2 a = T.points[T.hull[k]], b = T.points[T.hull[(k + 1) % T.hull.size()]];
    double nx = b.y - a.y, ny = -(b.x - a.x);  // outward for a counter-clockwise loop
    double den = nx * (a.x - double(d.hull_cx)) + ny * (a.y - double(d.hull_cy));
    out.geom.push_back(make_float4(float(nx / den), float(ny / den), 0.f, 0.f));
  }
  // The radius below which the kernel skips the loop over these edges (desc.h): from the float
  // records it reads, with a margin for the rounding of its test.
  double hmax2 = 0;
  for (size_t k = d.hull_base; k < out.geom.size(); ++k)
    hmax2 = std::max(hmax2, double(out.geom[k].x) * out.geom[k].x + double(out.geom[k].y) * out.geom[k].y);
  d.hull_inner_r2 = hmax2 > 0 ? float((1.0 - 1e-5) / hmax2) : 0.f;
  // Compact grid over a square around the hull (1% margin).
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (uint32_t v : T.hull) {
    x0 = std::min(x0, T.points[v].x); y0 = std::min(y0, T.points[v].y);
    x1 = std::max(x1, T.points[v].x); y1 = std::max(y1, T.points[v].y);
  }
  double side = std::max(x1 - x0, y1 - y0) * 1.02;
  double lox = 0.5 * (x0 + x1) - 0.5 * side, loy = 0.5 * (y0 + y1) - 0.5 * side;
  double cell = side / grid_n;
  d.grid_n = grid_n;
  d.grid_lo_x = float(lox);
  d.grid_lo_y = float(loy);
  d.grid_inv_cell = float(1.0 / cell);
  const double inv_cell = double(d.grid_inv_cell);
  const double lx = double(d.grid_lo_x), ly = double(d.grid_lo_y), cs = 1.0 / inv_cell;
  std::vector<std::vector<uint32_t>> cells(size_t(grid_n) * grid_n);
  const double margin = 1e-4 * cs;  // conservative: points a few ulps outside still find theirs
  for (uint32_t ti = 0; ti < T.tris.size(); ++ti) {
    P2 v[3] = {T.points[T.tris[ti][0]], T.points[T.tris[ti][1]], T.points[T.tris[ti][2]]};
    double bx0 = std::min({v[0].x, v[1].x, v[2].x}), bx1 = std::max({v[0].x, v[1].x, v[2].x});
    double by0 = std::min({v[0].y, v[1].y, v[2].y}), by1 = std::max({v[0].y, v[1].y, v[2].y});
    int ix0 = std::max(0, int(std::floor((bx0 - margin - lx) * inv_cell)));
    int ix1 = std::min(int(grid_n) - 1, int(std::floor((bx1 + margin - lx) * inv_cell)));
    int iy0 = std::max(0, int(std::floor((by0 - margin - ly) * inv_cell)));
    int iy1 = std::min(int(grid_n) - 1, int(std::floor((by1 + margin - ly) * inv_cell)));
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) {
        // Separating-axis test of the triangle against the (enlarged) cell: the bounding
        // boxes overlap already; test the three edge normals.
        double cx0 = lx + ix * cs - margin, cx1 = lx + (ix + 1) * cs + margin;
        double cy0 = ly + iy * cs - margin, cy1 = ly + (iy + 1) * cs + margin;
        bool separated = false;
        for (int e = 0; e < 3 && !separated; ++e) {
          P2 a = v[e], b = v[(e + 1) % 3];
          double nx = b.y - a.y, ny = -(b.x - a.x);  // outward (counter-clockwise triangle)
          double lim = nx * a.x + ny * a.y;
          double mn = std::min({nx * cx0 + ny * cy0, nx * cx1 + ny * cy0, nx * cx0 + ny * cy1, nx * cx1 + ny * cy1});
          if (mn > lim) separated = true;
        }
        if (!separated) cells[size_t(iy) * grid_n + ix].push_back(ti);
      }
  }
  d.grid_base = 0;
  uint32_t off = 0;
  for (const auto& c : cells) { out.grid.push_back(off); off += uint32_t(c.size()); }
  out.grid.push_back(off);
  for (const auto& c : cells) out.grid.insert(out.grid.end(), c.begin(), c.end());
  // Hemicube: exact grid weights at each cell centre of [-1, 1]^2, through the very lookup the
  // device runs (slot_weights_grid, here in double).
  d.hemi_n = hemi_n;
  d.hemi_base = 0;
  if (hemi_n > 0) {
    SpmmTables tab{};
    tab.geom = out.geom.data();
    tab.grid = out.grid.data();
    out.hemi.resize(size_t(hemi_n) * hemi_n);
    for (uint32_t iy = 0; iy < hemi_n; ++iy)
      for (uint32_t ix = 0; ix < hemi_n; ++ix) {
        double px = -1 + (ix + 0.5) * 2.0 / hemi_n, py = -1 + (iy + 0.5) * 2.0 / hemi_n;
        double r = std::min(std::hypot(px, py), 1.0), phi = std::atan2(py, px);
        double sint = (T.projection == Projection::Orthographic) ? r : std::sin(r * M_PI / 2);
        double cost = (T.projection == Projection::Orthographic) ? std::sqrt(std::max(0.0, 1 - r * r))
                                                                 : std::cos(r * M_PI / 2);
        V3 dir = v3(sint * std::cos(phi), sint * std::sin(phi), cost);
        uint ids[3];
        real w[3];
        slot_weights_grid(tab, &d, dir, ids, w);
        // Triangle containing the (hull-clamped) centre: the largest min(lambda) over all.
        V2 pc = spmm_clamp_to_hull(tab, &d, spmm_project(dir, d.projection));
        uint32_t best_t = 0;
        real best = -1e300;
        for (uint32_t ti = 0; ti < d.num_tris; ++ti) {
          real l[3];
          uint id[3];
          real mn = spmm_tri_bary(tab, 4 * ti, pc, l, id);
          if (mn > best) { best = mn; best_t = ti; }
        }
        float w0 = float(w[0]), w1 = float(w[1]);
        out.hemi[size_t(iy) * hemi_n + ix] =
            make_uint4(ids[0] | (ids[1] << 16), ids[2] | (best_t << 16), m_as_uint(w0), m_as_uint(w1));
      }
  }
  return out;
}

}  // namespace spmmrt::spmm
