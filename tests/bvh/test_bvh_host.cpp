// BVH builder and traversal (kernels/geom/bvh.h compiled as C++ in float, as on the device)
// against brute force: the watertight test over all triangles (exact agreement expected, since
// the accepted hit set does not depend on the visiting order) and an independent fp64
// Moller-Trumbore (agreement on all but edge-grazing rays).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <set>
#include <thread>

#include "bvh/bvh.h"
#include "bvh/bvh_stats.h"
#include "bvh_test_util.h"
#include "scene/scene.h"

using namespace bvhtest;
using spmmrt::BvhBuildOptions;
using spmmrt::BvhData;
using spmmrt::build_bvh;
using spmmrt::BvhBlocks;
using spmmrt::kHugePageBytes;
using spmmrt::kLargeArrayBytes;
using spmmrt::UninitAllocator;

namespace {

uint32_t ubits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

// The traversal that pairs with the layout (ARCHITECTURE practice 9).
int trace_closest(const BvhData& b, const Ray& r, Hit* h) {
  return b.layout == spmmrt::BvhLayout::Wide8 ? bvh8_closest(b.nodes8.data(), b.tris4.data(), r, h)
                                              : bvh_closest(b.nodes.data(), b.tris.data(), r, h);
}
int trace_occluded(const BvhData& b, const Ray& r) {
  return b.layout == spmmrt::BvhLayout::Wide8 ? bvh8_occluded(b.nodes8.data(), b.tris4.data(), r)
                                              : bvh_occluded(b.nodes.data(), b.tris.data(), r);
}

// Closest-hit and occlusion agreement of the BVH with brute force for every ray.
void expect_matches_brute(const Mesh& m, const BvhData& b, const std::vector<Ray>& rays,
                          int* hits_out = nullptr) {
  int hits = 0, mismatches = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    Hit hb;
    int rc = trace_closest(b, r, &hb);
    Hit ref = brute_closest(m, r);
    EXPECT_EQ(rc & BVH_STACK_OVERFLOW, 0);
    bool ok = (hb.prim == HIT_NONE) == (ref.prim == HIT_NONE) && (rc & 1) == (ref.prim != HIT_NONE);
    if (ok && ref.prim != HIT_NONE) {
      ok = hb.t == ref.t;
      if (ok && hb.prim != ref.prim) ok = tri_hits_at(m, hb.prim, r, hb.t);  // a tie
      if (ok && hb.prim == ref.prim) ok = hb.u == ref.u && hb.v == ref.v;
      ++hits;
    }
    // Occlusion with the segment ending before, and just beyond, the closest hit.
    Ray s = r;
    if (ref.prim != HIT_NONE) s.tmax = ref.t * (real)0.999;
    int occ = trace_occluded(b, s);
    ok = ok && (occ & 1) == brute_occluded(m, s);
    if (ref.prim != HIT_NONE) {
      s.tmax = ref.t * (real)1.001;
      ok = ok && (trace_occluded(b, s) & 1) == 1;
    }
    if (!ok && ++mismatches <= 5)
      ADD_FAILURE() << "ray " << i << ": bvh prim " << hb.prim << " t " << hb.t << " vs brute "
                    << ref.prim << " t " << ref.t;
  }
  EXPECT_EQ(mismatches, 0);
  if (hits_out) *hits_out = hits;
}

// The stored vertices of triangle id are the input vertices of that triangle (zero-area
// triangles are stored collapsed to vertex 0).
void expect_stored_triangle(const Mesh& m, uint32_t id, glm::vec3 v0, glm::vec3 v1, glm::vec3 v2) {
  glm::dvec3 e1 = glm::dvec3(m.pos[m.tri[id].y]) - glm::dvec3(m.pos[m.tri[id].x]);
  glm::dvec3 e2 = glm::dvec3(m.pos[m.tri[id].z]) - glm::dvec3(m.pos[m.tri[id].x]);
  bool degen = glm::cross(e1, e2) == glm::dvec3(0.0);
  const glm::uvec3& in = m.tri[id];
  EXPECT_EQ(v0, m.pos[in.x]);
  EXPECT_EQ(v1, m.pos[degen ? in.x : in.y]);
  EXPECT_EQ(v2, m.pos[degen ? in.x : in.z]);
}

glm::vec3 tri4_pos(const BvhTri4& b, int j, int k) {
  const V3 v = bvh_tri4_vertex(&b, j, k);
  return glm::vec3(float(v.x), float(v.y), float(v.z));
}

// Structural checks of the flattened tree: every triangle exactly once, boxes contain children.
void check_structure(const Mesh& m, const BvhData& b, int max_leaf) {
  ASSERT_FALSE(b.nodes.empty());
  ASSERT_EQ(b.tris.size(), m.tri.size());
  std::vector<int> seen(m.tri.size(), 0);
  for (const BvhTri& t : b.tris) {
    ASSERT_LT(t.id, m.tri.size());
    seen[t.id]++;
    expect_stored_triangle(m, t.id, spmmrt::bvh_tri_pos(t, 0), spmmrt::bvh_tri_pos(t, 1), spmmrt::bvh_tri_pos(t, 2));
  }
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], 1) << "triangle " << i;
  auto inside = [](const float4& lo, const float4& hi, float x, float y, float z) {
    return x >= lo.x && x <= hi.x && y >= lo.y && y <= hi.y && z >= lo.z && z <= hi.z;
  };
  size_t leaf_tris = 0;
  std::vector<int> node_refs(b.nodes.size(), 0);
  for (size_t ni = 0; ni < b.nodes.size(); ++ni) {
    const BvhNode2& n = b.nodes[ni];
    for (int side = 0; side < 2; ++side) {
      const float4& lo = side ? n.rmin : n.lmin;
      const float4& hi = side ? n.rmax : n.lmax;
      uint32_t idx = ubits(lo.w), cnt = ubits(hi.w);
      if (idx == BVH_INVALID) continue;
      if (cnt > 0) {
        EXPECT_LE(cnt, uint32_t(max_leaf));
        ASSERT_LE(idx + cnt, b.tris.size());
        leaf_tris += cnt;
        for (uint32_t t = idx; t < idx + cnt; ++t)
          for (int k = 0; k < 3; ++k) {
            const glm::vec3 v = spmmrt::bvh_tri_pos(b.tris[t], k);
            EXPECT_TRUE(inside(lo, hi, v.x, v.y, v.z)) << "node " << ni << " tri " << t;
          }
      } else {
        ASSERT_LT(idx, b.nodes.size());
        EXPECT_GT(idx, ni);  // depth-first order
        node_refs[idx]++;
        const BvhNode2& c = b.nodes[idx];
        EXPECT_TRUE(inside(lo, hi, c.lmin.x, c.lmin.y, c.lmin.z) &&
                    inside(lo, hi, c.lmax.x, c.lmax.y, c.lmax.z));
        EXPECT_TRUE(inside(lo, hi, c.rmin.x, c.rmin.y, c.rmin.z) &&
                    inside(lo, hi, c.rmax.x, c.rmax.y, c.rmax.z));
        if (side == 0) {
          EXPECT_EQ(idx, ni + 1);  // left child next
        }
      }
    }
  }
  EXPECT_EQ(leaf_tris, m.tri.size());
  for (size_t ni = 1; ni < b.nodes.size(); ++ni) EXPECT_EQ(node_refs[ni], 1) << "node " << ni;
  EXPECT_LE(b.depth, uint32_t(BVH_STACK_SIZE));
}

