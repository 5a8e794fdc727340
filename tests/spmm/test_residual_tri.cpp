// Slot triangulation, grid and hemicube lookups (host/spmm/triangulation.cpp, kernels/spmm/slots.h).
// Oracles: brute-force Delaunay (all empty-circumcircle triples), closed-form hull areas, exact
// linear reproduction, brute-force barycentric search with an explicit ray/hull intersection.
#define SPMM_REAL double
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>

#include "scene/scene.h"
#include "spmm/material.h"
#include "spmm/slots.h"
#include "spmm/triangulation.h"

namespace oracle {  // test_residual_oracle.cpp
using namespace spmmrt::spmm;
std::vector<std::array<float, 3>> bonn_slots_local();
P2 project(const std::array<double, 3>& d, Projection p);
std::map<uint32_t, double> slot_weights(const Triangulation& T, const std::array<double, 3>& dir);
}  // namespace oracle

using namespace spmmrt::spmm;
using Dir = std::array<double, 3>;

namespace {

const double kDeg = M_PI / 180;

Dir sph(double theta_deg, double phi_deg) {
  double t = theta_deg * kDeg, p = phi_deg * kDeg;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

struct Lookup {
  SlotTables st;
  SpmmTables tab{};
  explicit Lookup(const Triangulation& T, uint32_t grid_n = 18, uint32_t hemi_n = 0)
      : st(build_slot_tables(T, grid_n, hemi_n)) {
    tab.geom = st.geom.data();
    tab.grid = st.grid.data();
    tab.hemi = st.hemi.data();
  }
  std::map<uint32_t, double> weights(const Dir& d, bool hemi = false) const {
    uint ids[3];
    real w[3];
    if (hemi)
      slot_weights_hemicube(tab, &st.desc, v3(d[0], d[1], d[2]), ids, w);
    else
      slot_weights_grid(tab, &st.desc, v3(d[0], d[1], d[2]), ids, w);
    std::map<uint32_t, double> m;
    for (int k = 0; k < 3; ++k) m[ids[k]] += w[k];
    return m;
  }
};

double l1(const std::map<uint32_t, double>& a, const std::map<uint32_t, double>& b) {
  std::map<uint32_t, double> d = a;
  for (auto [k, v] : b) d[k] -= v;
  double s = 0;
  for (auto [k, v] : d) s += std::fabs(v);
  return s;
}

// Brute-force Delaunay oracle: all triples whose circumcircle is empty of the other points
// (unique triangulation: the result is exactly the Delaunay triangles).
std::set<std::array<uint32_t, 3>> brute_delaunay(const std::vector<P2>& P) {
  std::set<std::array<uint32_t, 3>> out;
  const uint32_t n = uint32_t(P.size());
  for (uint32_t i = 0; i < n; ++i)
    for (uint32_t j = i + 1; j < n; ++j)
      for (uint32_t k = j + 1; k < n; ++k) {
        P2 a = P[i], b = P[j], c = P[k];
        double d = 2 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
        if (std::fabs(d) < 1e-12) continue;
        double a2 = a.x * a.x + a.y * a.y, b2 = b.x * b.x + b.y * b.y, c2 = c.x * c.x + c.y * c.y;
        double ux = (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d;
        double uy = (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d;
        double r = std::hypot(a.x - ux, a.y - uy);
        bool empty = true;
        for (uint32_t q = 0; q < n && empty; ++q)
          if (q != i && q != j && q != k && std::hypot(P[q].x - ux, P[q].y - uy) < r - 1e-9) empty = false;
        if (empty) out.insert({i, j, k});
      }
  return out;
}

double min_angle_deg(const Triangulation& T) {
  double mn = 180;
  for (const auto& t : T.tris)
    for (int k = 0; k < 3; ++k) {
      P2 a = T.points[t[k]], b = T.points[t[(k + 1) % 3]], c = T.points[t[(k + 2) % 3]];
      double ux = b.x - a.x, uy = b.y - a.y, vx = c.x - a.x, vy = c.y - a.y;
      mn = std::min(mn, std::acos((ux * vx + uy * vy) / (std::hypot(ux, uy) * std::hypot(vx, vy))) / kDeg);
    }
  return mn;
}

class BonnTri : public ::testing::TestWithParam<Projection> {};

}  // namespace

TEST(SlotTriangulation, LocalBonnListMatchesLibrary) {
  auto a = oracle::bonn_slots_local(), b = bonn_slots();
  ASSERT_EQ(a.size(), 81u);
  ASSERT_EQ(b.size(), 81u);
  for (size_t i = 0; i < 81; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[i][k], b[i][k], 1e-6);
}

TEST_P(BonnTri, CountAreaDelaunayAngles) {
  const Projection proj = GetParam();
  Triangulation T = triangulate_slots(oracle::bonn_slots_local(), proj);
  EXPECT_EQ(T.tris.size(), 136u);  // 2n - h - 2 with n = 81, h = 24
  EXPECT_EQ(T.hull.size(), 24u);
  std::set<uint32_t> used;
  double area = 0;
  for (const auto& t : T.tris) {
    double a = signed_area(T.points[t[0]], T.points[t[1]], T.points[t[2]]);
    EXPECT_GT(a, 0);
    area += a;
    used.insert(t.begin(), t.end());
  }
  EXPECT_EQ(used.size(), 81u);
  // Hull = regular 24-gon of circumradius R: area 12 R^2 sin(15 deg).
  double R = proj == Projection::Orthographic ? std::sin(75 * kDeg) : 75.0 / 90.0;
  double hull = 12 * R * R * std::sin(15 * kDeg);
  EXPECT_NEAR(area, hull, 2e-7);  // slots are float directions
  if (proj == Projection::Orthographic) {
    EXPECT_NEAR(area, 2.897777, 1e-6);
  }
  std::printf("[ measured ] projection %s: hull area %.6f, smallest angle %.2f deg\n",
              proj == Projection::Orthographic ? "orthographic" : "equidistant", area, min_angle_deg(T));
  EXPECT_NEAR(min_angle_deg(T), proj == Projection::Orthographic ? 22.5 : 40.2, 0.05);
  // Empty circumcircle for every triangle vs every slot (tolerance 1e-9 in radius).
  for (const auto& t : T.tris) {
    P2 a = T.points[t[0]], b = T.points[t[1]], c = T.points[t[2]];
    double d = 2 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
    double a2 = a.x * a.x + a.y * a.y, b2 = b.x * b.x + b.y * b.y, c2 = c.x * c.x + c.y * c.y;
    double ux = (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d;
    double uy = (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d;
    double r = std::hypot(a.x - ux, a.y - uy);
    for (const P2& q : T.points) EXPECT_GE(std::hypot(q.x - ux, q.y - uy), r - 1e-9);
  }
  // Same triangle set as the brute-force Delaunay oracle (the triangulation is unique).
  std::set<std::array<uint32_t, 3>> mine;
  for (auto t : T.tris) {
    std::sort(t.begin(), t.end());
    mine.insert(t);
  }
  EXPECT_EQ(mine, brute_delaunay(T.points));
}

INSTANTIATE_TEST_SUITE_P(Projections, BonnTri, ::testing::Values(Projection::Equidistant, Projection::Orthographic));

TEST(SlotTriangulation, CocircularSquareGridAndBadInput) {
  // A 5 x 5 lattice is maximally cocircular (every unit square has 4 cocircular corners):
  // still a valid triangulation: 2n - h - 2 = 32 triangles covering the square.
  std::vector<std::array<float, 3>> s;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      float x = 0.3f * (i - 2), y = 0.3f * (j - 2);
      s.push_back({x, y, std::sqrt(1 - x * x - y * y)});
    }
  Triangulation T = triangulate_slots(s, Projection::Orthographic);
  EXPECT_EQ(T.tris.size(), 32u);
  double area = 0;
  for (const auto& t : T.tris) area += signed_area(T.points[t[0]], T.points[t[1]], T.points[t[2]]);
  EXPECT_NEAR(area, 1.2 * 1.2, 1e-6);
  EXPECT_THROW(triangulate_slots({{0, 0, 1}, {0, 0, 1}, {1, 0, 0}}, Projection::Equidistant), spmmrt::InputError);
  EXPECT_THROW(triangulate_slots({{0, 0, 1}, {1, 0, 0}}, Projection::Equidistant), spmmrt::InputError);
  EXPECT_THROW(triangulate_slots({{0, 0, 1}, {1, 0, 0}, {0, 1, -0.5f}}, Projection::Equidistant), spmmrt::InputError);
}

TEST(SlotWeights, LinearReproductionSlotsAndEdges) {
  for (Projection proj : {Projection::Equidistant, Projection::Orthographic}) {
    Triangulation T = triangulate_slots(oracle::bonn_slots_local(), proj);
    Lookup L(T);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> U(0, 1);
    // f(p) = 0.3 + 1.7 x - 0.9 y is reproduced exactly inside the hull (float records: 1e-5).
    for (int i = 0; i < 20000; ++i) {
      Dir d = sph(73.2 * std::sqrt(U(rng)), 360 * U(rng));  // hull: >= 73.27 deg (orthographic)
      P2 p = oracle::project(d, proj);
      auto w = L.weights(d);
      double f = 0, s = 0;
      for (auto [id, x] : w) {
        EXPECT_GE(x, 0);
        s += x;
        f += x * (0.3 + 1.7 * T.points[id].x - 0.9 * T.points[id].y);
      }
      ASSERT_NEAR(s, 1, 1e-6);
      ASSERT_NEAR(f, 0.3 + 1.7 * p.x - 0.9 * p.y, 2e-5) << "theta/phi sample " << i;
    }
    // At a slot direction, all weight on that slot.
    auto slots = oracle::bonn_slots_local();
    for (uint32_t i = 0; i < slots.size(); ++i) {
      auto w = L.weights({slots[i][0], slots[i][1], slots[i][2]});
      EXPECT_NEAR(w[i], 1.0, 2e-5) << "slot " << i;
    }
    // On an interior edge both triangles give the same weights (records evaluated directly).
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> owner;
    int shared = 0;
    for (uint32_t ti = 0; ti < T.tris.size(); ++ti)
      for (int k = 0; k < 3; ++k) {
        uint32_t a = T.tris[ti][k], b = T.tris[ti][(k + 1) % 3];
        auto it = owner.find({b, a});
        if (it == owner.end()) { owner[{a, b}] = ti; continue; }
        ++shared;
        P2 pa = T.points[a], pb = T.points[b];
        for (double t : {0.25, 0.5, 0.8}) {
          V2 p = v2(pa.x + t * (pb.x - pa.x), pa.y + t * (pb.y - pa.y));
          std::map<uint32_t, double> w1, w2;
          real l[3];
          uint id[3];
          spmm_tri_bary(L.tab, 4 * ti, p, l, id);
          for (int q = 0; q < 3; ++q) w1[id[q]] += l[q];
          spmm_tri_bary(L.tab, 4 * it->second, p, l, id);
          for (int q = 0; q < 3; ++q) w2[id[q]] += l[q];
          EXPECT_LT(l1(w1, w2), 1e-5);
          EXPECT_NEAR(w1[a], 1 - t, 1e-5);
          EXPECT_NEAR(w1[b], t, 1e-5);
        }
      }
    EXPECT_EQ(shared, (3 * 136 - 24) / 2);
  }
}

TEST(SlotWeights, ContinuousAcrossHullUpToGrazing) {
  for (Projection proj : {Projection::Equidistant, Projection::Orthographic}) {
    Triangulation T = triangulate_slots(oracle::bonn_slots_local(), proj);
    Lookup L(T);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> U(0, 1);
    double max_step = 0;
    for (int r = 0; r < 200; ++r) {
      double phi = 360 * U(rng);
      auto prev = L.weights(sph(65, phi));
      for (double th = 65.0; th <= 90.0; th += 0.01) {
        auto w = L.weights(sph(th, phi));
        max_step = std::max(max_step, l1(prev, w));
        prev = w;
        int nonzero = 0;
        double s = 0;
        for (auto [id, x] : w) {
          EXPECT_GE(x, 0);
          EXPECT_LT(id, 81u);
          nonzero += x > 1e-6;
          s += x;
        }
        EXPECT_NEAR(s, 1, 1e-6);
        if (th > 75.001) {
          EXPECT_LE(nonzero, 2) << "outside the hull only the two rim slots";
        }
      }
    }
    // A 0.01 deg step moves p by <= 1.1e-4 (equidistant); weights change by O(step / edge):
    // a jump at the hull would show as a step of order 1.
    EXPECT_LT(max_step, 0.01);
    std::printf("[ measured ] %s: largest weight change per 0.01 deg step, 65-90 deg: %.2e\n",
                proj == Projection::Orthographic ? "orthographic" : "equidistant", max_step);
    // Just inside / just outside the hull edge at its midpoint: weights within 1e-4.
    for (size_t k = 0; k < T.hull.size(); ++k) {
      P2 a = T.points[T.hull[k]], b = T.points[T.hull[(k + 1) % T.hull.size()]];
      P2 m{0.5 * (a.x + b.x), 0.5 * (a.y + b.y)};
      double rm = std::hypot(m.x, m.y), phi = std::atan2(m.y, m.x) / kDeg;
      double th = proj == Projection::Orthographic ? std::asin(rm) / kDeg : rm * 90;
      auto wi = L.weights(sph(th - 1e-4, phi)), wo = L.weights(sph(th + 1e-4, phi));
      EXPECT_LT(l1(wi, wo), 1e-4);
    }
  }
}

TEST(SlotWeights, GridEqualsBruteForceOnRandomDirections) {
  for (Projection proj : {Projection::Equidistant, Projection::Orthographic}) {
    Triangulation T = triangulate_slots(oracle::bonn_slots_local(), proj);
    Lookup L(T);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> U(0, 1);
    double worst = 0;
    for (int i = 0; i < 100000; ++i) {
      // Uniform over the hemisphere.
      double z = U(rng), phi = 2 * M_PI * U(rng), s = std::sqrt(std::max(0.0, 1 - z * z));
      Dir d{s * std::cos(phi), s * std::sin(phi), z};
      double e = l1(L.weights(d), oracle::slot_weights(T, d));
      worst = std::max(worst, e);
      ASSERT_LT(e, 1e-4) << "direction " << i << " z " << z << " phi " << phi;
    }
    std::printf("[ measured ] %s: grid vs brute force, max L1 weight difference %.2e (1e5 dirs)\n",
                proj == Projection::Orthographic ? "orthographic" : "equidistant", worst);
  }
}

TEST(SlotWeights, HemicubeErrorAgainstExact) {
  Triangulation T = triangulate_slots(oracle::bonn_slots_local(), Projection::Equidistant);
  for (uint32_t exact = 0; exact <= 1; ++exact)
    for (uint32_t n : {64u, 128u, 256u}) {
      Lookup L(T, 18, n);
      L.st.desc.flags = exact ? SPMM_DESC_HEMI_EXACT : 0u;
      std::mt19937 rng(5);
      std::uniform_real_distribution<double> U(0, 1);
      double mx = 0, sum = 0, mx_in = 0, sum_in = 0;
      int n_in = 0;
      const int N = 50000;
      for (int i = 0; i < N; ++i) {
        double z = U(rng), phi = 2 * M_PI * U(rng), s = std::sqrt(std::max(0.0, 1 - z * z));
        Dir d{s * std::cos(phi), s * std::sin(phi), z};
        auto h = L.weights(d, true);
        double tot = 0;
        for (auto [id, x] : h) {
          ASSERT_LT(id, 81u);
          EXPECT_GE(x, -1e-6);
          EXPECT_LE(x, 1 + 1e-6);
          tot += x;
        }
        EXPECT_NEAR(tot, 1, 1e-6);
        double e = l1(h, oracle::slot_weights(T, d));
        mx = std::max(mx, e);
        sum += e;
        if (z > std::cos(70 * kDeg)) {  // well inside the hull
          mx_in = std::max(mx_in, e);
          sum_in += e;
          ++n_in;
        }
      }
      std::printf("[ measured ] hemicube %ux%u%s (equidistant): L1 weight error vs exact, uniform dirs: max %.4f, "
                  "mean %.5f; theta < 70: max %.4f mean %.5f\n",
                  n, n, exact ? " exact-in-triangle" : "", mx, sum / N, mx_in, sum_in / n_in);
      // Nearest-cell lookup: error bounded by the weight gradient times half a cell diagonal
      // (cells of 2/n; triangle edges >= 0.2): regression bounds.
      EXPECT_LT(sum / N, 2.0 * 16.0 / n);
      if (exact) {
        EXPECT_LT(sum_in / n_in, 0.5 * 16.0 / n);
      }
    }
}

// The radius of the radial hull projection's shortcut (desc.hull_inner_r2, slots.h) is safe and
// tight, for both projections of the Bonn slots: on and just inside the circle of that radius
// every hull edge's gauge term, computed in float from the float records as the kernel does, is
// below 1 (so skipping the loop changes nothing), while 0.1% beyond it along the nearest edge's
// normal some term exceeds 1 (the radius is the inscribed circle's, not a smaller one).
TEST(SlotWeights, HullShortcutRadiusIsConservativeAndTight) {
  for (Projection proj : {Projection::Equidistant, Projection::Orthographic}) {
    Triangulation T = triangulate_slots(oracle::bonn_slots_local(), proj);
    SlotTables st = build_slot_tables(T, 18, 0);
    const DevSpmmDesc& d = st.desc;
    ASSERT_GT(d.hull_inner_r2, 0.f);
    auto gauge_f = [&](float dx, float dy) {
      float g = 0.f;
      for (uint32_t e = 0; e < d.num_hull; ++e) {
        const float4 h = st.geom[d.hull_base + e];
        g = std::max(g, h.x * dx + h.y * dy);
      }
      return g;
    };
    const double r = std::sqrt(double(d.hull_inner_r2));
    float worst = 0.f;
    for (int i = 0; i < 100000; ++i) {
      const double ph = 2 * M_PI * i / 100000.0;
      for (double f : {1.0, 1.0 - 1e-7, 0.999}) {
        const float dx = float(f * r * std::cos(ph)), dy = float(f * r * std::sin(ph));
        if (dx * dx + dy * dy > d.hull_inner_r2) continue;  // the kernel's own test rejects it
        worst = std::max(worst, gauge_f(dx, dy));
      }
    }
    EXPECT_LT(worst, 1.f) << "a point the shortcut accepts must be strictly inside every edge";
    // Tightness: the edge whose line is nearest the centre.
    uint32_t best = 0;
    double hmax = 0;
    for (uint32_t e = 0; e < d.num_hull; ++e) {
      const float4 h = st.geom[d.hull_base + e];
      const double hn = std::hypot(double(h.x), double(h.y));
      if (hn > hmax) hmax = hn, best = e;
    }
    const float4 h = st.geom[d.hull_base + best];
    const double s = 1.001 * r / hmax;
    EXPECT_GT(gauge_f(float(h.x * s), float(h.y * s)), 1.f);
    // Share of cosine-distributed directions (AO rays, diffuse light) that take the shortcut.
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> U(0, 1);
    int inside = 0;
    const int m = 100000;
    for (int i = 0; i < m; ++i) {
      const double z = std::sqrt(U(rng)), ph = 2 * M_PI * U(rng), sn = std::sqrt(1 - z * z);
      const V2 p = spmm_project(v3(sn * std::cos(ph), sn * std::sin(ph), z), d.projection);
      const double dx = p.x - d.hull_cx, dy = p.y - d.hull_cy;
      inside += dx * dx + dy * dy <= d.hull_inner_r2;
    }
    std::printf("[ measured ] %s: hull shortcut radius %.4f (worst gauge inside %.7f); %.1f%% of cosine-distributed "
                "directions take it\n",
                proj == Projection::Orthographic ? "orthographic" : "equidistant", r, double(worst),
                100.0 * inside / m);
    EXPECT_GT(inside, m * 80 / 100);
  }
}
