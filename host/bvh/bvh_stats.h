// Traversal statistics: how much work the traversal of kernels/geom/bvh.h does per ray (node
// visits, leaf lanes, triangle tests), counted by a host build of the same header. Used by
// perf/embree_compare --stats and perf/bvh_bench --rays to explain throughput figures (a
// secondary ray that visits 8 nodes is bound by the latency of those 8 loads, not by arithmetic).
#pragma once

#include <vector>

#include "bvh/bvh.h"

namespace spmmrt {

struct BvhTraversalStats {
  size_t rays = 0;
  double hit_fraction = 0;     // closest: rays with a hit; occlusion: occluded rays
  double nodes_per_ray = 0;    // node visits (BvhNode2: one node = two boxes; BvhNode8: eight)
  double leaves_per_ray = 0;   // leaves (BvhNode2 children / BvhNode8 lanes) whose box was hit
  double tris_per_ray = 0;     // triangles of the tested leaves (the Wide8 device tests them four
                               // lanes of a block at a time: a leaf of 2 is one block test)
};

// Traces rays (two float4 per ray: origin.xyz + tmin, dir.xyz + tmax, the ray-dump layout)
// through b on the calling thread, closest hit or occlusion, counting the work. Not reentrant:
// the counters are shared by concurrent calls.
BvhTraversalStats bvh_traversal_stats(const BvhData& b, const std::vector<float4>& rays, bool occlusion);

}  // namespace spmmrt