// Wide8: every triangle once (checked by the caller through the shared part), lane boxes
// contain their children's lanes / triangles, empty lanes are empty.
void check_structure8(const Mesh& m, const BvhData& b, int max_leaf) {
  ASSERT_FALSE(b.nodes8.empty());
  ASSERT_TRUE(b.tris.empty());
  ASSERT_GE(4 * b.tris4.size(), m.tri.size());
  std::vector<int> seen(m.tri.size(), 0), node_refs(b.nodes8.size(), 0), slot_refs(4 * b.tris4.size(), 0);
  size_t leaf_tris = 0;
  for (size_t ni = 0; ni < b.nodes8.size(); ++ni) {
    const BvhNode8& n = b.nodes8[ni];
    for (int k = 0; k < 8; ++k) {
      glm::vec3 lo(n.lox.s[k], n.loy.s[k], n.loz.s[k]), hi(n.hix.s[k], n.hiy.s[k], n.hiz.s[k]);
      auto in = [&](float x, float y, float z) {
        return x >= lo.x && x <= hi.x && y >= lo.y && y <= hi.y && z >= lo.z && z <= hi.z;
      };
      const uint32_t cnt = bvh8_lane_count(n.lane[k]), idx = bvh8_lane_index(n.lane[k]);
      if (n.lane[k] == BVH_INVALID) {
        EXPECT_TRUE(lo.x > hi.x);
        continue;
      }
      if (cnt > 0) {
        EXPECT_LE(cnt, uint32_t(std::max(max_leaf, spmmrt::BvhBuildOptions{}.merge_leaf)));
        ASSERT_LE(idx + cnt, slot_refs.size());
        EXPECT_EQ((idx % 4 + cnt + 3) / 4, (cnt + 3) / 4) << "a leaf touches more blocks than it needs";
        leaf_tris += cnt;
        for (uint32_t t = idx; t < idx + cnt; ++t) {
          const BvhTri4& blk = b.tris4[t / 4];
          const int j = int(t % 4);
          const uint32_t id = u4_lane(blk.id, j);
          ASSERT_LT(id, m.tri.size());
          seen[id]++;
          slot_refs[t]++;
          expect_stored_triangle(m, id, tri4_pos(blk, j, 0), tri4_pos(blk, j, 1), tri4_pos(blk, j, 2));
          for (int v = 0; v < 3; ++v) EXPECT_TRUE(in(tri4_pos(blk, j, v).x, tri4_pos(blk, j, v).y, tri4_pos(blk, j, v).z));
        }
      } else {
        ASSERT_LT(idx, b.nodes8.size());
        EXPECT_GT(idx, ni);
        node_refs[idx]++;
        const BvhNode8& c = b.nodes8[idx];
        for (int j = 0; j < 8; ++j)
          if (c.lane[j] != BVH_INVALID) {
            EXPECT_TRUE(in(c.lox.s[j], c.loy.s[j], c.loz.s[j]) && in(c.hix.s[j], c.hiy.s[j], c.hiz.s[j]));
          }
      }
    }
  }
  EXPECT_EQ(leaf_tris, m.tri.size());
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], 1) << "triangle " << i;
  for (size_t ni = 1; ni < b.nodes8.size(); ++ni) EXPECT_EQ(node_refs[ni], 1);
  // Every block holds a leaf triangle; its other lanes (padding) copy one of the block's own.
  size_t padding = 0;
  for (size_t blk = 0; blk < b.tris4.size(); ++blk) {
    int used = -1;
    for (int j = 0; j < 4; ++j) {
      EXPECT_LE(slot_refs[4 * blk + size_t(j)], 1) << "slot shared by two leaves";
      if (slot_refs[4 * blk + size_t(j)] == 1 && used < 0) used = j;
    }
    ASSERT_GE(used, 0) << "block " << blk << " holds no leaf triangle";
    for (int j = 0; j < 4; ++j) {
      if (slot_refs[4 * blk + size_t(j)] != 0) continue;
      ++padding;
      bool copy = false;
      for (int k = 0; k < 4 && !copy; ++k)
        copy = slot_refs[4 * blk + size_t(k)] == 1 && u4_lane(b.tris4[blk].id, j) == u4_lane(b.tris4[blk].id, k) &&
               tri4_pos(b.tris4[blk], j, 0) == tri4_pos(b.tris4[blk], k, 0) &&
               tri4_pos(b.tris4[blk], j, 1) == tri4_pos(b.tris4[blk], k, 1) &&
               tri4_pos(b.tris4[blk], j, 2) == tri4_pos(b.tris4[blk], k, 2);
      EXPECT_TRUE(copy) << "padding lane " << j << " of block " << blk;
    }
  }
  EXPECT_EQ(padding + m.tri.size(), 4 * b.tris4.size());
}

void check_any(const Mesh& m, const BvhData& b, int max_leaf) {
  if (b.layout == spmmrt::BvhLayout::Wide8)
    check_structure8(m, b, max_leaf);
  else
    check_structure(m, b, max_leaf);
}

// Neither the split decisions nor the layout depend on threads (task deque, parallel Wide8
// flattening, triangles written by another thread): byte-identical arrays and statistics.
void expect_identical(const BvhData& b1, const BvhData& b2) {
  ASSERT_EQ(b1.nodes.size(), b2.nodes.size());
  ASSERT_EQ(b1.nodes8.size(), b2.nodes8.size());
  ASSERT_EQ(b1.tris.size(), b2.tris.size());
  EXPECT_EQ(std::memcmp(b1.nodes.data(), b2.nodes.data(), b1.nodes.size() * sizeof(BvhNode2)), 0);
  EXPECT_EQ(std::memcmp(b1.nodes8.data(), b2.nodes8.data(), b1.nodes8.size() * sizeof(BvhNode8)), 0);
  EXPECT_EQ(std::memcmp(b1.tris.data(), b2.tris.data(), b1.tris.size() * sizeof(BvhTri)), 0);
  ASSERT_EQ(b1.tris4.size(), b2.tris4.size());
  EXPECT_EQ(std::memcmp(b1.tris4.data(), b2.tris4.data(), b1.tris4.size() * sizeof(BvhTri4)), 0);
  EXPECT_EQ(b1.sah_cost, b2.sah_cost);
  EXPECT_EQ(b1.binary_sah, b2.binary_sah);
  EXPECT_EQ(b1.sah_block, b2.sah_block);
  EXPECT_EQ(b1.depth, b2.depth);
  EXPECT_EQ(b1.leaves, b2.leaves);
}

