// The counting build of the traversal header: the hooks of kernels/geom/bvh.h are defined
// before the header is first included, so only this file's (static) copies of the traversal
// functions count.
#include <cstdint>

namespace {
uint64_t g_nodes = 0, g_leaves = 0, g_tris = 0;
}  // namespace
#define SPMM_BVH_STAT_NODE() (++g_nodes)
#define SPMM_BVH_STAT_LEAF(count) (++g_leaves, g_tris += (count))

#include "bvh/bvh_stats.h"

namespace spmmrt {

BvhTraversalStats bvh_traversal_stats(const BvhData& b, const std::vector<float4>& rays, bool occlusion) {
  g_nodes = g_leaves = g_tris = 0;
  BvhTraversalStats s;
  s.rays = rays.size() / 2;
  if (s.rays == 0) return s;
  const bool wide = b.layout == BvhLayout::Wide8;
  size_t hits = 0;
  for (size_t i = 0; i < s.rays; ++i) {
    const float4& a = rays[2 * i];
    const float4& d = rays[2 * i + 1];
    const Ray r = ray_make(v3(a.x, a.y, a.z), v3(d.x, d.y, d.z), a.w, d.w);
    int rc;
    if (occlusion) {
      rc = wide ? bvh8_occluded(b.nodes8.data(), b.tris4.data(), r) : bvh_occluded(b.nodes.data(), b.tris.data(), r);
    } else {
      Hit h;
      rc = wide ? bvh8_closest(b.nodes8.data(), b.tris4.data(), r, &h) : bvh_closest(b.nodes.data(), b.tris.data(), r, &h);
    }
    hits += size_t(rc & 1);
  }
  const double n = double(s.rays);
  s.hit_fraction = double(hits) / n;
  s.nodes_per_ray = double(g_nodes) / n;
  s.leaves_per_ray = double(g_leaves) / n;
  s.tris_per_ray = double(g_tris) / n;
  return s;
}

}  // namespace spmmrt
