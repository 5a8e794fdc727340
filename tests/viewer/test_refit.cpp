// BVH2 refit (host/render/bvh_refit.h) against independent oracles: containment of every box,
// closest hits by brute force over all triangles, and the builder's own boxes and SAH cost
// when nothing moved.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "bvh/bvh.h"
#include "render/bvh_refit.h"

using namespace spmmrt;

namespace {

uint32_t ubits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

struct Soup {
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tri;
};

Soup random_soup(int n, uint32_t seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  Soup s;
  for (int i = 0; i < n; ++i) {
    glm::vec3 c(U(g) * 4, U(g) * 4, U(g) * 4);
    uint32_t b = uint32_t(s.pos.size());
    for (int k = 0; k < 3; ++k) s.pos.push_back(c + 0.3f * glm::vec3(U(g), U(g), U(g)));
    s.tri.emplace_back(b, b + 1, b + 2);
  }
  return s;
}

// Every child box contains its triangles (leaf) or its node's two boxes (inner).
void expect_contained(const std::vector<BvhNode2>& nodes, const std::vector<BvhTri>& tris) {
  auto inside = [](const float4& mn, const float4& mx, const float4& p) {
    return p.x >= mn.x && p.y >= mn.y && p.z >= mn.z && p.x <= mx.x && p.y <= mx.y && p.z <= mx.z;
  };
  for (const BvhNode2& n : nodes) {
    for (int side = 0; side < 2; ++side) {
      const float4& mn = side ? n.rmin : n.lmin;
      const float4& mx = side ? n.rmax : n.lmax;
      uint32_t idx = ubits(mn.w), cnt = ubits(mx.w);
      if (cnt > 0) {
        for (uint32_t i = idx; i < idx + cnt; ++i)
          for (int k = 0; k < 3; ++k) {
            const glm::vec3 v = spmmrt::bvh_tri_pos(tris[i], k);
            ASSERT_TRUE(inside(mn, mx, make_float4(v.x, v.y, v.z, 0.f)));
          }
      } else if (idx != BVH_INVALID) {
        const BvhNode2& c = nodes[idx];
        auto child_inside = [&](const float4& cmn, const float4& cmx) {
          if (!(cmn.x <= cmx.x)) return true;  // empty
          return inside(mn, mx, cmn) && inside(mn, mx, cmx);
        };
        ASSERT_TRUE(child_inside(c.lmin, c.lmax));
        ASSERT_TRUE(child_inside(c.rmin, c.rmax));
      }
    }
  }
}

// Closest hits of `trace` (a refitted BVH) against brute force over all triangles (the same
// watertight test), for rays aimed near random triangles; returns the number of hits.
template <class Trace>
int expect_brute_hits(const Soup& s, std::mt19937& g, Trace trace) {
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  int hits = 0;
  for (int i = 0; i < 600; ++i) {
    // aimed near a random triangle's centroid from a random point, so most rays hit
    const glm::uvec3& at = s.tri[size_t(g() % s.tri.size())];
    glm::vec3 aim = (s.pos[at.x] + s.pos[at.y] + s.pos[at.z]) / 3.0f + 0.05f * glm::vec3(U(g), U(g), U(g));
    glm::vec3 o(U(g) * 10, U(g) * 10, 14.0f);
    glm::vec3 d = glm::normalize(aim - o);
    Ray r;
    r.o = v3(o.x, o.y, o.z);
    r.d = v3(d.x, d.y, d.z);
    r.tmin = 0;
    r.tmax = 1e30f;
    Hit h;
    trace(r, &h);
    RayShear sh = ray_shear_make(r.d);
    float best = r.tmax;
    uint32_t prim = HIT_NONE;
    for (size_t t = 0; t < s.tri.size(); ++t) {
      real th, uh, vh;
      glm::vec3 a = s.pos[s.tri[t].x], bb = s.pos[s.tri[t].y], c = s.pos[s.tri[t].z];
      if (tri_intersect_wt(&sh, r.o, v3(a.x, a.y, a.z), v3(bb.x, bb.y, bb.z), v3(c.x, c.y, c.z), r.tmin, best, &th, &uh,
                           &vh)) {
        best = th;
        prim = uint32_t(t);
      }
    }
    EXPECT_EQ(h.prim, prim) << "ray " << i;
    if (prim != HIT_NONE) {
      ++hits;
      EXPECT_FLOAT_EQ(h.t, best);
    }
  }
  return hits;
}

// Wide8: every used lane's box contains its triangles (leaf) or every used lane of its node.
void expect_contained8(const std::vector<BvhNode8>& nodes, const BvhBlocks& tris4) {
  for (const BvhNode8& n : nodes)
    for (int k = 0; k < 8; ++k) {
      if (n.lane[k] == BVH_INVALID) continue;
      const glm::vec3 lo(n.lox.s[k], n.loy.s[k], n.loz.s[k]), hi(n.hix.s[k], n.hiy.s[k], n.hiz.s[k]);
      auto in = [&](const glm::vec3& p) { return glm::all(glm::lessThanEqual(lo, p)) && glm::all(glm::lessThanEqual(p, hi)); };
      const uint32_t cnt = bvh8_lane_count(n.lane[k]), idx = bvh8_lane_index(n.lane[k]);
      if (cnt > 0) {
        for (uint32_t t = idx; t < idx + cnt; ++t)
          for (int v = 0; v < 3; ++v) {
            const V3 p = bvh_tri4_vertex(&tris4[t / 4], int(t % 4), v);
            ASSERT_TRUE(in(glm::vec3(float(p.x), float(p.y), float(p.z))));
          }
      } else {
        const BvhNode8& c = nodes[idx];
        for (int j = 0; j < 8; ++j)
          if (c.lane[j] != BVH_INVALID) {
            ASSERT_TRUE(in(glm::vec3(c.lox.s[j], c.loy.s[j], c.loz.s[j])) &&
                        in(glm::vec3(c.hix.s[j], c.hiy.s[j], c.hiz.s[j])));
          }
      }
    }
}

}  // namespace