// The two-thread build of m with options o, structure-checked, after checking that the
// one-thread build is byte-identical to it.
BvhData build_thread_independent(const Mesh& m, BvhBuildOptions o) {
  o.threads = 2;
  BvhData b2 = build_bvh(m.pos, m.tri, o);
  check_any(m, b2, o.max_leaf);
  o.threads = 1;
  const BvhData b1 = build_bvh(m.pos, m.tri, o);
  expect_identical(b1, b2);
  return b2;
}

V3 tri_normal(const Mesh& m, uint32_t prim) {
  glm::vec3 a = m.pos[m.tri[prim].x], bb = m.pos[m.tri[prim].y], c = m.pos[m.tri[prim].z];
  return to_v3(glm::normalize(glm::cross(bb - a, c - a)));
}

V3 hit_point(const Mesh& m, const Hit& h) {
  glm::vec3 a = m.pos[m.tri[h.prim].x], bb = m.pos[m.tri[h.prim].y], c = m.pos[m.tri[h.prim].z];
  return to_v3((1.f - h.u - h.v) * a + h.u * bb + h.v * c);
}

}  // namespace

class BvhP : public ::testing::TestWithParam<spmmrt::BvhLayout> {
 protected:
  BvhBuildOptions opt() const {
    BvhBuildOptions o;
    o.layout = GetParam();
    return o;
  }
};

TEST_P(BvhP, StructureSoupSphereGrid) {
  std::mt19937 rng(1);
  for (int max_leaf : {1, 4, 8}) {
    for (const Mesh& m : {make_soup(3000, rng), make_uv_sphere(40, 20), make_grid(30)}) {
      BvhBuildOptions o = opt();
      o.max_leaf = max_leaf;
      BvhData b = build_bvh(m.pos, m.tri, o);
      check_any(m, b, max_leaf);
      EXPECT_GT(b.sah_cost, 1.0);
      EXPECT_GT(b.bytes_per_triangle(), 40.0);  // more than the triangles alone (40 B each, in both layouts)
    }
  }
}

TEST_P(BvhP, ParallelLargeSoup) {
  std::mt19937 rng(2);
  Mesh m = make_soup(70000, rng, 1.f, 0.01f);
  BvhData b2 = build_thread_independent(m, opt());
  std::vector<Ray> rays = random_rays(m, 100, rng);
  expect_matches_brute(m, b2, rays);
}

// A mesh whose node pool (about 2N x 56 B, sizeof(BNode) in bvh.cpp) exceeds kLargeArrayBytes:
// the pool takes the huge-page path of UninitAllocator (large_allocate), the smaller arrays the
// heap. The tree must still be exact and the same on one thread and two.
TEST_P(BvhP, LargeArraysTakeTheHugePagePath) {
  std::mt19937 rng(5);
  Mesh m = make_soup(330000, rng, 1.f, 0.004f);
  ASSERT_GE(2 * m.tri.size() * 56, kLargeArrayBytes);
  BvhData b = build_thread_independent(m, opt());
  std::vector<Ray> rays = random_rays(m, 60, rng);
  expect_matches_brute(m, b, rays);
}

TEST(BvhAlloc, LargeArraysAreHugePageAlignedAndBadSizesThrow) {
  UninitAllocator<BvhTri4> a;
  const size_t big = kLargeArrayBytes / sizeof(BvhTri4) + 1, small = 1000;
  BvhTri4* p = a.allocate(big);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % kHugePageBytes, 0u);
  p[0].id.x = 1u;  // the whole array is writable
  p[big - 1].id.w = 2u;
  EXPECT_EQ(p[0].id.x + p[big - 1].id.w, 3u);
  a.deallocate(p, big);
  BvhTri4* q = a.allocate(small);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(q) % alignof(BvhTri4), 0u);
  q[small - 1].id.x = 7u;
  a.deallocate(q, small);
  // Sizes that cannot be allocated throw as operator new does, never return null.
  EXPECT_THROW(a.allocate(size_t(-1) / sizeof(BvhTri4) + 1), std::bad_alloc);
  EXPECT_THROW(a.allocate(size_t(1) << 56), std::bad_alloc);
  // A vector of them leaves the elements unwritten (no zeroing pass) and stays usable.
  BvhBlocks v(big);
  v.back().id.y = 9u;
  EXPECT_EQ(v.back().id.y, 9u);
}

// Builds of several threads at once share the builder's worker pool: every build finishes (a
// lost job or a deadlock would hang it, and ctest's timeout fail it) and equals the same build
// made alone, for a mesh whose tree (>= 4096 triangles) and one whose flattening and triangles
// (>= 32768) use two threads (and equals the one-thread build).
TEST_P(BvhP, ConcurrentBuildsShareTheWorkerPool) {
  std::mt19937 rng(22);
  for (const Mesh& m : {make_soup(6000, rng, 1.f, 0.02f), make_soup(40000, rng, 1.f, 0.01f)}) {
    BvhBuildOptions o = opt();
    const BvhData alone = build_thread_independent(m, o);  // also against one thread
    o.threads = 2;
    std::vector<BvhData> out(4);
    std::vector<std::thread> callers;
    for (BvhData& d : out) callers.emplace_back([&m, &o, &d] { d = build_bvh(m.pos, m.tri, o); });
    for (std::thread& t : callers) t.join();
    for (const BvhData& d : out) expect_identical(alone, d);
  }
}

// A cluster with far outliers: each SAH level peels one outlier off and leaves the cluster
// (> 4096 references) on one side, a chain of nested large nodes. The parallel builder queues
// the large side as a task at every level; its node pool must hold the tasks' partly used slot
// blocks (a spawn budget bounds them). Also checks the result against one thread and brute force.
TEST_P(BvhP, OutlierChainOnTwoThreads) {
  std::mt19937 rng(21);
  Mesh m = make_soup(34000, rng, 1.f, 0.01f);
  const std::vector<Ray> rays = random_rays(m, 200, rng);  // around the cluster
  for (int k = 1; k <= 15; ++k) {
    const float x = -std::ldexp(1.f, 4 * k);  // -16^k up to -2^60 (SAH costs stay finite in float)
    const uint32_t b = uint32_t(m.pos.size());
    m.pos.push_back({x, 0.f, 0.f});
    m.pos.push_back({x, 0.01f, 0.f});
    m.pos.push_back({x, 0.f, 0.01f});
    m.tri.push_back({b, b + 1, b + 2});
  }
  BvhBuildOptions o = opt();
  o.max_leaf = 1;  // 2N - 1 binary nodes: no slack in the pool besides the tasks' spare blocks
  o.merge_leaf = 0;
  BvhData b2 = build_thread_independent(m, o);
  if (GetParam() == spmmrt::BvhLayout::Bvh2) {
    EXPECT_GT(b2.depth, 28u);  // the chain is there (a balanced tree would be about 16 deep)
  }
  expect_matches_brute(m, b2, rays);
}

