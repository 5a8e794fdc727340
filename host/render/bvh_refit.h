// BVH2 refit for dynamic geometry (issue 6): new vertex positions, same topology. The tree
// layout is kernels/geom/bvh.h's (nodes flattened depth first, so every child has a larger
// index than its parent and a reverse sweep sees children before parents); the builder is
// host/bvh, whose public triangle maker (make_bvh_tri) rewrites the triangles.
//
// A refit keeps the tree's triangle partition, so its quality degrades as geometry moves: the
// SAH cost it returns (MacDonald & Booth 1990, C_trav = C_isect = 1, normalised by the root
// area, the definition of BvhData::sah_cost) lets the caller decide when to rebuild
// (e.g. Kopta et al. 2012, "Fast, effective BVH updates for animated scenes", use the same
// cost growth as the trigger).
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <glm/glm.hpp>

#include "bvh/bvh.h"
#include "geom/bvh.h"
#include "geom/bvh_wide.h"

namespace spmmrt {

namespace bvh_refit_detail {

inline uint32_t f4_uint(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

struct RBox {
  glm::vec3 lo{std::numeric_limits<float>::infinity()};
  glm::vec3 hi{-std::numeric_limits<float>::infinity()};
  void grow(const glm::vec3& p) { lo = glm::min(lo, p); hi = glm::max(hi, p); }
  void grow(const RBox& b) { lo = glm::min(lo, b.lo); hi = glm::max(hi, b.hi); }
  bool empty() const { return !(lo.x <= hi.x); }
  double area() const {
    if (empty()) return 0.0;
    glm::dvec3 e = glm::dvec3(hi) - glm::dvec3(lo);
    return 2.0 * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
};

// Grows b by the three vertices of t.
inline void grow_tri(RBox& b, const BvhTri& t) {
  for (int k = 0; k < 3; ++k) b.grow(bvh_tri_pos(t, k));
}

// Lane j of a Wide8 leaf block (the kernels' accessor, bvh_tri4_vertex).
inline void grow_tri4(RBox& b, const BvhTri4& t, int j) {
  for (int k = 0; k < 3; ++k) {
    const V3 v = bvh_tri4_vertex(&t, j, k);
    b.grow(glm::vec3(float(v.x), float(v.y), float(v.z)));
  }
}

// SAH of a refitted tree: sum over nodes of (A(node) + leaf cost) / A(root); 0 when the root
// box is empty or degenerate.
inline double sah_of(const std::vector<RBox>& node_box, const std::vector<double>& leaf_cost) {
  if (node_box.empty()) return 0.0;
  double root = node_box[0].area();
  if (!(root > 0.0)) return 0.0;
  double sah = 0.0;
  for (size_t k = 0; k < node_box.size(); ++k) sah += (node_box[k].area() + leaf_cost[k]) / root;
  return sah;
}

}  // namespace bvh_refit_detail

// Rewrites tris' vertices from positions/triangles (make_bvh_tri: the id is kept; a triangle of
// exactly zero area collapses to its first vertex), then
// recomputes every child box bottom-up. Returns the SAH cost of the refitted tree.
inline double bvh2_refit(std::vector<BvhNode2>& nodes, std::vector<BvhTri>& tris,
                         const std::vector<glm::vec3>& positions,
                         const std::vector<glm::uvec3>& triangles) {
  using namespace bvh_refit_detail;
  for (BvhTri& t : tris) t = make_bvh_tri(positions, triangles[t.id], t.id);
  std::vector<RBox> node_box(nodes.size());
  std::vector<double> leaf_cost(nodes.size(), 0.0);  // sum count * area of leaf children
  auto child_box = [&](const float4& mn, const float4& mx, RBox* out, uint32_t* count) {
    uint32_t index = f4_uint(mn.w);
    *count = f4_uint(mx.w);
    RBox b;
    if (*count > 0) {
      for (uint32_t i = index; i < index + *count; ++i) grow_tri(b, tris[i]);
    } else if (index != BVH_INVALID) {
      b = node_box[index];
    }
    *out = b;
  };
  for (size_t k = nodes.size(); k-- > 0;) {
    BvhNode2& n = nodes[k];
    RBox bl, br;
    uint32_t cl = 0, cr = 0;
    child_box(n.lmin, n.lmax, &bl, &cl);
    child_box(n.rmin, n.rmax, &br, &cr);
    // an absent child keeps its empty (+inf, -inf) box, which no slab test accepts
    n.lmin = make_float4(bl.lo.x, bl.lo.y, bl.lo.z, n.lmin.w);
    n.lmax = make_float4(bl.hi.x, bl.hi.y, bl.hi.z, n.lmax.w);
    n.rmin = make_float4(br.lo.x, br.lo.y, br.lo.z, n.rmin.w);
    n.rmax = make_float4(br.hi.x, br.hi.y, br.hi.z, n.rmax.w);
    RBox u = bl;
    u.grow(br);
    node_box[k] = u;
    leaf_cost[k] = double(cl) * bl.area() + double(cr) * br.area();
  }
  return sah_of(node_box, leaf_cost);
}


// The same for the 8-wide layout (kernels/geom/bvh_wide.h: child boxes SoA per lane; a lane
// packs (index << 4) | count: count > 0 is a leaf of the count triangles at slots index .. (slot t
// = lane t % 4 of block t / 4), count 0 an inner node, BVH_INVALID an empty lane; children are
// emitted after their parent). Every lane of every block is rewritten from its id, the last
// block's repeated lanes included. SAH as the builder's Wide8 cost: sum over wide nodes
// A(n)/A(root) + sum over leaves count A(l)/A(root).
inline double bvh8_refit(std::vector<BvhNode8>& nodes, BvhBlocks& tris4,
                         const std::vector<glm::vec3>& positions,
                         const std::vector<glm::uvec3>& triangles) {
  using namespace bvh_refit_detail;
  for (BvhTri4& b : tris4)
    for (int j = 0; j < 4; ++j) {
      const uint32_t id = u4_lane(b.id, j);
      bvh_tri4_set(b, j, make_bvh_tri(positions, triangles[id], id));
    }
  std::vector<RBox> node_box(nodes.size());
  std::vector<double> leaf_cost(nodes.size(), 0.0);
  for (size_t k = nodes.size(); k-- > 0;) {
    BvhNode8& n = nodes[k];
    RBox u;
    for (int l = 0; l < 8; ++l) {
      RBox b;
      const uint32_t cnt = bvh8_lane_count(n.lane[l]), index = bvh8_lane_index(n.lane[l]);
      if (n.lane[l] == BVH_INVALID) {
        continue;  // empty lane keeps its (+inf, -inf) box
      } else if (cnt > 0) {
        for (uint32_t t = index; t < index + cnt; ++t) grow_tri4(b, tris4[t / 4], int(t % 4));
        leaf_cost[k] += double(cnt) * b.area();
      } else {
        b = node_box[index];
      }
      n.lox.s[l] = b.lo.x; n.loy.s[l] = b.lo.y; n.loz.s[l] = b.lo.z;
      n.hix.s[l] = b.hi.x; n.hiy.s[l] = b.hi.y; n.hiz.s[l] = b.hi.z;
      u.grow(b);
    }
    node_box[k] = u;
  }
  return sah_of(node_box, leaf_cost);
}

}  // namespace spmmrt