TEST(BvhRefit, UnmovedGeometryGivesTheBuildersBoxesAndSah) {
  Soup s = random_soup(500, 1);
  BvhData b = build_bvh(s.pos, s.tri);
  std::vector<BvhNode2> nodes = b.nodes;
  std::vector<BvhTri> tris = b.tris;
  double sah = bvh2_refit(nodes, tris, s.pos, s.tri);
  EXPECT_NEAR(sah, b.sah_cost, 1e-4 * b.sah_cost);
  ASSERT_EQ(nodes.size(), b.nodes.size());
  EXPECT_EQ(std::memcmp(nodes.data(), b.nodes.data(), nodes.size() * sizeof(BvhNode2)), 0);
  EXPECT_EQ(std::memcmp(tris.data(), b.tris.data(), tris.size() * sizeof(BvhTri)), 0);
}

TEST(BvhRefit, MovedGeometryTraversesLikeBruteForce) {
  Soup s = random_soup(400, 2);
  BvhData b = build_bvh(s.pos, s.tri);
  std::mt19937 g(5);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  // move half of the triangles far, jitter the rest
  for (size_t t = 0; t < s.tri.size(); ++t) {
    glm::vec3 d = t % 2 ? glm::vec3(6, 0, 0) : 0.2f * glm::vec3(U(g), U(g), U(g));
    for (int k = 0; k < 3; ++k) s.pos[s.tri[t][k]] += d;
  }
  double sah = bvh2_refit(b.nodes, b.tris, s.pos, s.tri);
  EXPECT_GT(sah, 0.0);
  expect_contained(b.nodes, b.tris);
  BvhData fresh = build_bvh(s.pos, s.tri);
  EXPECT_GT(sah, fresh.sah_cost);  // a refit keeps the stale partition: never better here
  int hits = expect_brute_hits(s, g, [&](const Ray& r, Hit* h) { bvh_closest(b.nodes.data(), b.tris.data(), r, h); });
  EXPECT_GT(hits, 300);
}

// The same for the CPU layout with merged leaves (lanes of several triangles): the refit unpacks
// the lanes' blocks, keeps every box around its triangles, and traversal still finds the
// brute-force hit.
TEST(BvhRefit, Wide8MergedLeavesMovedGeometryTraversesLikeBruteForce) {
  Soup s = random_soup(400, 3);
  BvhBuildOptions o;
  o.layout = BvhLayout::Wide8;
  o.merge_ratio = 1e9;  // merge every subtree of <= 8 triangles
  BvhData b = build_bvh(s.pos, s.tri, o);
  uint32_t widest = 0;
  for (const BvhNode8& n : b.nodes8)
    for (uint32_t lane : n.lane)
      if (lane != BVH_INVALID) widest = std::max(widest, bvh8_lane_count(lane));
  ASSERT_GT(widest, uint32_t(o.max_leaf));  // merged leaves are present
  // Unmoved: the builder's boxes and SAH.
  std::vector<BvhNode8> nodes = b.nodes8;
  BvhBlocks tris4 = b.tris4;
  EXPECT_NEAR(bvh8_refit(nodes, tris4, s.pos, s.tri), b.sah_cost, 1e-4 * b.sah_cost);
  EXPECT_EQ(std::memcmp(nodes.data(), b.nodes8.data(), nodes.size() * sizeof(BvhNode8)), 0);
  EXPECT_EQ(std::memcmp(tris4.data(), b.tris4.data(), tris4.size() * sizeof(BvhTri4)), 0);
  std::mt19937 g(7);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  for (size_t t = 0; t < s.tri.size(); ++t) {
    glm::vec3 d = t % 3 ? 0.3f * glm::vec3(U(g), U(g), U(g)) : glm::vec3(0, 5, 0);
    for (int k = 0; k < 3; ++k) s.pos[s.tri[t][k]] += d;
  }
  EXPECT_GT(bvh8_refit(b.nodes8, b.tris4, s.pos, s.tri), 0.0);
  expect_contained8(b.nodes8, b.tris4);
  int hits = expect_brute_hits(s, g, [&](const Ray& r, Hit* h) { bvh8_closest(b.nodes8.data(), b.tris4.data(), r, h); });
  EXPECT_GT(hits, 300);
}