// Rays with a non-finite origin, direction or tmin miss (they would otherwise pass every slab
// test, the empty lanes of wide nodes included); finite rays with an infinite tmax still hit.
TEST_P(BvhP, NonFiniteRaysMiss) {
  Mesh m = make_grid(12);
  BvhData b = build_bvh(m.pos, m.tri, opt());
  const float inf = INFINITY, nan = NAN;
  Ray ok = ray_make(v3(0.3f, 0.4f, -1), v3(0, 0, 1), 0, inf);
  Hit h;
  ASSERT_EQ(trace_closest(b, ok, &h) & 1, 1);
  for (Ray r : {ray_make(v3(nan, 0.4f, -1), v3(0, 0, 1), 0, inf), ray_make(v3(0.3f, inf, -1), v3(0, 0, 1), 0, inf),
                ray_make(v3(0.3f, 0.4f, -1), v3(0, nan, 1), 0, inf), ray_make(v3(0.3f, 0.4f, -1), v3(-inf, 0, 1), 0, inf),
                ray_make(v3(0.3f, 0.4f, -1), v3(0, 0, 1), nan, inf)}) {
    EXPECT_EQ(trace_closest(b, r, &h), 0);
    EXPECT_EQ(h.prim, HIT_NONE);
    EXPECT_EQ(trace_occluded(b, r), 0);
  }
}

TEST_P(BvhP, EmptySingleAndBadInput) {
  Mesh empty;
  BvhData b = build_bvh(empty.pos, empty.tri, opt());
  ASSERT_EQ(b.nodes.size() + b.nodes8.size(), 1u);
  Ray r = ray_make(v3(0, 0, -1), v3(0, 0, 1), 0, INFINITY);
  Hit h;
  EXPECT_EQ(trace_closest(b, r, &h), 0);
  EXPECT_EQ(h.prim, HIT_NONE);
  EXPECT_EQ(trace_occluded(b, r), 0);

  Mesh one;
  one.pos = {{-1, -1, 0}, {1, -1, 0}, {0, 1, 0}};
  one.tri = {{0, 1, 2}};
  b = build_bvh(one.pos, one.tri, opt());
  check_any(one, b, 4);
  EXPECT_EQ(trace_closest(b, r, &h) & 1, 1);
  EXPECT_EQ(h.prim, 0u);
  EXPECT_FLOAT_EQ(float(h.t), 1.f);

  Mesh bad = one;
  bad.tri = {{0, 1, 3}};
  EXPECT_THROW(build_bvh(bad.pos, bad.tri, opt()), spmmrt::InputError);
  bad = one;
  bad.pos[1].y = NAN;
  EXPECT_THROW(build_bvh(bad.pos, bad.tri, opt()), spmmrt::InputError);
  // Finite but so large that centroid sums would overflow: rejected, never a crash.
  bad = one;
  bad.pos[2].x = 2e38f;
  EXPECT_THROW(build_bvh(bad.pos, bad.tri, opt()), spmmrt::InputError);
  bad.pos[2].x = -1.5e38f;
  EXPECT_THROW(build_bvh(bad.pos, bad.tri, opt()), spmmrt::InputError);
  bad.pos[2].x = 1e36f;  // large but fine
  EXPECT_NO_THROW(build_bvh(bad.pos, bad.tri, opt()));
  BvhBuildOptions o = opt();
  o.layout = spmmrt::BvhLayout(7);
  EXPECT_THROW(build_bvh(one.pos, one.tri, o), std::invalid_argument);
  o = opt();
  o.max_leaf = 0;
  EXPECT_THROW(build_bvh(one.pos, one.tri, o), std::invalid_argument);
}

TEST_P(BvhP, RandomSoupsMatchBruteForce) {
  std::mt19937 rng(3);
  for (int leaf : {1, 4, 8}) {
    Mesh m = make_soup(2000, rng, 1.f, 0.15f);
    BvhBuildOptions o = opt();
    o.max_leaf = leaf;
    BvhData b = build_bvh(m.pos, m.tri, o);
    int hits = 0;
    expect_matches_brute(m, b, random_rays(m, 1200, rng), &hits);
    EXPECT_GT(hits, 500);
  }
}

TEST_P(BvhP, TessellatedMeshesMatchBruteForce) {
  std::mt19937 rng(4);
  Mesh m = make_uv_sphere(48, 24);
  append(m, make_grid(24, 3.f, glm::vec3(-1.5f, -1.5f, -1.2f)));
  BvhData b = build_bvh(m.pos, m.tri, opt());
  int hits = 0;
  expect_matches_brute(m, b, random_rays(m, 3000, rng), &hits);
  EXPECT_GT(hits, 1500);
}

TEST_P(BvhP, AgreesWithDoubleMollerTrumbore) {
  std::mt19937 rng(5);
  Mesh m = make_soup(1500, rng, 1.f, 0.2f);
  append(m, make_uv_sphere(32, 16, 0.7f));
  BvhData b = build_bvh(m.pos, m.tri, opt());
  std::vector<Ray> rays = random_rays(m, 3000, rng);
  int same = 0, hits = 0;
  for (const Ray& r : rays) {
    Hit h;
    trace_closest(b, r, &h);
    MtHit mt = mt_closest(m, {r.o.x, r.o.y, r.o.z}, {r.d.x, r.d.y, r.d.z}, 0.0, INFINITY);
    if (h.prim == mt.prim) {
      ++same;
      if (h.prim != HIT_NONE) {
        ++hits;
        EXPECT_NEAR(double(h.t), mt.t, 1e-4 * mt.t);
      }
    }
  }
  EXPECT_GE(same, int(0.999 * rays.size()));
  EXPECT_GT(hits, 1000);
}

// Watertightness: rays through shared edges and vertices of closed / tessellated meshes must hit.
TEST_P(BvhP, WatertightSharedEdgesAndVertices) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> U(0.f, 1.f);
  Mesh sphere = make_uv_sphere(37, 19);
  Mesh grid = make_grid(16);
  for (int which = 0; which < 2; ++which) {
    const Mesh& m = which ? grid : sphere;
    BvhData b = build_bvh(m.pos, m.tri, opt());
    std::vector<Ray> rays;
    std::set<std::pair<uint32_t, uint32_t>> edges;
    for (auto t : m.tri)
      for (int k = 0; k < 3; ++k) {
        uint32_t a = t[k], c = t[(k + 1) % 3];
        edges.insert({std::min(a, c), std::max(a, c)});
      }
    for (auto [a, c] : edges) {
      glm::vec3 pa = m.pos[a], pc = m.pos[c];
      // Grid: skip boundary edges (open mesh); everything else is interior.
      if (which) {
        auto on_border = [](glm::vec3 p) { return p.x == 0.f || p.x == 1.f || p.y == 0.f || p.y == 1.f; };
        if (on_border(pa) && on_border(pc)) continue;
      }
      for (float s : {0.f, 0.5f, U(rng), 1.f}) {  // s = 0 / 1: shared vertices
        glm::vec3 p = pa + s * (pc - pa);
        glm::vec3 o = which ? glm::vec3(U(rng) * 2 - 0.5f, U(rng) * 2 - 0.5f, 1.f + U(rng))
                            : (U(rng) < 0.5f ? glm::vec3(0.f) : 3.f * p + 0.2f * glm::vec3(U(rng), U(rng), U(rng)));
        if (which && (p.x == 0.f || p.x == 1.f || p.y == 0.f || p.y == 1.f)) continue;
        rays.push_back(ray_make(to_v3(o), to_v3(p - o), 0, INFINITY));
      }
    }
    int misses = 0;
    for (const Ray& r : rays) {
      Hit h;
      if (!(trace_closest(b, r, &h) & 1)) ++misses;
    }
    EXPECT_EQ(misses, 0) << (which ? "grid" : "sphere") << " of " << rays.size() << " rays";
    expect_matches_brute(m, b, rays);
  }
}

// Axis-parallel rays: direction components exactly +0 / -0, origins on the slab planes of the
// boxes (grid vertex coordinates), where 0 * inf = NaN appears in the box test.
TEST_P(BvhP, AxisParallelRays) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> I(1, 15);
  Mesh m = make_grid(16);
  append(m, make_grid(8, 1.f, glm::vec3(0, 0, -0.5f)));
  BvhData b = build_bvh(m.pos, m.tri, opt());
  std::vector<Ray> rays;
  const real zs[2] = {(real)0.0, (real)-0.0};
  for (int i = 0; i < 400; ++i) {
    real x = (real)I(rng) / 16, y = (real)I(rng) / 16;
    rays.push_back(ray_make(v3(x, y, 2), v3(zs[i & 1], zs[(i >> 1) & 1], -1), 0, INFINITY));
    rays.push_back(ray_make(v3(x, y, -2), v3(zs[(i >> 1) & 1], zs[i & 1], (real)0.5), 0, INFINITY));
  }
  int hits = 0;
  expect_matches_brute(m, b, rays, &hits);
  EXPECT_EQ(hits, int(rays.size()));  // interior grid points: none may slip through
  // Rays along x and y in the plane of the grid's boxes, and soups with axis directions.
  Mesh s = make_soup(1000, rng, 1.f, 0.2f);
  BvhData bs = build_bvh(s.pos, s.tri, opt());
  std::uniform_real_distribution<float> U(-1.f, 1.f);
  rays.clear();
  for (int i = 0; i < 1500; ++i) {
    int ax = i % 3;
    real sg = (i / 3) % 2 ? (real)1 : (real)-1;
    V3 d = v3(ax == 0 ? sg : (real)-0.0, ax == 1 ? sg : (real)0.0, ax == 2 ? sg : (real)-0.0);
    V3 o = v3(U(rng), U(rng), U(rng));
    if (ax == 0) o.x = -3 * sg; else if (ax == 1) o.y = -3 * sg; else o.z = -3 * sg;
    rays.push_back(ray_make(o, d, 0, INFINITY));
  }
  expect_matches_brute(s, bs, rays, &hits);
  EXPECT_GT(hits, 100);
}

// Rays spawned on surfaces with offset_ray_origin never hit their own triangle; checked for a
// unit scene and for one translated by 1e5 (where a fixed epsilon fails).
TEST_P(BvhP, OffsetOriginsNoSelfHit) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> U(-1.f, 1.f);
  struct Case { float r; glm::vec3 c; };
  for (Case cs : {Case{1.f, glm::vec3(0.f)}, Case{100.f, glm::vec3(1e5f, -1e5f, 1e5f)}}) {
    Mesh m = make_uv_sphere(64, 32, cs.r, cs.c);
    append(m, make_grid(8, 4 * cs.r, cs.c + glm::vec3(-2 * cs.r, -2 * cs.r, -1.5f * cs.r)));
    BvhData b = build_bvh(m.pos, m.tri, opt());
    int self = 0, inward_miss = 0, spawned = 0;
    for (const Ray& r : random_rays(m, 3000, rng)) {
      Hit h;
      if (!(trace_closest(b, r, &h) & 1)) continue;
      V3 p = hit_point(m, h);
      V3 n = tri_normal(m, h.prim);
      if (v3_dot(n, r.d) > 0) n = v3_neg(n);  // the side the ray came from
      for (int k = 0; k < 4; ++k) {
        V3 w;
        do w = v3(U(rng), U(rng), U(rng));
        while (v3_len2(w) > 1 || v3_len2(w) < 1e-3);
        // k even: leave to the incoming side (reflection-like); k odd: transmit.
        V3 side = (k & 1) ? v3_neg(n) : n;
        if (v3_dot(w, side) < 0) w = v3_neg(w);
        Ray s = ray_make(offset_ray_origin(p, side), w, 0, INFINITY);
        Hit hs;
        ++spawned;
        int rc = trace_closest(b, s, &hs);
        if ((rc & 1) && hs.prim == h.prim) ++self;
        // Transmitted rays into the sphere's interior must find the sphere again.
        if ((k & 1) && h.prim < uint32_t(2 * 64 * 31) && !(rc & 1)) ++inward_miss;
        Ray so = s;
        so.tmax = (real)1e-3 * cs.r;  // a short shadow/AO segment: no self-occlusion either
        if ((trace_occluded(b, so) & 1) &&
            brute_closest(m, so).prim == h.prim)
          ++self;
      }
    }
    EXPECT_GT(spawned, 2000);
    EXPECT_EQ(self, 0) << "scene at " << cs.c.x;
    EXPECT_EQ(inward_miss, 0) << "scene at " << cs.c.x;
  }
}

TEST_P(BvhP, TinyZeroAreaAndCoplanarTriangles) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> U(0.f, 1.f);
  // Tiny triangles (1e-6) aimed at their centroids.
  {
    Mesh m = make_soup(600, rng, 1.f, 1e-6f);
    BvhData b = build_bvh(m.pos, m.tri, opt());
    std::vector<Ray> rays;
    for (size_t i = 0; i < m.tri.size(); ++i) {
      glm::vec3 c = (m.pos[m.tri[i].x] + m.pos[m.tri[i].y] + m.pos[m.tri[i].z]) / 3.f;
      glm::vec3 o = glm::vec3(U(rng), U(rng), U(rng)) * 4.f - 2.f;
      rays.push_back(ray_make(to_v3(o), to_v3(c - o), 0, INFINITY));
    }
    int hits = 0;
    expect_matches_brute(m, b, rays, &hits);
    EXPECT_GT(hits, int(0.8 * rays.size()));
  }
  // Zero-area triangles (repeated vertices, collinear) mixed with real ones: never hit.
  {
    Mesh m = make_soup(300, rng, 1.f, 0.2f);
    uint32_t first_degen = uint32_t(m.tri.size());
    std::uniform_int_distribution<int> D(-64, 64);
    for (int i = 0; i < 300; ++i) {
      // Dyadic coordinates: a, a + d, a + 2d are exactly collinear in float.
      glm::vec3 a(D(rng) / 64.f, D(rng) / 64.f, D(rng) / 64.f), d(D(rng) / 128.f, D(rng) / 128.f, D(rng) / 128.f);
      uint32_t base = uint32_t(m.pos.size());
      m.pos.push_back(a);
      m.pos.push_back(a + 2.f * d);
      m.pos.push_back(a + d);
      m.tri.push_back({base, base + 1, base + 2});      // collinear
      m.tri.push_back({base, base, base + 1});          // repeated vertex
      m.tri.push_back({base + 2, base + 2, base + 2});  // a point
    }
    BvhData b = build_bvh(m.pos, m.tri, opt());
    check_any(m, b, 4);
    std::vector<Ray> rays = random_rays(m, 1500, rng);
    for (uint32_t t = first_degen; t < m.tri.size(); t += 7) {
      glm::vec3 p = 0.5f * (m.pos[m.tri[t].x] + m.pos[m.tri[t].y]);
      glm::vec3 o(U(rng) * 3, U(rng) * 3, -2.f);
      rays.push_back(ray_make(to_v3(o), to_v3(p - o), 0, INFINITY));
    }
    expect_matches_brute(m, b, rays);
    for (const Ray& r : rays) {
      Hit h;
      trace_closest(b, r, &h);
      EXPECT_TRUE(h.prim == HIT_NONE || h.prim < first_degen);
    }
  }
  // Coplanar, overlapping triangles: equal t; the reported one must really be hit at that t.
  {
    Mesh m;
    for (int i = 0; i < 300; ++i) {
      uint32_t base = uint32_t(m.pos.size());
      for (int k = 0; k < 3; ++k) m.pos.push_back(glm::vec3(U(rng), U(rng), 0.5f));
      m.tri.push_back({base, base + 1, base + 2});
    }
    m.pos.push_back({0, 0, 0.5f});
    m.pos.push_back({1, 0, 0.5f});
    m.pos.push_back({0, 1, 0.5f});
    uint32_t n = uint32_t(m.pos.size());
    m.tri.push_back({n - 3, n - 2, n - 1});
    m.tri.push_back({n - 3, n - 2, n - 1});  // an exact duplicate
    BvhData b = build_bvh(m.pos, m.tri, opt());
    std::vector<Ray> rays;
    for (int i = 0; i < 1500; ++i) {
      glm::vec3 o(U(rng) * 2 - 0.5f, U(rng) * 2 - 0.5f, 2.f), t(U(rng), U(rng), 0.5f);
      rays.push_back(ray_make(to_v3(o), to_v3(t - o), 0, INFINITY));
    }
    int hits = 0;
    expect_matches_brute(m, b, rays, &hits);
    EXPECT_GT(hits, 1000);
  }
}

// The statistics hooks count exactly the work of the traversal: closed-form counts for rays whose
// path is known (two far-apart leaves; a row of 64 leaves, one of them hit).
TEST_P(BvhP, TraversalStatsCountTheWork) {
  // n unit right triangles in the z = 0 plane, spacing apart along x.
  auto row_of = [](int n, float spacing) {
    Mesh r;
    for (int k = 0; k < n; ++k) {
      const float x = spacing * float(k);
      const uint32_t base = uint32_t(r.pos.size());
      r.pos.insert(r.pos.end(), {{x, 0, 0}, {x + 1, 0, 0}, {x, 1, 0}});
      r.tri.push_back({base, base + 1, base + 2});
    }
    return r;
  };
  const Mesh m = row_of(2, 100.f);
  BvhBuildOptions o = opt();
  o.max_leaf = 1;
  o.merge_leaf = 0;
  const BvhData b = build_bvh(m.pos, m.tri, o);
  auto ray = [](float x, float y) {
    return std::vector<float4>{{x, y, 1.f, 0.f}, {0.f, 0.f, -1.f, 10.f}};
  };
  for (bool occ : {false, true}) {
    SCOPED_TRACE(occ ? "occlusion" : "closest");
    // Hits triangle 0: the root node, one leaf, one triangle test.
    spmmrt::BvhTraversalStats s = spmmrt::bvh_traversal_stats(b, ray(0.25f, 0.25f), occ);
    EXPECT_EQ(s.rays, 1u);
    EXPECT_EQ(s.hit_fraction, 1.0);
    EXPECT_EQ(s.nodes_per_ray, 1.0);
    EXPECT_EQ(s.leaves_per_ray, 1.0);
    EXPECT_EQ(s.tris_per_ray, 1.0);
    // Between the leaves (inside the root box) and outside it: the root only.
    for (float x : {50.f, -5.f}) {
      s = spmmrt::bvh_traversal_stats(b, ray(x, 0.25f), occ);
      EXPECT_EQ(s.hit_fraction, 0.0);
      EXPECT_EQ(s.nodes_per_ray, 1.0);
      EXPECT_EQ(s.leaves_per_ray, 0.0);
      EXPECT_EQ(s.tris_per_ray, 0.0);
    }
  }
  // A row of 64 separated triangles: a ray through one of them tests that leaf only, after at
  // least two and at most depth node visits.
  const Mesh row = row_of(64, 3.f);
  const BvhData br = build_bvh(row.pos, row.tri, o);
  const spmmrt::BvhTraversalStats s = spmmrt::bvh_traversal_stats(br, ray(3.f * 37 + 0.25f, 0.25f), false);
  EXPECT_EQ(s.leaves_per_ray, 1.0);
  EXPECT_EQ(s.tris_per_ray, 1.0);
  EXPECT_GE(s.nodes_per_ray, 2.0);
  EXPECT_LE(s.nodes_per_ray, double(br.depth));
}

INSTANTIATE_TEST_SUITE_P(Layouts, BvhP,
                         ::testing::Values(spmmrt::BvhLayout::Bvh2, spmmrt::BvhLayout::Wide8),
                         [](const ::testing::TestParamInfo<spmmrt::BvhLayout>& i) {
                           return i.param == spmmrt::BvhLayout::Wide8 ? "Wide8" : "Bvh2";
                         });

namespace {

// Independent SAH oracle: a top-down builder that evaluates EVERY object split (centroids
// sorted along each axis, full sweep) instead of bins, in double, with the same cost model
// (C_trav = 1, C_isect = 1 per block of `block` triangles, normalised by the root area) and the
// same leaf rule (at most max_leaf triangles, and only where the leaf is not dearer than the best
// split). A binned builder can only be worse than this by its binning error (Wald 2007 reports a
// few percent).
struct SweepSah {
  struct Item {
    glm::dvec3 lo, hi, c;
  };
  std::vector<Item> items;
  int max_leaf;
  int block = 1;
  double root_area = 0;
  double blocks(size_t n) const { return double((n + size_t(block) - 1) / size_t(block)); }
  static double area(const glm::dvec3& lo, const glm::dvec3& hi) {
    glm::dvec3 e = glm::max(hi - lo, glm::dvec3(0));
    return 2.0 * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
  // Returns the subtree cost (absolute areas); items[b, e) are reordered.
  double build(size_t b, size_t e) {
    glm::dvec3 lo(INFINITY), hi(-INFINITY);
    for (size_t i = b; i < e; ++i) { lo = glm::min(lo, items[i].lo); hi = glm::max(hi, items[i].hi); }
    const double a = area(lo, hi), n = blocks(e - b);
    if (e - b == 1) return n * a;
    double best = INFINITY;
    int best_axis = -1;
    size_t best_mid = 0;
    std::vector<double> right(e - b + 1);
    for (int axis = 0; axis < 3; ++axis) {
      std::sort(items.begin() + b, items.begin() + e,
                [axis](const Item& x, const Item& y) { return x.c[axis] < y.c[axis]; });
      glm::dvec3 rl(INFINITY), rh(-INFINITY);
      for (size_t i = e; i-- > b + 1;) {
        rl = glm::min(rl, items[i].lo); rh = glm::max(rh, items[i].hi);
        right[i - b] = area(rl, rh) * blocks(e - i);
      }
      glm::dvec3 ll(INFINITY), lh(-INFINITY);
      for (size_t i = b; i + 1 < e; ++i) {
        ll = glm::min(ll, items[i].lo); lh = glm::max(lh, items[i].hi);
        double c = area(ll, lh) * blocks(i + 1 - b) + right[i + 1 - b];
        if (c < best) { best = c; best_axis = axis; best_mid = i + 1; }
      }
    }
    if (e - b <= size_t(max_leaf) && n * a <= a + best) return n * a;
    std::sort(items.begin() + b, items.begin() + e,
              [best_axis](const Item& x, const Item& y) { return x.c[best_axis] < y.c[best_axis]; });
    return a + build(b, best_mid) + build(best_mid, e);
  }
  static double cost(const Mesh& m, int max_leaf, int block = 1) {
    SweepSah s;
    s.max_leaf = max_leaf;
    s.block = block;
    glm::dvec3 lo(INFINITY), hi(-INFINITY);
    for (const glm::uvec3& t : m.tri) {
      Item it;
      it.lo = glm::min(glm::dvec3(m.pos[t.x]), glm::min(glm::dvec3(m.pos[t.y]), glm::dvec3(m.pos[t.z])));
      it.hi = glm::max(glm::dvec3(m.pos[t.x]), glm::max(glm::dvec3(m.pos[t.y]), glm::dvec3(m.pos[t.z])));
      it.c = 0.5 * (it.lo + it.hi);
      lo = glm::min(lo, it.lo);
      hi = glm::max(hi, it.hi);
      s.items.push_back(it);
    }
    return s.build(0, s.items.size()) / area(lo, hi);
  }
};

}  // namespace

// The binned builder's tree (BVH2: one device node per binary node, so its sah_cost is the
// binary SAH) costs at most a few percent more than the full-sweep optimum of the same greedy
// top-down rule, on meshes of different character.
TEST(BvhSah, BinnedWithinFivePercentOfFullSweep) {
  std::mt19937 rng(11);
  Mesh sphere_grid = make_uv_sphere(40, 20);
  append(sphere_grid, make_grid(20, 3.f, glm::vec3(-1.5f, -1.5f, -1.2f)));
  for (const Mesh& m : {make_soup(3000, rng, 1.f, 0.05f), sphere_grid}) {
    BvhBuildOptions o;
    o.layout = spmmrt::BvhLayout::Bvh2;
    BvhData b = build_bvh(m.pos, m.tri, o);
    const double oracle = SweepSah::cost(m, o.max_leaf);
    EXPECT_LE(b.sah_cost, 1.05 * oracle) << m.tri.size() << " triangles";
    EXPECT_GE(b.sah_cost, 0.95 * oracle);  // a greedy binned tree is not much better either
    EXPECT_EQ(b.sah_block, 1u);
    EXPECT_NEAR(b.binary_sah, b.sah_cost, 1e-4 * b.sah_cost);  // the same tree, float vs double sums

    // Wide8 (blocks of four, Embree's sahBlockSize): its binary tree against the same oracle
    // with C_isect per block, with every reference binned and with sampled binning in the
    // nodes of >= 16 x bin_sample references (here all above 512 references).
    for (const int sample : {0, 32}) {
      BvhBuildOptions w;
      w.layout = spmmrt::BvhLayout::Wide8;
      w.bin_sample = sample;
      BvhData b8 = build_bvh(m.pos, m.tri, w);
      EXPECT_EQ(b8.sah_block, 4u);
      const double oracle8 = SweepSah::cost(m, w.max_leaf, 4);
      std::printf("%zu triangles, bin_sample %d: binary SAH %.4f, full sweep %.4f (blocks of 4)\n", m.tri.size(),
                  sample, b8.binary_sah, oracle8);
      EXPECT_LE(b8.binary_sah, 1.05 * oracle8) << m.tri.size() << " triangles, bin_sample " << sample;
      EXPECT_GE(b8.binary_sah, 0.95 * oracle8);
    }
  }
}

// Sampled binning against binning every reference, on a room of 12 large triangles (six
// axis-aligned walls) around 12 x 12 small spheres on its floor, the kind of scene of the
// benchmarks' bunny grid: a regular sample of the large nodes hardly ever holds a wall, and the
// walls shape the top splits. Before the builder also binned the large references
// (Builder::big), the sampled tree cost 1.68x the fully binned one here (the bunny grid:
// 1.16x Embree's).
TEST(BvhSah, SampledBinningKeepsTheLargeTriangles) {
  Mesh room;
  for (int axis = 0; axis < 3; ++axis)
    for (const float side : {-10.f, 10.f}) {
      Mesh wall = make_grid(1, 20.f, glm::vec3(-10.f, -10.f, side));  // z = side
      for (glm::vec3& p : wall.pos) p = axis == 2 ? p : (axis == 0 ? glm::vec3(p.z, p.x, p.y) : glm::vec3(p.y, p.z, p.x));
      append(room, wall);
    }
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j)
      append(room, make_uv_sphere(10, 5, 0.3f, glm::vec3(1.2f * float(i) - 6.6f, 1.2f * float(j) - 6.6f, -9.7f)));
  double sah[2];
  for (const int k : {0, 1}) {
    BvhBuildOptions w;
    w.layout = spmmrt::BvhLayout::Wide8;
    w.bin_sample = k == 0 ? 0 : 32;  // 32: nodes of >= 512 references bin about 32 of them
    sah[k] = build_bvh(room.pos, room.tri, w).binary_sah;
  }
  std::printf("%zu triangles: binary SAH %.4f binning all, %.4f sampled\n", room.tri.size(), sah[0], sah[1]);
  EXPECT_LE(sah[1], 1.03 * sah[0]);
}

// The SAH of blocks (sah_block): four small triangles at the corners of a large cube. Tested one
// at a time (blocks of 1) the split into single-triangle leaves is far cheaper than one leaf
// (1 + 4 x tiny against 4); tested as one block of four, the leaf costs 1 and no split can cost
// less than C_trav = 1 plus one block, so all four share one leaf. Two such groups far apart
// (max_leaf 8): still one leaf per group, not one of eight (2 blocks against 1 + 2 x tiny).
TEST(BvhSah, BlocksOfFourShareALeaf) {
  auto corner_tris = [](const std::vector<glm::vec3>& corners, Mesh& m) {
    for (const glm::vec3& c : corners) {
      const uint32_t v = uint32_t(m.pos.size());
      m.pos.push_back(c);
      m.pos.push_back(c + glm::vec3(0.01f, 0.f, 0.f));
      m.pos.push_back(c + glm::vec3(0.f, 0.01f, 0.f));
      m.tri.push_back({v, v + 1, v + 2});
    }
  };
  Mesh four;
  corner_tris({{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}}, four);
  Mesh eight;
  corner_tris({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {50, 50, 50}, {51, 50, 50}, {50, 51, 50}, {50, 50, 51}}, eight);
  for (const auto layout : {spmmrt::BvhLayout::Bvh2, spmmrt::BvhLayout::Wide8}) {
    BvhBuildOptions o;
    o.layout = layout;
    o.merge_leaf = 0;  // Wide8: leaves only where the binary build made them
    o.sah_block = 1;
    EXPECT_EQ(build_bvh(four.pos, four.tri, o).leaves, 4u);
    o.sah_block = 4;
    BvhData b = build_bvh(four.pos, four.tri, o);
    EXPECT_EQ(b.leaves, 1u);
    EXPECT_EQ(b.sah_block, 4u);
    EXPECT_NEAR(b.binary_sah, 2.0, 1e-6);  // the root leaf's node and its one block
    check_any(four, b, 4);
    o.max_leaf = 8;
    BvhData e = build_bvh(eight.pos, eight.tri, o);
    EXPECT_EQ(e.leaves, 2u);
    check_any(eight, e, 8);
  }
  // The default: blocks of four for Wide8 meshes of >= 1024 triangles (checked in
  // BinnedWithinFivePercentOfFullSweep), one triangle for smaller ones and for BVH2.
  BvhBuildOptions d;
  d.layout = spmmrt::BvhLayout::Wide8;
  EXPECT_EQ(build_bvh(four.pos, four.tri, d).sah_block, 1u);
  d.layout = spmmrt::BvhLayout::Bvh2;
  EXPECT_EQ(build_bvh(four.pos, four.tri, d).sah_block, 1u);
  // A node box of zero area (four degenerate triangles on one line): the SAH cannot tell splits
  // apart, so the node is one leaf, whatever the blocks (it used to split down to single
  // triangles, with the traversal step's cost left out).
  Mesh line;
  for (int k = 0; k < 4; ++k) {
    const uint32_t v = uint32_t(line.pos.size());
    line.pos.push_back({float(k), 0.f, 0.f});
    line.pos.push_back({float(k) + 0.5f, 0.f, 0.f});
    line.pos.push_back({float(k) + 0.25f, 0.f, 0.f});
    line.tri.push_back({v, v + 1, v + 2});
  }
  for (const auto layout : {spmmrt::BvhLayout::Bvh2, spmmrt::BvhLayout::Wide8}) {
    BvhBuildOptions o;
    o.layout = layout;
    o.merge_leaf = 0;
    o.sah_block = 1;
    EXPECT_EQ(build_bvh(line.pos, line.tri, o).leaves, 1u);
  }
  BvhBuildOptions bad;
  bad.sah_block = 3;
  EXPECT_THROW(build_bvh(four.pos, four.tri, bad), std::invalid_argument);
  bad.sah_block = 0;
  for (const int sample : {-1, 1, 15}) {
    bad.bin_sample = sample;
    EXPECT_THROW(build_bvh(four.pos, four.tri, bad), std::invalid_argument) << sample;
  }
}

// Wide8 leaf merging (merge_leaf / merge_ratio): small subtrees become one leaf lane. Every
// triangle stays in exactly one leaf (structure check), the traversal still matches brute
// force, the memory drops, and large non-overlapping triangles are kept apart by the ratio rule.
TEST(BvhWide8, MergedLeavesCutMemoryAndStayExact) {
  std::mt19937 rng(12);
  Mesh m = make_uv_sphere(64, 32);
  append(m, make_soup(2000, rng, 1.f, 0.05f));
  const std::vector<Ray> rays = random_rays(m, 2000, rng);
  BvhBuildOptions o;
  o.layout = spmmrt::BvhLayout::Wide8;
  // sah_block 1: a binary tree down to single triangles, which merging shrinks most; 4 (the
  // default): its leaves already hold up to max_leaf = 4 triangles, merging joins them further.
  for (const int block : {1, 4}) {
    SCOPED_TRACE("sah_block " + std::to_string(block));
    o.sah_block = block;
    o.merge_leaf = 0;
    o.merge_ratio = BvhBuildOptions{}.merge_ratio;
    BvhData plain = build_bvh(m.pos, m.tri, o);
    o.merge_leaf = 8;
    o.merge_ratio = 1e9;  // merge every subtree of <= 8 triangles
    BvhData merged = build_bvh(m.pos, m.tri, o);
    check_any(m, merged, 8);
    std::printf("sah_block %d: %zu -> %zu nodes, %.1f -> %.1f B/triangle\n", block, plain.nodes8.size(),
                merged.nodes8.size(), plain.bytes_per_triangle(), merged.bytes_per_triangle());
    EXPECT_LT(merged.nodes8.size(), plain.nodes8.size() * (block == 1 ? 3 : 4) / (block == 1 ? 4 : 5));
    EXPECT_LT(merged.bytes_per_triangle(), plain.bytes_per_triangle() - (block == 1 ? 10.0 : 2.0));
    uint32_t widest = 0;
    for (const BvhNode8& n : merged.nodes8)
      for (int k = 0; k < 8; ++k)
        if (n.lane[k] != BVH_INVALID) widest = std::max(widest, bvh8_lane_count(n.lane[k]));
    EXPECT_GT(widest, 4u);  // some leaves were merged beyond max_leaf
    EXPECT_LE(widest, 8u);
    int hits = 0;
    expect_matches_brute(m, merged, rays, &hits);
    EXPECT_GT(hits, 800);
  }
  o.sah_block = 0;

  // A coarse grid of large quads: no subtree of it is worth merging at ratio 1 (a leaf of k
  // triangles costs k, the split subtree about 1 + k/2 per level), so no lane exceeds max_leaf.
  Mesh grid = make_grid(16, 4.f);
  o.merge_ratio = 1.0;
  BvhData g = build_bvh(grid.pos, grid.tri, o);
  for (const BvhNode8& n : g.nodes8)
    for (int k = 0; k < 8; ++k)
      if (n.lane[k] != BVH_INVALID) {
        EXPECT_LE(bvh8_lane_count(n.lane[k]), uint32_t(o.max_leaf));
      }
  o.merge_ratio = -1;
  EXPECT_THROW(build_bvh(grid.pos, grid.tri, o), std::invalid_argument);
  o.merge_ratio = 1.5;
  o.merge_leaf = 16;
  EXPECT_THROW(build_bvh(grid.pos, grid.tri, o), std::invalid_argument);
}
